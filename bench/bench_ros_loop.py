"""Cost of one simulated sample of the lock-stepped loop over ROS 2, against its floors.

    python bench/bench_ros_loop.py         (or: agb bench ros_loop; AGB_BENCH_FULL=1 for all figures)

The default run gives issue 10's must-show figures in one command: the floors, the
loop, the 60,000-step PID run-up with its bag, and the main job (scripts/quickstart.sh).

Measured in the same run (threads pinned to 1, nodes in one process):
  * the floors: a bare ping-pong over the same number of hops as the loop (plant ->
    controller -> valves -> plant: 3 with ``loop.valves: node``, 2 with ``internal``)
    with the loop's message types, QoS and executor, spun the same way
    (spin_until_future_complete), once with message objects (rclpy converts to and from
    CDR at every hop; the floor issue 10 was written against) and once with raw CDR bytes
    (the loop's transport since issue 10: the stricter floor);
  * the loop: a PID run-up through the real nodes (plant, valves, controller, run-up
    profile, recorder writing the bag; keyed, as ``agb runup``), wall time per simulated
    step from the first step to the end, against both floors, and the real-time factor
    (simulated time / wall time at Ts = 0.2 ms; above 1 is faster than the rig);
  * the 60,000-step PID run-up (1,000 -> 11,000 rpm, 12 s simulated), the same way;
  * the main job: ``bash scripts/quickstart.sh`` on the set-up checkout, wall time
    (its set-up check included, and printed on its own), against the issue's 10 s;
  * with AGB_BENCH_FULL=1 also: the loop with the other ``loop.valves`` (the valve
    node's hop), CPU per step by two lengths, the single-threaded executor, the 2-DOF
    plant, and the plant core alone against the 200 us sample budget.
Wall times are best of repeats; CPU times (``time.process_time``, all threads of the
process) are printed too: on a shared machine they are what other load disturbs least.
"""
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"
os.environ.setdefault("HOME", "/tmp")

import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from benchlib import Report  # noqa: E402

TS = 2e-4          # [s] the rig's sample time (plant.yaml step.dt)


def core_step_s(model, n=5000):
    """(wall, CPU) time per PlantSimulation.step."""
    from agb_common.params import load
    from agb_plant_sim.plant import PlantSimulation
    sim = PlantSimulation(load("plant", [f"model={model}"]))
    sim.set_speed(700.0)
    u = np.zeros(2)
    for _ in range(200):
        sim.step(u)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        sim.step(u)
    return (time.perf_counter() - t0) / n, (time.process_time() - c0) / n


def loop_step_s(executor, model="fe_linear", start=1000, end=3000, rate=4000, valves=None, dwell=0.02,
                hold=0.02):
    """(wall time per step while stepping, steps, CPU time of the whole run-up incl. set-up,
    CPU time per step while stepping); ``valves``: ``loop.valves`` (node: 3 hops per step,
    internal: 2), default plant.yaml's. Wall and CPU per step are measured from the plant's
    first step to its end (the start-up handshake excluded; RunupResult.step_*_time)."""
    from agb_tools.runup import RunupConfig, run_runup
    os.environ["AGB_EXECUTOR"] = executor
    c0 = time.process_time()
    with tempfile.TemporaryDirectory() as d:
        r = run_runup(RunupConfig(mode="pid", start_rpm=start, end_rpm=end, rate_rpm_s=rate,
                                  dwell=dwell, hold=hold, bag=Path(d) / "b",
                                  namespace=f"/bench_{executor}_{model}_{end}",
                                  plant_overrides=[f"model={model}"] + ([f"loop.valves={valves}"] if valves else [])))
    cpu = time.process_time() - c0
    os.environ["AGB_EXECUTOR"] = "events"
    return r.step_wall_time / r.steps, r.steps, cpu, r.step_cpu_time / r.steps


def step_breakdown(end=6000):
    """Where a step's CPU time goes: a PID run-up (1,000 -> ``end`` rpm, as loop_step_s)
    with every subscription callback wrapped in a thread-CPU-time counter. Returns
    (CPU per step of the process, [(node:topic, CPU per step, calls per step), ...]
    largest first); what is not in a callback is the executor and DDS (take, events,
    listeners). The wrapper itself costs about 0.2 us a call."""
    import collections

    import rclpy.node
    acc: dict = collections.defaultdict(lambda: [0, 0.0])
    clock = time.thread_time
    orig = rclpy.node.Node.create_subscription

    def counted(self, msg_type, topic, callback, *a, **k):
        rec = acc[f"{self.get_name()}:{topic.rsplit('/', 1)[-1]}"]

        def cb(msg, callback=callback, rec=rec):
            t = clock()
            callback(msg)
            rec[1] += clock() - t
            rec[0] += 1
        return orig(self, msg_type, topic, cb, *a, **k)
    rclpy.node.Node.create_subscription = counted
    try:
        from agb_tools.runup import RunupConfig, run_runup
        with tempfile.TemporaryDirectory() as d:
            r = run_runup(RunupConfig(mode="pid", start_rpm=1000, end_rpm=end, rate_rpm_s=4000, dwell=0.02,
                                      hold=0.02, bag=Path(d) / "b", namespace="/bench_breakdown"))
    finally:
        rclpy.node.Node.create_subscription = orig
    n = r.steps
    rows = sorted(((k, v[1] / n, v[0] / n) for k, v in acc.items() if v[0]), key=lambda x: -x[1])
    return r.step_cpu_time / n, rows


def loop_cpu_per_step(executor, model="fe_linear"):
    """CPU time (all threads of this process) per step, set-up removed: the difference of
    two run-ups of different lengths. On a shared machine CPU time is the figure the
    other load disturbs least (wall time includes waiting for a core)."""
    _, n1, c1, _ = loop_step_s(executor, model, end=3000)
    _, n2, c2, _ = loop_step_s(executor, model, end=5000)
    return (c2 - c1) / (n2 - n1)


def pingpong_s(hops: int, executor: str, trips: int = 3000, warm: int = 200, raw: bool = False,
               topology: bool = False):
    """(wall, CPU) time per round trip of a ring of ``hops`` nodes passing the loop's
    messages (DiscDisplacement -> ValveCommand [-> ValveState] -> back), each node
    answering in its subscription callback, the loop's QoS and executor, spun like
    run_runup (spin_until_future_complete). ``raw``: the messages as serialised bytes
    (raw subscriptions, bytes published: the loop's transport since issue 10), else as
    message objects (rclpy converts each to and from CDR). ``topology`` (3 hops, raw):
    also the loop's other traffic per step, with callbacks that only count bytes: the
    'plant' publishes a RotorSpeed before each DiscDisplacement and a BearingState every
    5th trip; a 'runup' node reads speed, displacement and bearing state, a 'recorder'
    node the three hops, speed and bearing state (10 deliveries and 4 publishes a step,
    as in a PID run-up): the transport of this design alone, what the loop cannot beat."""
    import struct

    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rclpy.task import Future

    from agb_common.loop_codec import codec
    from agb_common.qos import STREAM_PUB, STREAM_SUB
    from agb_common.ros_common import make_executor
    from agb_msgs.msg import BearingState, DiscDisplacement, RotorSpeed, ValveCommand, ValveState
    types = [DiscDisplacement, ValveCommand, ValveState][:hops] if hops >= 2 else None
    if topology and not (raw and hops == 3):
        raise ValueError("the topology floor is the 3-hop loop on raw bytes")
    ns = f"/pingpong{hops}{'t' if topology else 'r' if raw else 'o'}"
    os.environ["AGB_EXECUTOR"] = executor
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    state = {"k": 0, "t": None, "t_end": None, "c": None, "c_end": None}
    done = Future()
    nodes = []
    step_at = struct.Struct("<Q")
    try:
        for i in range(hops):
            nodes.append(Node(f"pp{i}", context=ctx, namespace=ns))
        pubs = [nd.create_publisher(types[i], f"hop{i}", STREAM_PUB) for i, nd in enumerate(nodes)]
        side = {}                        # topology: the plant's other per-step topics
        if topology:
            for name, t in (("speed", RotorSpeed), ("bearing", BearingState)):
                side[name] = (nodes[0].create_publisher(t, name, STREAM_PUB), serialize_message(t()))
            got = [0]

            def count(msg):
                got[0] += len(msg)
            kinds = {"hop0": DiscDisplacement, "hop1": ValveCommand, "hop2": ValveState,
                     "speed": RotorSpeed, "bearing": BearingState}
            for name, reads in (("runup", ("hop0", "speed", "bearing")),
                                ("recorder", ("hop0", "hop1", "hop2", "speed", "bearing"))):
                nd = Node(name, context=ctx, namespace=ns)
                nodes.append(nd)
                for topic in reads:
                    nd.create_subscription(kinds[topic], topic, count, STREAM_SUB, raw=True)

        def relay(i):
            out_t, pub = types[i], pubs[i]
            template = bytearray(serialize_message(out_t()))
            at = codec(out_t.__name__).body_offset(template)     # the step: the first field after the header
            at_in = codec(types[(i - 1) % hops].__name__).body_offset(template)   # empty frame_id in all

            def cb(msg):
                k = step_at.unpack_from(msg, at_in)[0] if raw else msg.step
                if i == 0:                                  # the 'plant': one trip done
                    state["k"] = k
                    if k == warm:
                        state["t"], state["c"] = time.perf_counter(), time.process_time()
                    if k == warm + trips:
                        state["t_end"], state["c_end"] = time.perf_counter(), time.process_time()
                        done.set_result(True)
                        return
                    k += 1
                if raw:
                    if i == 0 and side:
                        side["speed"][0].publish(side["speed"][1])
                        if k % 5 == 0:
                            side["bearing"][0].publish(side["bearing"][1])
                    step_at.pack_into(template, at, k)
                    pub.publish(bytes(template))
                else:
                    m = out_t()
                    m.step = k
                    pub.publish(m)
            return cb

        for i, nd in enumerate(nodes[:hops]):
            prev = (i - 1) % hops
            nd.create_subscription(types[prev], f"hop{prev}", relay(i), STREAM_SUB, raw=raw)
        ex = make_executor(ctx)
        for nd in nodes:
            ex.add_node(nd)
        t_start = time.monotonic()
        readers = [1 + 2 * topology, 1 + topology, 1 + topology][:hops]
        while any(p.get_subscription_count() < n for p, n in zip(pubs, readers)) or any(
                p.get_subscription_count() < 2 for p, _ in side.values()):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() - t_start > 20:
                raise RuntimeError("ping-pong peers did not match")
        first = types[0]()
        first.step = 0
        pubs[0].publish(first)
        ex.spin_until_future_complete(done, timeout_sec=120.0)
        if state["t_end"] is None:
            raise RuntimeError(f"ping-pong stalled at trip {state['k']}")
        return (state["t_end"] - state["t"]) / trips, (state["c_end"] - state["c"]) / trips
    finally:
        for nd in nodes:
            nd.destroy_node()
        rclpy.try_shutdown(context=ctx)
        os.environ["AGB_EXECUTOR"] = "events"


def main_job_s() -> tuple[float, float, str]:
    """(wall time of ``bash scripts/quickstart.sh`` on the set-up checkout [s], of its set-up
    check alone [s], its summary): the main job as a user runs it, bags into a temporary folder."""
    import subprocess
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ)
    t0 = time.perf_counter()
    subprocess.run(["bash", str(root / "scripts" / "setup.sh")], env=env, check=True, capture_output=True)
    setup = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        env["AGB_OUT"] = d
        t0 = time.perf_counter()
        p = subprocess.run(["bash", str(root / "scripts" / "quickstart.sh"), "--quiet"], env=env, check=True,
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
    summary = "\n".join(ln for ln in p.stdout.splitlines() if "peak" in ln and "um at" in ln)
    return wall, setup, summary


def rt(step_s: float) -> str:
    f = TS / step_s
    return f"{f:.2f}x real time" + (f" ({1 / f:.2f}x slower than the rig)" if f < 1 else "")


def main():
    rep = Report("ros_loop")
    from agb_common.params import load
    full = os.environ.get("AGB_BENCH_FULL", "") not in ("", "0")
    valves = load("plant").str("loop.valves")
    hops = 3 if valves == "node" else 2
    print(f"load average {os.getloadavg()[0]:.2f}; loop.valves = {valves}: {hops} hops per step; "
          f"{'all figures' if full else 'the must-show figures (AGB_BENCH_FULL=1: all)'}", flush=True)
    # interleave the loop and its floors so both see the same load; best of three each
    loops, floors, floors_raw, floors_topo = [], [], [], []
    for _ in range(3):
        floors.append(pingpong_s(hops, "events"))
        floors_raw.append(pingpong_s(hops, "events", raw=True))
        if hops == 3:
            floors_topo.append(pingpong_s(hops, "events", raw=True, topology=True))
        loops.append(loop_step_s("events"))
    fl, fl_cpu = min(f[0] for f in floors), min(f[1] for f in floors)
    flr, flr_cpu = min(f[0] for f in floors_raw), min(f[1] for f in floors_raw)
    rep.add(f"floor: {hops}-hop ping-pong, events executor, message objects", fl, n=3,
            cpu_s=fl_cpu)
    rep.add(f"floor: {hops}-hop ping-pong, events executor, raw CDR bytes", flr, n=3, cpu_s=flr_cpu)
    flt = min(f[0] for f in floors_topo) if floors_topo else None
    if flt is not None:
        rep.add("floor: the loop's topology (3 hops + the run-up's and recorder's readers, 10 deliveries and "
                "4 publishes a step), raw, callbacks doing nothing", flt, n=3, cpu_s=min(f[1] for f in floors_topo))
    ev, n, _, ev_cpu = min(loops)
    for floor, what in ((fl, "message objects"), (flr, "raw CDR")):
        rep.add(f"ROS loop, fe_linear, PID, bag recorded, keyed ({n} steps)", ev,
                median=float(np.median([x[0] for x in loops])), n=3, floor=floor,
                floor_label=f"{hops}-hop ping-pong ({what}), same executor", real_time=TS / ev)
    rep.note(f"  -> {rt(ev)}; the floors alone would be {rt(fl)} (objects), {rt(flr)} (raw); "
             f"CPU per step {ev_cpu * 1e6:.1f} us")
    # issue 10's must-show: 60,000 steps through the real nodes, the bag recorded
    lg, nl, _, lg_cpu = loop_step_s("events", start=1000, end=11000, rate=10000 / 12.0)
    fl2 = min(fl, pingpong_s(hops, "events")[0])
    flr2 = min(flr, pingpong_s(hops, "events", raw=True)[0])
    rep.add(f"ROS loop, {nl}-step PID run-up 1000-11000 rpm, bag recorded, keyed", lg, n=1, floor=flr2,
            floor_label=f"{hops}-hop ping-pong (raw CDR), same run", real_time=TS / lg, cpu_s=lg_cpu)
    rep.add(f"  the same against the {hops}-hop ping-pong of message objects", lg, n=1, floor=fl2,
            floor_label=f"{hops}-hop ping-pong (message objects), same run")
    if flt is not None:
        flt2 = min(flt, pingpong_s(hops, "events", raw=True, topology=True)[0])
        rep.add("  the same against the loop's topology with callbacks doing nothing", lg, n=1, floor=flt2,
                floor_label="topology floor (raw), same run: the rest is the nodes' Python work")
    rep.add("  the same against the 200 us sample (real time = 1)", lg, n=1, floor=TS,
            floor_label="Ts = 200 us (<= 0.4 is >= 2.5x real time)")
    rep.note(f"  -> {rt(lg)}; CPU per step {lg_cpu * 1e6:.1f} us (all threads of the process)")
    cpu, rows = step_breakdown()
    inside = sum(c for _, c, _ in rows)
    rep.add("ROS loop, CPU per step of a PID run-up (callbacks timed; breakdown below)", cpu, n=1,
            floor=flt or flr, floor_label="the loop's topology floor (raw)" if flt else "ping-pong floor (raw)",
            breakdown={k: c for k, c, _ in rows})
    rep.note("  " + ", ".join(f"{k} {c * 1e6:.1f}" for k, c, m in rows if c * 1e6 >= 0.5)
             + f" us; in callbacks {inside * 1e6:.1f} us, executor and DDS outside them "
             f"{(cpu - inside) * 1e6:.1f} us")
    wall, setup, summary = main_job_s()
    rep.add("main job: bash scripts/quickstart.sh (off, pid, lqr, pid_retuned), set up", wall, n=1,
            floor=10.0, floor_label="issue 10's 10 s", setup_check_s=setup)
    rep.note(f"  of which the set-up check (bash scripts/setup.sh on a set-up checkout) {setup:.2f} s")
    rep.note(summary)
    if full:
        other = "internal" if valves == "node" else "node"
        l2 = [loop_step_s("events", valves=other) for _ in range(2)]
        f2 = min(pingpong_s(5 - hops, "events", raw=True)[0] for _ in range(2))
        ev2v, n2v, _, _ = min(l2)
        rep.add(f"ROS loop, the same with loop.valves = {other} ({5 - hops} hops, {n2v} steps)", ev2v, n=2,
                floor=f2, floor_label=f"{5 - hops}-hop ping-pong (raw CDR), same executor", real_time=TS / ev2v)
        (l3, f3), (l2_, f2_) = ((ev, flr), (ev2v, f2)) if hops == 3 else ((ev2v, f2), (ev, flr))
        rep.note(f"  -> the valve node's hop costs {1e6 * (l3 - l2_):.1f} us per step in the loop "
                 f"(3 hops {1e6 * l3:.1f} us - 2 hops {1e6 * l2_:.1f} us); a bare hop costs "
                 f"{1e6 * (f3 - f2_):.1f} us (raw ping-pong)")
        cpu = min(loop_cpu_per_step("events") for _ in range(2))
        rep.add("ROS loop, CPU time per step (all threads; set-up removed by two lengths)", cpu, n=2,
                floor=flr_cpu, floor_label=f"{hops}-hop ping-pong (raw) CPU time per trip")
        st, _, _, _ = loop_step_s("single")
        fs = pingpong_s(hops, "single", trips=1000, raw=True)
        rep.add("ROS loop, fe_linear, SingleThreadedExecutor", st, n=1, floor=fs[0],
                floor_label=f"{hops}-hop ping-pong (raw), SingleThreadedExecutor")
        ev2, _, _, _ = loop_step_s("events", "equivalent_2dof")
        rep.add("ROS loop, equivalent_2dof, events executor", ev2, n=1, floor=flr,
                floor_label=f"{hops}-hop ping-pong (raw), events")
        for model, label in (("fe_linear", "144 states"), ("fe_reduced", "modal reduction"),
                             ("equivalent_2dof", "2-DOF")):
            t = min((core_step_s(model) for _ in range(3)), key=lambda x: x[1])
            rep.add(f"plant core step (PlantSimulation.step), {model} ({label}) + valves", t[0], n=3,
                    floor=TS, floor_label="the 200 us sample budget", cpu_s=t[1])
            rep.note(f"  CPU time {t[1] * 1e6:.1f} us = {t[1] / TS:.2f}x the budget")
    rep.note(f"load average at the end {os.getloadavg()[0]:.2f}")
    rep.emit()


if __name__ == "__main__":
    main()
