"""``identifier_node``: grey-box identification of the first modes over ROS 2.

Topics (relative names):

* subscribes ``displacement`` (agb_msgs/DiscDisplacement), ``speed``
  (agb_msgs/RotorSpeed: speed and encoder angle) and ``impact_force``
  (agb_msgs/ImpactForce: the hammer force as the plant applies it, one
  message per sample while a pulse acts; ``plant_node`` publishes it, as the
  rig's force transducer would). Steps without a force message have no force.
  The force is taken from the plant rather than reconstructed from the
  ``trigger_impact`` request, so single-sample ``impact`` pulses and any
  external hammer model are recorded the same way and the time alignment is
  the plant's own (force of sample k acts over k -> k+1);
* publishes ``modal_estimate`` (agb_msgs/ModalEstimate) after each successful
  identification;
* service ``run_identification`` (agb_msgs/RunIdentification): fits the
  2-DOF model to the buffered stream (:func:`agb_identification.pipeline.identify_stream`:
  reference = the impact-free samples before the first impact, the last
  vertical and the last horizontal impact) and returns the estimate.
  ``window`` = 0 uses ``record.window`` of ``identification.yaml``. Bad or
  missing records give ``success = false`` and a message saying what is
  missing; the buffers are kept (nothing is lost), so the caller can add the
  missing impact and ask again.

Data path (every sample counts; loss is detected, counted and reported):

* QoS ``RECORD_QOS`` (below): the per-step stream reader of ros_common.py;
* each callback drains its subscription's whole queue, so the node keeps up
  with a 5 kHz stream even in an executor shared with a free-running plant
  (rclpy's executors take one message per subscription per wake-up);
* messages that never arrive are counted per topic from gaps in the
  publisher's sequence numbers (``publication_sequence_number``; ``lost``);
  a missing displacement or speed sample is a missing step of the stream; a
  lost ``impact_force`` message (sparse: one per step of a pulse) cannot be
  placed, so the steps between the force samples around it have an unknown
  force and count as missing;
* a sample that is non-finite, outside the physical range
  (``record.max_displacement / max_force / max_speed``), whose step is outside
  the buffered timeline (more than ``node.buffer`` ahead of or behind the
  newest sample, or beyond the 2^31 s a ROS time stamp holds), or that belongs
  to another run (its ``tag.session`` is not the one followed: a second plant
  in the namespace) is rejected and counted. 100 contiguous displacement
  samples of one other run or timeline are a restarted stream: the buffers are
  cleared (logged, counted in ``restarts``) and that stream is followed;
* the fit uses whatever complete windows the buffers hold
  (:func:`~agb_identification.pipeline.identify_stream` with the mask of
  missing samples); the service answer and the log say how many samples were
  lost, rejected or missing in the span, and which windows were used.

The node keeps the last ``node.buffer`` seconds of samples, keyed by step.
"""
from __future__ import annotations

import math
import traceback
from functools import partial

import numpy as np
from rclpy.node import Node

from agb_common.diagnostics import ERROR, WARN, Check, Diagnostics
from agb_common.qos import STREAM_DEPTH, STREAM_SUB
from agb_common.ros_common import check_enum, load_node_params, run_node, stamp
from agb_identification.config import IdentificationConfig
from agb_identification.grey_box import IdentificationError
from agb_identification.pipeline import identify_stream
from agb_msgs.msg import DiscDisplacement, ImpactForce, ModalEstimate, RotorSpeed
from agb_msgs.srv import RunIdentification

#: The reader profile of per-step data (ros_common.py: reliable, keep-all; the plant's
#: writers keep STREAM_DEPTH = 2 s of samples for a reader that lags). What it holds is
#: bounded anyway: Fast DDS keeps at most ``resource_limits.max_samples`` per reader,
#: 5,000 by default (measured here: 12,000 published without spinning, 5,000 kept
#: for keep-last 5,000, keep-last 20,000 and keep-all), 10,000 = STREAM_DEPTH with the
#: nodes' profile (agb_common/config/fastdds_profiles.xml). Loss-free in practice because
#: each callback drains its queue (a lagging reader was the cause of the lost batches:
#: rclpy's executors take one message per subscription per wake-up while a free-running
#: plant publishes 10 per tick, the backlog grew to 5,000 and overflowed); what is still
#: lost is counted from the sequence numbers.
RECORD_QOS = STREAM_SUB
#: most messages one callback takes from its queue (reader plus writer history)
DRAIN_MAX = 10_000 + STREAM_DEPTH

#: contiguous samples outside the buffered timeline that mean a restarted stream
RESTART_AFTER = 100
#: the largest step time a builtin_interfaces/Time (int32 seconds) holds [s]
MAX_STAMP = 2.0 ** 31 - 1


def _session(msg) -> int:
    """The run a sample belongs to (``tag.session``, 0 = untagged)."""
    tag = getattr(msg, "tag", None)
    return int(getattr(tag, "session", 0) or 0)


#: the identifier's health on /diagnostics (agb_common/diagnostics.py)
DIAGNOSTICS = [
    Check("rejected_non_physical", WARN, "rejected non-physical samples"),
    Check("rejected_step", WARN, "rejected samples with an impossible step"),
    Check("rejected_foreign", WARN, "samples of another run"),
    Check("lost", WARN, "samples lost in transit"),
    Check("failures", ERROR, "identification failures"),
]


class IdentifierNode(Node):
    def __init__(self, **kwargs):
        super().__init__("identifier", **kwargs)
        # ranges checked; null sample_time / gap: the plant's step and the bearing clearance
        self.cfg = IdentificationConfig.from_params(load_node_params(self, "identification"))
        self.dt, self.gap, self.window = self.cfg.dt, self.cfg.gap, self.cfg.window
        self.opts = self.cfg.stream_options()
        self.limits = self.cfg.limits
        self.max_samples = int(round(self.cfg.buffer / self.dt))
        self.max_step = int(MAX_STAMP / self.dt)
        self.disp: dict[int, tuple[float, float]] = {}
        self.speed: dict[int, tuple[float, float]] = {}
        self.force: dict[int, tuple[float, float]] = {}
        self.newest: int | None = None                  # newest accepted step
        self.rejected = 0                               # samples refused at the boundary
        self.rejected_by: dict[str, int] = {"non-physical": 0, "step": 0, "foreign": 0}
        self.session: int | None = None                 # run (tag.session) followed
        self.received = {"displacement": 0, "speed": 0, "impact_force": 0}   # messages handled
        self.lost = {"displacement": 0, "speed": 0, "impact_force": 0}       # sent, never arrived
        self.restarts = 0
        self.failures = 0                               # unexpected errors in the service
        self._seq: dict[str, dict | None] = {"displacement": None, "speed": None, "impact_force": None}
        self.force_unknown: list[tuple[int, int]] = []  # (a, b): force of steps a < k < b unknown
        self._outside: list[list] = []                  # [kind, step, value, session, counted as]
        self.last_estimate: ModalEstimate | None = None
        self.pub = self.create_publisher(ModalEstimate, "modal_estimate", 10)
        self._subs = {}
        for topic, mtype, cb in (("displacement", DiscDisplacement, self._on_disp),
                                 ("speed", RotorSpeed, self._on_speed),
                                 ("impact_force", ImpactForce, self._on_force)):
            self._subs[topic] = self.create_subscription(mtype, topic, partial(self._drain, topic, cb),
                                                         RECORD_QOS)
        self.create_service(RunIdentification, "run_identification", self._on_run)
        # run_identification: an allowed caller, or with a loop key a key holder (README threat model)
        from agb_common.loop_link import CallGuard
        self.calls = CallGuard(self, session=lambda: self.session or 0)
        self.diagnostics = Diagnostics(self, "identifier", self.health, DIAGNOSTICS)

    def health(self) -> dict:
        """Counters reported on /diagnostics."""
        return {"buffered_steps": len(self.disp), "received": sum(self.received.values()),
                "rejected_non_physical": self.rejected_by["non-physical"],
                "rejected_step": self.rejected_by["step"], "rejected_foreign": self.rejected_by["foreign"],
                "lost": sum(self.lost.values()), "restarts": self.restarts, "failures": self.failures}

    # -- recording -----------------------------------------------------------
    def _drain(self, topic, handler, msg) -> None:
        """Handle ``msg`` and then everything already queued on ``topic``
        (``take_message`` is what the executor and ``rclpy.wait_for_message`` call).
        The callback takes the message only: rclpy 7.1's EventsExecutor fails on
        callbacks that also take the message info (SystemError, tried here), so the
        sequence numbers come from the messages taken here."""
        sub = self._subs[topic]
        info = None
        for _ in range(DRAIN_MAX):
            self.received[topic] += 1
            if info is not None:
                self._sequence(topic, info, int(msg.step))
            handler(msg)
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, sub.raw)
            if got is None:
                return
            msg, info = got

    def _sequence(self, topic: str, info, step: int) -> None:
        """Count messages the publisher sent that never arrived: its sequence
        number minus the messages received since its first one (counted when the
        topic has one publisher, the plant). On ``impact_force`` the steps between
        the force samples around a loss have an unknown force."""
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if not seq:
            return
        n = self.received[topic]
        st = self._seq[topic]
        # the first one, or a new publisher: what it sent before cannot be told from
        # what a late-joining subscriber never asked for, so counting starts here
        if st is None or seq <= st["max"]:
            self._seq[topic] = {"offset": seq - n, "max": seq, "lost": 0, "step": step}
            return
        st["max"] = seq
        lost = seq - st["offset"] - n
        if lost > st["lost"]:
            if self.count_publishers(self._subs[topic].topic_name) != 1:
                st["offset"] = seq - n                # interleaved publishers: not a loss
            else:
                gap = lost - st["lost"]
                self.lost[topic] += gap
                if topic == "impact_force":
                    self.force_unknown.append((st["step"], step))
                self.get_logger().warning(f"{gap} {topic} message(s) lost before step {step} "
                                          f"({self.lost[topic]} so far)", throttle_duration_sec=1.0)
            st["lost"] = seq - st["offset"] - n
        st["step"] = step

    def _reject(self, why: str, text: str) -> None:
        self.rejected += 1
        self.rejected_by[why] += 1
        self.get_logger().warning(f"rejected {text} ({self.rejected} so far)", throttle_duration_sec=1.0)

    def _keep(self, buf: dict, step: int, value, kind: str, session: int = 0) -> None:
        if not self.limits.ok(value[0], value[1], kind):
            self._reject("non-physical", f"{kind} sample {value} at step {step}: non-finite or outside "
                         f"{self.limits.describe()}")
            return
        if not 0 <= step <= self.max_step:
            self._reject("step", f"{kind} sample with step {step}: outside [0, {self.max_step}] "
                         f"({MAX_STAMP:.0f} s of time stamps)")
            return
        if self.session is None:
            self.session = session
        if session != self.session or (self.newest is not None and not (
                self.newest - self.max_samples < step <= self.newest + self.max_samples)):
            self._outside_timeline(buf, step, value, kind, session)
            return
        self._outside.clear()
        self._store(buf, step, value)

    def _store(self, buf: dict, step: int, value) -> None:
        buf[step] = value
        if self.newest is None or step > self.newest:
            self.newest = step
        if len(buf) > self.max_samples + 100:              # prune in batches
            cut = self.newest - self.max_samples
            for k in [k for k in buf if k <= cut]:
                del buf[k]
            self.force_unknown = [(a, b) for a, b in self.force_unknown if b > cut]

    def _outside_timeline(self, buf: dict, step: int, value, kind: str, session: int) -> None:
        """A sample of another run or far from the buffered steps: a corrupt or
        foreign sample, or the stream restarted (a new plant). RESTART_AFTER
        contiguous displacement samples of one run decide it."""
        entry = [kind, step, value, session, None]      # None: not counted (yet)
        self._outside.append(entry)
        disp = [(k, s) for kd, k, _, s, _ in self._outside if kd == "displacement"][-RESTART_AFTER:]
        switch = (len(disp) == RESTART_AFTER and len({s for _, s in disp}) == 1
                  and np.all(np.diff([k for k, _ in disp]) == 1))
        if not switch:
            why = "foreign" if session != self.session else "step"
            entry[4] = why
            self._reject(why, f"{kind} sample with step {step}: " + (
                f"from another run (session {session:016x}, following {self.session:016x})"
                if why == "foreign" else
                f"outside the buffered timeline (newest {self.newest}, buffer {self.max_samples} steps)"))
            if len(self._outside) > 4 * RESTART_AFTER:
                del self._outside[:RESTART_AFTER]
            return
        last, new_session = disp[-1]
        held = [e for e in self._outside if e[3] == new_session and abs(e[1] - last) <= self.max_samples]
        dropped = len(self.disp)
        self.get_logger().warning(f"the stream restarted at step {disp[0][0]} (session {new_session:016x}; "
                                  f"was {self.session:016x}, newest step {self.newest}): {dropped} buffered "
                                  "samples of the old stream dropped")
        self.clear()
        self.restarts += 1
        self.newest = None
        self.session = new_session
        for kd, k, v, _, why in held:
            if why is not None:                      # counted as rejected while undecided
                self.rejected -= 1
                self.rejected_by[why] -= 1
            self._store({"displacement": self.disp, "speed": self.speed, "force": self.force}[kd], k, v)

    def _on_disp(self, msg: DiscDisplacement) -> None:
        self._keep(self.disp, int(msg.step), (msg.x, msg.y), "displacement", _session(msg))

    def _on_speed(self, msg: RotorSpeed) -> None:
        self._keep(self.speed, int(msg.step), (msg.omega, msg.angle), "speed", _session(msg))

    def _on_force(self, msg: ImpactForce) -> None:
        self._keep(self.force, int(msg.step), (msg.fx, msg.fy), "force", _session(msg))

    def clear(self) -> None:
        """Forget the buffered samples (the counters stay)."""
        self.disp.clear(), self.speed.clear(), self.force.clear()
        self.force_unknown.clear()
        self._outside.clear()

    def stream(self):
        """(steps, y, angle, omega, force, valid) over the buffered span: every
        step from the oldest to the newest displacement-and-speed sample;
        ``valid`` is False where the displacement or the speed is missing or the
        force is unknown (values there are 0)."""
        both = [k for k in self.disp if k in self.speed]
        if not both:
            raise IdentificationError("no displacement and speed samples recorded "
                                      "(is the plant publishing `displacement` and `speed`?)")
        k0, k1 = min(both), max(both)
        steps = np.arange(k0, k1 + 1)
        n = steps.size
        y, sp, force = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
        valid = np.zeros(n, bool)
        for k in both:
            i = k - k0
            y[i], sp[i] = self.disp[k], self.speed[k]
            valid[i] = True
        for k, f in self.force.items():
            if k0 <= k <= k1:
                force[k - k0] = f
        for a, b in self.force_unknown:
            valid[max(a + 1 - k0, 0):max(b - k0, 0)] = False
        return steps, y, sp[:, 1], sp[:, 0], force, valid

    def counters(self) -> str:
        lost = ", ".join(f"{v} {k}" for k, v in self.lost.items() if v)
        return (f"lost {lost or 'none'}; rejected {self.rejected}"
                + (f" ({', '.join(f'{v} {k}' for k, v in self.rejected_by.items() if v)})"
                   if self.rejected else "")
                + (f"; {self.restarts} stream restart(s)" if self.restarts else ""))

    # -- identification ----------------------------------------------------------
    def identify(self, window: float = 0.0):
        """Run the fit on the buffers: (ModalEstimate, StreamResult, steps);
        raises IdentificationError on bad or missing records."""
        if not (math.isfinite(window) and 0 <= window <= self.cfg.buffer):
            raise IdentificationError(f"window must lie in [0, {self.cfg.buffer:g}] s (0 = default "
                                      f"{self.window:g} s; the node keeps node.buffer = "
                                      f"{self.cfg.buffer:g} s), got {window}")
        steps, y, angle, omega, force, valid = self.stream()
        res = identify_stream(y, angle, omega, force, self.dt, window=window or self.window,
                              valid=valid, **self.opts)
        fit = res.fit
        if fit.freq_hz.size == 0:
            raise IdentificationError("the identified model has no oscillatory mode")
        msg = ModalEstimate(omega=float(res.omega), natural_frequency=[float(v) for v in fit.freq_hz],
                            damping_ratio=[float(v) for v in fit.zeta],
                            whirl=[check_enum(ModalEstimate, "WHIRL", w, "whirl") for w in fit.whirl],
                            fit_quality=float(fit.fit_quality),
                            iterations=int(fit.iterations), converged=bool(fit.converged))
        msg.header.stamp = stamp(int(steps[-1]) * self.dt)
        msg.header.frame_id = "disc"
        return msg, res, steps

    def _on_run(self, req, resp):
        why = self.calls.check(req, "run_identification")
        if why:
            resp.success, resp.message = False, f"refused: {why}"
            return resp
        try:
            est, res, steps = self.identify(float(req.window))
        except IdentificationError as exc:
            resp.success = False
            resp.message = f"identification not possible: {exc} [{self.counters()}]"
            self.get_logger().warning(resp.message)
            return resp
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:   # numerical failure
            resp.success = False
            resp.message = f"identification failed: {exc} [{self.counters()}]"
            self.get_logger().error(resp.message)
            return resp
        except Exception as exc:       # never let one request kill the recorder: say it, count it
            self.failures += 1
            resp.success = False
            resp.message = f"identification failed with an internal error: {exc!r} ({self.failures} so far)"
            self.get_logger().error(resp.message + "\n" + traceback.format_exc())
            return resp
        fit = res.fit
        resp.success = True
        resp.estimate = est
        modes = ", ".join(f"{f:.2f} Hz / zeta {z:.4f}{' ' + w if w else ''}"
                          for f, z, w in zip(fit.freq_hz, fit.zeta, fit.whirl))
        k0 = int(steps[0])
        spans = ", ".join(f"{name} steps {k0 + a}-{k0 + b - 1}" for name, (a, b) in res.spans.items())
        resp.message = (f"{modes}; fit {fit.fit_quality:.1f} %, {fit.iterations} iterations, "
                        f"{'converged' if fit.converged else 'NOT converged'}, {fit.seconds * 1e3:.0f} ms; "
                        f"{spans}; {res.missing} of {steps.size} buffered steps missing; {self.counters()}"
                        + ("; " + "; ".join(res.warnings) if res.warnings else ""))
        self.last_estimate = est
        self.pub.publish(est)
        self.get_logger().info(resp.message)
        return resp


def main(args=None) -> int:
    return run_node(IdentifierNode, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
