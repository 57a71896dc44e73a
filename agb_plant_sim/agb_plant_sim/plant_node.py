"""``plant_node``: the simulated rotor-bearing rig over ROS 2.

Topics (relative names; put the node in a namespace such as ``/agb``):

* publishes ``displacement`` (agb_msgs/DiscDisplacement) and ``speed``
  (agb_msgs/RotorSpeed) every step, ``impact_force`` (agb_msgs/ImpactForce,
  the rig's hammer force transducer) every step while a hammer pulse acts
  (``step`` = the sample over which the force is held, so the displacement
  of ``step + 1`` is the first to feel it), ``bearing_state``
  (agb_msgs/BearingState) every ``bearing_every`` steps when the model has
  a bearing, ``plant_status`` (agb_msgs/PlantStatus: state, counters, the
  effective voltages) on every change and every ``status_every`` steps, and
  the simulated time on ``clock_topic`` (rosgraph_msgs/Clock, default the
  namespaced ``clock``) every ``clock_every`` steps;
* subscribes ``valve_state`` (agb_msgs/ValveState, from valve_node) when
  ``loop.valves`` of plant.yaml is ``node`` (default: the rig's chain
  controller -> piezo valves -> film), or ``valve_command``
  (agb_msgs/ValveCommand, from the controller) when it is ``internal`` (the
  same valve model stepped inside this process); ``speed_command``
  (agb_msgs/SpeedCommand) and ``impact`` (agb_msgs/ImpactForce);
* service ``trigger_impact`` (agb_msgs/TriggerImpact): half-sine hammer pulse.

Who may drive it (README "Start-up, pairing and threat model"): loop input
only from the paired peer, speed commands only from the paired run-up node,
``impact`` and ``trigger_impact`` only from the paired run-up node or a sender
in ``allowed_callers``; with a loop key (``loop_key_file``) every message and
request must also carry a valid, fresh MAC (loop_link.py, loop_auth.py).
Refused calls are answered with the reason and counted (``refused_calls``).

Start-up (loop_link.py): the plant draws the run's session id, announces
itself on ``loop_peers`` and publishes the measurement of step 0 only when
its loop is complete: a valve node paired with a controller paired with
this plant (or the controller alone with internal valves), every role in
``wait_for`` ready (e.g. ``runup``, ``recorder``), every writer matched with
its announced readers, and, with ``wait_for_speed``, the first speed
command received. So the nodes can start in any order, in any processes.

Stepping (``lockstep``, default true): after publishing the measurement of
step k the plant waits for the loop input that answers step k (the valve
state or the command of step k from its paired peer), then advances one
sample Ts with it. If none arrives within ``command_timeout`` seconds of
wall time, during which the node itself was awake (its ticks ran), the
plant goes *degraded*: it advances without waiting,
``steps_per_tick`` samples every ``tick``, holding the last effective
voltages (or command) for ``input_hold`` seconds of simulated time and then
putting the valves at the bias (differential command 0); each such step is
counted in ``missed_inputs`` and the status says so. Any answer of the
paired peer puts it back in lock-step. With ``lockstep: false`` the plant
free-runs ``steps_per_tick`` samples every ``tick`` with the latest input.
Inputs with non-finite or out-of-range values (effective voltages outside
[0, u_max]) are rejected and counted, the last valid one is held; inputs
answering another step are dropped and counted (stale); messages from
outside the run are dropped and counted (foreign). Impacts beyond
``limits.impact_force`` / ``limits.impact_duration`` and speed commands
outside [0, ``speed.max_omega``] are refused with a reason and counted.

Scheduled speed commands (``start_time``, issue 10): a speed command whose
``start_time`` lies after the current step's time is held pending and
applied at the start of the first step k with k Ts >= start_time, before
that step is computed (the due step is computed once, on integer ns, when
the command arrives). One command is pending at most: any newer accepted
command replaces it, so an immediate one (start_time zero, e.g. the run-up's
abort on sleeve contact) cancels a pending ramp. A start_time that is
negative or not a normalised time (nanosec > 999,999,999) is refused and
counted as a bad speed command; one that arrives after its start time is
applied at once and counted in ``late_speed_commands`` (its profile is then
not the one scheduled: the sender's lead time was too short). So a run-up
node in another process starts its ramp at the same step whatever its delay,
as long as the command arrives before its start time.
"""
from __future__ import annotations

import math
import struct
import time

import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from agb_common.diagnostics import ERROR, WARN, Check, Diagnostics
from agb_common.loop_codec import codec, stamp_parts
from agb_common.loop_link import ROLES, CallGuard, LoopLink, new_id
from agb_common.qos import COMMAND_SUB, EVENT_PUB, EVENT_SUB, STATE_PUB, STREAM_PUB, STREAM_SUB
from agb_common.ros_common import Spec, check_enum, declare_params, enum_values, load_node_params, run_node, stamp
from agb_msgs.msg import (
    BearingState,
    DiscDisplacement,
    ImpactForce,
    PlantStatus,
    RotorSpeed,
    SpeedCommand,
    ValveCommand,
    ValveState,
)
from agb_msgs.srv import TriggerImpact
from agb_plant_sim.plant import PlantSimulation, valve_params

#: kept for the nodes that import it: the reader profile of per-step data
LOOP_QOS = STREAM_SUB
_U32 = 2**32 - 1
#: raw CDR of the loop topics (issue 10: agb_common/loop_codec.py)
_DISP, _SPEED, _BEARING = codec("DiscDisplacement"), codec("RotorSpeed"), codec("BearingState")
_STATE, _CMD = codec("ValveState"), codec("ValveCommand")
_U_EFF = struct.Struct("<Q128x4d")    # ValveState: step, 4 arrays of 4 float64, effective_voltage
_QDD = struct.Struct("<Qdd")
#: the external force of a step without a hammer pulse (read-only: the cores only read it)
_NO_FORCE = np.zeros(2)
_NO_FORCE.setflags(write=False)
_CLOCK = struct.Struct("<4siI")                 # rosgraph_msgs/Clock: builtin_interfaces/Time
#: how often the plant asks whether its clock topic has readers [s of wall time]
CLOCK_READERS_CHECK = 0.1
#: the due step of "no scheduled speed command": beyond any step (one int comparison per step)
_NEVER = 2**63

PARAMS = [
    Spec("lockstep", True, "wait for the loop input of each step (false: free-run)"),
    Spec("command_timeout", 0.5, "wall time to wait for the input of a step before going degraded",
         unit="s", lo=0.0, lo_open=True, hi=60.0, runtime="_set_timeout",
         why="a wait; beyond a minute a lost peer is not noticed (chosen)"),
    Spec("duration", 0.0, "stop after this much simulated time, 0 = run until stopped",
         unit="s", lo=0.0, hi=1e6, runtime="_set_duration", why="a duration; 1e6 s = 5e9 steps (chosen)"),
    Spec("input_hold", 0.05, "simulated time the last input is held while the input is lost, then the "
         "valves go to the bias", unit="s", lo=0.0, hi=1e3, runtime="_set_input_hold",
         why="a duration; holding a lost input longer than 1,000 s is no safety net (chosen)"),
    Spec("clock_every", 5, "publish the simulated time every this many steps (0: never)", unit="-",
         lo=0, hi=10**6, why="a count of steps; 1e6 = 200 s at 5 kHz (chosen)"),
    Spec("clock_topic", "clock", "topic of the simulated time (relative: namespaced, one clock per plant)"),
    Spec("bearing_every", 5, "publish bearing_state every this many steps (0: never)", unit="-",
         lo=0, hi=10**6, why="a count of steps; 1e6 = 200 s at 5 kHz (chosen)"),
    Spec("status_every", 250, "publish plant_status every this many steps (and on every change)", unit="-",
         lo=1, hi=10**7, why="a count of steps, one at least; 1e7 = 2,000 s at 5 kHz (chosen)"),
    Spec("steps_per_tick", 5, "samples per tick when free-running or degraded", unit="-", lo=1, hi=10**4,
         why="a count, one at least; 1e4 steps of 0.2 ms = 2 s of simulation per tick (chosen)"),
    Spec("tick", 0.001, "timer period of the free-run / degraded stepping", unit="s", lo=1e-4, hi=1.0,
         why="a timer period: 0.1 ms is below the executor's reach, 1 s a stalled rig (chosen)"),
    Spec("wait_for", [""], "roles that must be ready before step 0 (runup, recorder)", choices=ROLES),
    Spec("wait_for_speed", False, "do not step before the first speed command (a run-up's start)"),
]


#: the plant's health on /diagnostics (diagnostics.py): counters of its status, states of the loop
DIAGNOSTICS = [
    Check("rejected_inputs", WARN, "rejected loop inputs"),
    Check("missed_inputs", WARN, "steps without their loop input"),
    Check("foreign_messages", WARN, "foreign messages"),
    Check("rejected_speed_commands", WARN, "refused speed commands"),
    Check("late_speed_commands", WARN, "scheduled speed commands that arrived after their start time"),
    Check("rejected_impacts", WARN, "refused impacts"),
    Check("overruns", WARN, "overruns (a tick's stepping took longer than the tick)"),
    Check("degraded", WARN, "degraded: loop input lost, holding the last one", kind="state"),
    Check("at_bias", ERROR, "loop input lost beyond input_hold: valves at the bias", kind="state"),
    Check("touchdown", ERROR, "touchdown (displacement or journal limit reached)", kind="state"),
]


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        params = load_node_params(self, "plant")
        v = declare_params(self, PARAMS)
        self.lockstep, self.timeout, self.duration = v["lockstep"], v["command_timeout"], v["duration"]
        self.input_hold, self.clock_every, self.bearing_every = v["input_hold"], v["clock_every"], v["bearing_every"]
        self.status_every, self.steps_per_tick = v["status_every"], v["steps_per_tick"]
        self.wait_for, self.wait_for_speed = v["wait_for"], v["wait_for_speed"]
        self.valve_source = params.str("loop.valves", choices=enum_values(PlantStatus, "VALVE_SOURCE"))
        self.max_force = params.float("limits.impact_force", positive=True)
        self.max_pulse = params.float("limits.impact_duration", positive=True)

        self.sim = PlantSimulation(params)
        vp = valve_params(params)
        self.u_max = vp.float("piezo.u_max", positive=True)
        self.bias = vp.float("pairing.bias")
        self._at_bias_u = (self.bias,) * 4          # effective voltages with the valves at the bias [V]
        self.get_logger().info(f"plant model {self.sim.model_name}, Ts = {self.sim.dt} s, "
                               f"valves: {self.valve_source}")
        self.dt = self.sim.dt
        self.u = np.zeros(2)                       # last valid command (internal valves) [V]
        self.u_eff = tuple(map(float, self.sim.u_eff))   # last valid effective voltages (valve node) [V]
        self.impact: tuple[int, int, np.ndarray] | None = None   # (start step, n steps, peak)
        self.rejected_commands = 0                 # rejected loop inputs (name kept for callers)
        self.missed_commands = 0                   # steps advanced without their input
        self.stale_inputs = 0
        self.rejected_speed = 0
        self.rejected_impacts = 0
        self.overruns = 0                          # ticks whose stepping took longer than the tick
        self.state = "waiting"
        self.holding = False
        self.at_bias = False
        self._lost_at = None                       # step at which the input was lost
        self.done = False
        self._speed_received = False
        self._pending_speed: dict[int, SpeedCommand] = {}
        # the scheduled speed command (issue 10): due step (_NEVER: none) and (omega, acceleration)
        self._dt_ns = max(1, round(self.dt * 1e9))
        self._speed_due = _NEVER
        self._speed_next = (0.0, 0.0)
        self.late_speed = 0                        # scheduled commands that came after their start
        self._runup = 0
        self._waiting_since, self._ticks_waiting = time.monotonic(), 0
        self._next_gate = 0.0
        self._gate_text = None

        self.pub_disp = self.create_publisher(DiscDisplacement, "displacement", STREAM_PUB)
        self.pub_speed = self.create_publisher(RotorSpeed, "speed", STREAM_PUB)
        self.pub_clock = self.create_publisher(Clock, v["clock_topic"], 10)
        self._clock_readers, self._clock_check = 0, 0.0     # /clock only with readers
        self.pub_bearing = self.create_publisher(BearingState, "bearing_state", STREAM_PUB)
        self.pub_force = self.create_publisher(ImpactForce, "impact_force", EVENT_PUB)
        self.pub_status = self.create_publisher(PlantStatus, "plant_status", STATE_PUB)
        # the loop input as raw CDR (issue 10): decoded with loop_codec, checked from the bytes
        if self.valve_source == "node":
            self.create_subscription(ValveState, "valve_state", self._on_valve_state_raw, STREAM_SUB, raw=True)
        else:
            self.create_subscription(ValveCommand, "valve_command", self._on_command_raw, STREAM_SUB, raw=True)
        self.create_subscription(SpeedCommand, "speed_command", self._on_speed, COMMAND_SUB)
        self.create_subscription(ImpactForce, "impact", self._on_impact, EVENT_SUB)
        self.create_service(TriggerImpact, "trigger_impact", self._on_trigger)
        self.link = LoopLink(self, "plant", upstream_role="valve" if self.valve_source == "node" else "controller",
                             outputs=[(self.pub_disp, ("controller",)), (self.pub_speed, ()),
                                      (self.pub_bearing, ()), (self.pub_force, ())],
                             session=new_id())
        self.link.on_paired = self._on_paired
        self._accept_state = self.link.cdr_input("valve_state", "ValveState")
        self._accept_cmd = self.link.cdr_input("valve_command", "ValveCommand")
        self._send_disp = self.link.cdr_output(self.pub_disp, "DiscDisplacement")
        self._send_speed = self.link.cdr_output(self.pub_speed, "RotorSpeed")
        self._send_bearing = self.link.cdr_output(self.pub_bearing, "BearingState")
        self._pack_disp, self._pack_speed = _DISP.packer(b"disc"), _SPEED.packer(b"")
        self._pack_bearing = _BEARING.packer(b"gas_bearing")
        self._publish_clock = self.pub_clock.publish
        self.on_done = None                        # called once when the run reaches its duration
        measure = getattr(self.sim, "measure", None)            # (step, x, y, omega, angle) on floats
        self._measure = measure if measure is not None else self._measurement_tuple
        #: wall and process CPU time [s] at the first step and at the end: [wall0, cpu0, wall1, cpu1]
        self.stepping: list | None = None
        # who may hit the disc (trigger_impact, impact): the paired run-up node, an allowed
        # caller, or with a loop key a holder of the key (loop_link.CallGuard)
        self.calls = CallGuard(self, session=lambda: self.link.session,
                               trusted=lambda: [self._runup_sender()] if self._runup_sender() else [],
                               auth=self.link.auth, guard=self.link.guard)
        self.tick = v["tick"]
        self.create_timer(v["tick"], self._on_tick)
        self.diagnostics = Diagnostics(self, "plant", self.health, DIAGNOSTICS, hardware_id=self.sim.model_name)
        self._publish_status()

    def health(self) -> dict:
        """Counters and states reported on /diagnostics."""
        return {"state": self.state, "step": self.sim.k, "rejected_inputs": self.rejected_commands,
                "missed_inputs": self.missed_commands, "stale_inputs": self.stale_inputs,
                "foreign_messages": self.link.foreign, "rejected_speed_commands": self.rejected_speed,
                "late_speed_commands": self.late_speed,
                "rejected_impacts": self.rejected_impacts, "refused_calls": self.refused_calls,
                "overruns": self.overruns, "degraded": self.state == "degraded", "at_bias": self.at_bias,
                "touchdown": bool(self.sim.touchdown),
                "loop_authenticated": self.link.authenticated}   # False: no loop key (README threat model)

    # -- runtime parameter changes ---------------------------------------------------
    def _set_timeout(self, v: float) -> None:
        self.timeout = v

    def _set_duration(self, v: float) -> None:
        self.duration = v

    def _set_input_hold(self, v: float) -> None:
        self.input_hold = v

    @property
    def foreign(self) -> int:
        return self.link.foreign

    @property
    def refused_calls(self) -> int:
        """Service calls (and runtime parameter changes of a keyed loop) refused."""
        calls = getattr(self, "calls", None)
        return calls.refused if calls is not None else 0

    # -- start-up ----------------------------------------------------------------
    def _gate(self) -> str:
        """'' when the loop is complete and step 0 may go out, else what is missing."""
        link = self.link
        if not self.lockstep:                      # free-run: nobody answers, nobody to wait for
            return self._gate_extra()
        up = link.peer(link.upstream) if link.upstream else None
        if up is None:
            return f"a {link.upstream_role}"
        if up.state != "ready":
            return f"{up.node} ({up.waiting or up.state})"
        if self.valve_source == "node":
            ctrl = link.peer(up.upstream)
            if ctrl is None:
                return f"the controller of {up.node}"
            if ctrl.state != "ready" or ctrl.upstream != link.sender:
                return f"{ctrl.node} ({ctrl.waiting or ctrl.state})"
        elif up.upstream != link.sender:
            return f"{up.node} (paired with another plant)"
        return self._gate_extra()

    def _gate_extra(self) -> str:
        link = self.link
        for role in self.wait_for:
            peers = [p for p in link.peers_in_session(role) if p.upstream == link.sender]
            if not any(p.state == "ready" for p in peers):
                return f"a {role}" + (f" ({peers[0].waiting or peers[0].state})" if peers else "")
        w = link.outputs_ready() if self.lockstep or self.wait_for else ""
        if w:
            return w
        if self.wait_for_speed and not self._speed_received:
            return "the first speed command"
        return ""

    def _try_start(self) -> None:
        now = time.monotonic()
        if now < self._next_gate:
            return
        self._next_gate = now + 0.02
        why = self._gate()
        if why:
            if why != self._gate_text:
                self._gate_text = why
                self.get_logger().info(f"waiting for {why}")
            self.link.announce("waiting", why)
            return
        self.get_logger().info("loop complete: stepping")
        self._clock_check = 0.0                    # ask for the clock's readers at the first step
        self.stepping = [time.monotonic(), time.process_time(), None, None]
        self._set_state("running")
        self.link.announce("running", "")
        self._publish()
        self._wait_restart()

    def _on_paired(self, peer) -> None:
        self.get_logger().info(f"paired with {peer.role} {peer.node}")

    # -- inputs ----------------------------------------------------------------------
    def _on_valve_state(self, msg: ValveState) -> None:
        """A valve state as a message object (the raw path does the work)."""
        self._on_valve_state_raw(_STATE.from_message(msg))

    def _on_valve_state_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":                # not plain little-endian CDR: through rclpy
            raw = _STATE.from_message(deserialize_message(raw, ValveState))
        if not self._accept_state(raw):
            return
        step, a, b, c, d = _U_EFF.unpack_from(raw, _STATE.body_offset(raw))
        u_max = self.u_max
        if 0.0 <= a <= u_max and 0.0 <= b <= u_max and 0.0 <= c <= u_max and 0.0 <= d <= u_max:
            self.u_eff = (a, b, c, d)               # NaN fails every comparison: rejected below
        else:
            u = np.array((a, b, c, d))
            self.rejected_commands += 1
            self.diagnostics.update()
            self.get_logger().warning(f"rejected effective voltages {u} (not finite or outside [0, {self.u_max}] V; "
                                      f"{self.rejected_commands} so far); holding {self.u_eff}",
                                      throttle_duration_sec=1.0)
        self._answered(step)

    def _on_command(self, msg: ValveCommand) -> None:
        """A valve command as a message object (the raw path does the work)."""
        self._on_command_raw(_CMD.from_message(msg))

    def _on_command_raw(self, raw: bytes) -> None:
        if raw[:2] != b"\x00\x01":
            raw = _CMD.from_message(deserialize_message(raw, ValveCommand))
        if not self._accept_cmd(raw):
            return
        step, ux, uy = _QDD.unpack_from(raw, _CMD.body_offset(raw))
        if math.isfinite(ux) and math.isfinite(uy):
            self.u = np.array((ux, uy))
        else:
            u = np.array((ux, uy))
            self.rejected_commands += 1
            self.diagnostics.update()
            self.get_logger().warning(f"rejected non-finite valve command {u} "
                                      f"({self.rejected_commands} so far); holding {self.u}",
                                      throttle_duration_sec=1.0)
        self._answered(step)

    def _answered(self, step: int) -> None:
        if not self.lockstep or self.done or self.state == "waiting":
            return
        if step == self.sim.k:
            self._advance(1, fresh=True)
        else:
            self.stale_inputs += 1
            if self.state == "degraded":          # the peer is back: wait for its answer of step k again
                self._set_state("running")
                self._wait_restart()

    def _runup_sender(self) -> int:
        """Sender id of the paired run-up node: the first one of this session."""
        if not self._runup:
            runups = self.link.peers_in_session("runup")
            if runups:
                self._runup = runups[0].sender
                self.get_logger().info(f"paired with runup {runups[0].node}")
        return self._runup

    def _on_speed(self, msg: SpeedCommand) -> None:
        t = msg.tag
        if t.session == self.link.session and not self._runup_sender() and len(self._pending_speed) < 8:
            self._pending_speed[t.sender] = msg     # its run-up node's announcement is on the way
            return
        if self.link.in_session(msg, self._runup_sender(), "speed_command"):
            self._apply_speed(msg)

    def _apply_speed(self, msg: SpeedCommand) -> None:
        w, a = msg.omega, msg.acceleration
        st = msg.start_time
        sec, nsec = st.sec, st.nanosec
        if (not (math.isfinite(w) and math.isfinite(a)) or w < 0 or w > self.sim.max_omega * (1 + 1e-12) or a < 0
                or sec < 0 or nsec > 999_999_999):
            self.rejected_speed += 1
            self.get_logger().warning(f"refused speed command ({w} rad/s, {a} rad/s^2, start_time {sec} s "
                                      f"{nsec} ns): need 0 <= omega <= {self.sim.max_omega:g} rad/s, a finite "
                                      f"acceleration >= 0 and a start_time >= 0 ({self.rejected_speed} refused "
                                      f"so far)", throttle_duration_sec=1.0)
            self._publish_status()
            return
        self._speed_received = True
        start_ns = sec * 1_000_000_000 + nsec
        due = -(-start_ns // self._dt_ns)          # the first step k with k Ts >= start_time
        k = self.sim.k
        if due > k:                                # later: pending, replacing any pending one
            self._speed_due, self._speed_next = due, (w, a)
            self.get_logger().info(f"speed command {w:.6g} rad/s at {a:.6g} rad/s^2 scheduled for step {due} "
                                   f"(t = {start_ns * 1e-9:.6f} s; now step {k})")
            return
        self._speed_due = _NEVER                   # at once; a pending command is cancelled
        if due < k and start_ns:
            self.late_speed += 1
            self.get_logger().warning(f"speed command for t = {start_ns * 1e-9:.6f} s (step {due}) arrived at step "
                                      f"{k}, {k - due} steps late: applied at once ({self.late_speed} late so far)")
            self.diagnostics.update()
        self.sim.set_speed(w, a)

    def _due_speed(self) -> None:
        """The scheduled speed command, at the start of its due step (before the step)."""
        self._speed_due = _NEVER
        self.sim.set_speed(*self._speed_next)

    def _check_impact(self, fx: float, fy: float, duration: float) -> str | None:
        if not all(map(math.isfinite, (fx, fy, duration))):
            return f"impact needs finite forces and duration, got ({fx}, {fy}) N over {duration} s"
        if math.hypot(fx, fy) > self.max_force:
            return f"impact force |({fx:g}, {fy:g})| N exceeds limits.impact_force = {self.max_force:g} N"
        if not 0 < duration <= self.max_pulse:
            return f"impact duration must lie in (0, {self.max_pulse:g}] s (limits.impact_duration), got {duration:g}"
        return None

    def _start_impact(self, fx: float, fy: float, duration: float) -> str | None:
        err = self._check_impact(fx, fy, duration)
        if err:
            self.rejected_impacts += 1
            self._publish_status()
            return err
        n = max(1, int(round(duration / self.dt)))
        self.impact = (self.sim.k, n, np.array([fx, fy]))
        return None

    def _impact_allowed(self, msg: ImpactForce) -> bool:
        t, link = msg.tag, self.link
        if link.auth is not None:
            if not link.verify(msg, "impact"):
                return False
            if t.session != link.session:
                link.reject(f"impact for session {t.session:016x}", "pairing")
                return False
            return True
        if self.calls.anyone or (t.session == link.session and link.session and t.sender
                                 and (t.sender in self.calls.allowed or t.sender == self._runup_sender())):
            return True
        link.reject(f"impact from {t.sender:016x}, session {t.session:016x}: neither the paired run-up node "
                    "nor in allowed_callers")
        return False

    def _on_impact(self, msg: ImpactForce) -> None:
        # a single-sample force of the given size (for an external hammer model)
        if not self._impact_allowed(msg):
            return
        err = self._start_impact(msg.fx, msg.fy, self.dt)
        if err:
            self.get_logger().warning(err, throttle_duration_sec=1.0)

    def _on_trigger(self, req, resp):
        why = self.calls.check(req, "trigger_impact")
        if why:
            self._publish_status()
            resp.accepted, resp.message = False, f"refused: {why}"
            return resp
        err = self._start_impact(req.fx, req.fy, req.duration)
        resp.accepted = err is None
        resp.message = err or f"impact of ({req.fx}, {req.fy}) N over {req.duration} s at step {self.sim.k}"
        return resp

    # -- stepping ----------------------------------------------------------------------
    def _external_force(self) -> np.ndarray:
        if self.impact is None:
            return _NO_FORCE
        k0, n, peak = self.impact
        i = self.sim.k - k0
        if i >= n:
            self.impact = None
            return _NO_FORCE
        return peak * math.sin(math.pi * (i + 0.5) / n)     # half-sine hammer pulse

    def _advance(self, steps: int, fresh: bool = False) -> None:
        """Advance ``steps`` samples: with the input just received (``fresh``),
        else with the held input or, after ``input_hold``, the bias."""
        for _ in range(steps):
            if self.done:
                return
            if self.sim.k >= self._speed_due:      # a scheduled speed command is due: before the step
                self._due_speed()
            if fresh:
                if self.holding or self.at_bias:
                    self.holding = self.at_bias = False
                    self._lost_at = None
                    self._publish_status()
            else:
                self.missed_commands += 1
                if self._lost_at is None:
                    self._lost_at = self.sim.k
                self.holding = True
                if not self.at_bias and (self.sim.k - self._lost_at) * self.dt >= self.input_hold:
                    self.at_bias = True
                    self.get_logger().warning(f"loop input lost for {self.input_hold} s of simulated time: "
                                              f"valves at the bias from step {self.sim.k}")
                    self._publish_status()
            fx = fy = 0.0
            if self.impact is not None:
                f = self._external_force()
                if self.impact is not None:
                    self._publish_force(f)
                fx, fy = float(f[0]), float(f[1])
            if self.valve_source == "node":          # the per-step path on floats
                self.sim.step_effective4(*(self._at_bias_u if self.at_bias else self.u_eff), fx, fy)
            else:
                self.sim.step((0.0, 0.0) if self.at_bias else self.u, (fx, fy))
            if self.duration and self.sim.k * self.dt >= self.duration - 1e-12:
                # the run ends with the answers to the measurement of step k - 1: nothing is left
                # unanswered, so every run of the same profile records the same messages
                self.done = True
                if self.stepping is not None:
                    self.stepping[2:] = [time.monotonic(), time.process_time()]
                self._set_state("done")
                self.link.announce("done", "")
                self.get_logger().info(f"duration {self.duration} s reached at step {self.sim.k}")
                if self.on_done is not None:
                    self.on_done()
                return
            self._publish()
            if self.sim.k % self.status_every == 0:
                self._publish_status()
        self._wait_restart()

    def _wait_restart(self) -> None:
        """Start waiting for the loop input of the current step."""
        self._waiting_since, self._ticks_waiting = time.monotonic(), 0

    def _input_overdue(self) -> bool:
        """The input of this step is overdue: ``command_timeout`` of wall time has
        passed AND this node has been awake for that long (at least
        command_timeout / tick of its own ticks ran while waiting). On a loaded
        machine a process is descheduled for long stretches; its ticks are then
        not run either (a timer fires once after a stall), and an answer that
        arrived meanwhile is handled before the ticks queued after it. So only a
        peer that really does not answer (killed, stopped) trips the timeout,
        not a stall of this process (the cause of test_runup's missed commands
        under load); a dead peer is still detected after about command_timeout
        on an idle machine, later when this process gets little CPU."""
        self._ticks_waiting += 1
        return (time.monotonic() - self._waiting_since > self.timeout
                and self._ticks_waiting >= self.timeout / self.tick)

    def _on_tick(self) -> None:
        if self.done:
            return
        if self._pending_speed:
            self._pending()
        if self.state == "waiting":
            self._try_start()
        elif not self.lockstep or self.state == "degraded":
            t0 = time.monotonic()
            self._advance(self.steps_per_tick, fresh=not self.lockstep)
            if time.monotonic() - t0 > self.tick:
                self.overruns += 1
        elif self._input_overdue():
            self.get_logger().warning(f"no loop input for step {self.sim.k} within {self.timeout} s: "
                                      f"degraded, holding the last input")
            self._set_state("degraded")
            self._advance(1)

    def _set_state(self, state: str) -> None:
        if state != self.state:
            self.state = check_enum(PlantStatus, "STATE", state, "plant state")
            self._publish_status()

    # -- outputs -----------------------------------------------------------------------
    def _publish_force(self, f: np.ndarray) -> None:
        msg = ImpactForce(step=self.sim.k, fx=float(f[0]), fy=float(f[1]), tag=self.link.tag)
        msg.header.stamp = stamp(self.sim.k * self.dt)
        msg.header.frame_id = "disc"
        self.link.publish(self.pub_force, msg)

    def _publish_status(self) -> None:
        st = PlantStatus(step=self.sim.k, state=self.state, valve_source=self.valve_source,
                         effective_voltage=np.asarray(self.sim.u_eff, float), holding=self.holding,
                         at_bias=self.at_bias, missed_inputs=min(self.missed_commands, _U32),
                         rejected_inputs=min(self.rejected_commands, _U32),
                         stale_inputs=min(self.stale_inputs, _U32), foreign_messages=min(self.link.foreign, _U32),
                         rejected_speed_commands=min(self.rejected_speed, _U32),
                         rejected_impacts=min(self.rejected_impacts, _U32),
                         refused_calls=min(self.calls.refused, _U32), tag=self.link.tag)
        st.header.stamp = stamp(self.sim.k * self.dt)
        self.link.publish(self.pub_status, st)
        diag = getattr(self, "diagnostics", None)
        if diag is not None:
            diag.update()

    def _publish(self) -> None:
        """The measurement of step k as raw CDR (loop_codec): speed, displacement, every
        ``clock_every`` steps the clock (only while it has readers), every ``bearing_every``
        steps the bearing state. Same values and stamps as the message objects had."""
        k, x, y, omega, angle = self._measure()
        sec, ns = stamp_parts(k * self.dt)
        tag = self.link.tag
        sender, session = tag.sender, tag.session
        self._send_speed(self._pack_speed(sec, ns, k, omega, angle, sender, session, 0))
        self._send_disp(self._pack_disp(sec, ns, k, x, y, sender, session, 0))
        if self.clock_every > 0 and k % self.clock_every == 0:
            now = time.monotonic()
            if now >= self._clock_check:           # a rcl call: asked at most every CLOCK_READERS_CHECK s
                self._clock_readers = self.pub_clock.get_subscription_count()
                self._clock_check = now + CLOCK_READERS_CHECK
            if self._clock_readers:
                self._publish_clock(_CLOCK.pack(b"\x00\x01\x00\x00", sec, ns))
        if self.bearing_every > 0 and k % self.bearing_every == 0:
            b = self.sim.bearing()
            if b is not None:
                self._send_bearing(self._pack_bearing(
                    sec, ns, k, b["ex"], b["ey"], b["fx"], b["fy"], b["eccentricity_ratio"], b["touchdown"],
                    b["contact"], b["contact_force"], b["friction_force"], b["contact_force_peak"],
                    b["contact_events"], sender, session, 0))

    def _measurement_tuple(self) -> tuple:
        m = self.sim.measurement()
        return m["step"], m["x"], m["y"], m["omega"], m["angle"]

    def _pending(self) -> None:
        """Speed commands that came before their run-up node's announcement:
        applied once it is the paired one, else counted as foreign."""
        runup = self._runup_sender()
        if not runup:
            return
        for sender, msg in list(self._pending_speed.items()):
            del self._pending_speed[sender]
            if self.link.in_session(msg, runup, "speed_command"):
                self._apply_speed(msg)


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
