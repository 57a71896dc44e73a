"""Cost of one simulated sample of the lock-stepped loop over ROS 2, against its floors.

    python bench/bench_ros_loop.py [--long]

Measured in the same run (threads pinned to 1, nodes in one process):
  * the loop: a PID run-up through the real nodes (plant, valves, controller, run-up
    profile, recorder writing the bag), wall time per simulated step, against the
    floor: a bare ping-pong over the same number of hops (plant -> controller ->
    valves -> plant: 3 with ``loop.valves: node``, 2 with ``internal``) with the same
    message types, QoS and executor, spun the same way; and the real-time factor
    (simulated time / wall time at Ts = 0.2 ms; above 1 is faster than the rig);
  * the same loop with the single-threaded executor and with the 2-DOF plant;
  * the plant core alone (``PlantSimulation.step`` with the valves in process) for
    fe_linear, fe_reduced and equivalent_2dof, against the 200 us sample budget.
Wall times are best of repeats; CPU times (``time.process_time``, all threads of the
process) are printed too: on a shared machine they are what other load disturbs least.
``--long`` adds the issue's 60,000-step PID run-up (12 s of simulated time).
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


def loop_step_s(executor, model="fe_linear", start=1000, end=3000, rate=4000, valves=None):
    """(wall time per step while stepping, steps, CPU time of the whole run-up incl. set-up);
    ``valves``: ``loop.valves`` (node: 3 hops per step, internal: 2), default plant.yaml's."""
    from agb_tools.runup import RunupConfig, run_runup
    os.environ["AGB_EXECUTOR"] = executor
    c0 = time.process_time()
    with tempfile.TemporaryDirectory() as d:
        r = run_runup(RunupConfig(mode="pid", start_rpm=start, end_rpm=end, rate_rpm_s=rate,
                                  dwell=0.02, hold=0.02, bag=Path(d) / "b",
                                  namespace=f"/bench_{executor}_{model}_{end}",
                                  plant_overrides=[f"model={model}"] + ([f"loop.valves={valves}"] if valves else [])))
    cpu = time.process_time() - c0
    os.environ["AGB_EXECUTOR"] = "events"
    return r.wall_time / r.steps, r.steps, cpu


def loop_cpu_per_step(executor, model="fe_linear"):
    """CPU time (all threads of this process) per step, set-up removed: the difference of
    two run-ups of different lengths. On a shared machine CPU time is the figure the
    other load disturbs least (wall time includes waiting for a core)."""
    _, n1, c1 = loop_step_s(executor, model, end=3000)
    _, n2, c2 = loop_step_s(executor, model, end=5000)
    return (c2 - c1) / (n2 - n1)


def pingpong_s(hops: int, executor: str, trips: int = 3000, warm: int = 200):
    """(wall, CPU) time per round trip of a ring of ``hops`` nodes passing the loop's
    messages (DiscDisplacement -> ValveCommand [-> ValveState] -> back), each node
    answering in its subscription callback, the loop's QoS and executor, spun like
    run_runup."""
    import rclpy
    from rclpy.node import Node

    from agb_msgs.msg import DiscDisplacement, ValveCommand, ValveState
    from agb_common.qos import STREAM_PUB, STREAM_SUB
    from agb_common.ros_common import make_executor

    types = [DiscDisplacement, ValveCommand, ValveState][:hops] if hops >= 2 else None
    os.environ["AGB_EXECUTOR"] = executor
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=[])
    state = {"k": 0, "t": None, "t_end": None, "c": None, "c_end": None}
    nodes = []
    try:
        for i in range(hops):
            nodes.append(Node(f"pp{i}", context=ctx, namespace=f"/pingpong{hops}"))
        pubs = [nd.create_publisher(types[i], f"hop{i}", STREAM_PUB) for i, nd in enumerate(nodes)]

        def relay(i):
            out_t, pub = types[i], pubs[i]

            def cb(msg):
                k = msg.step
                if i == 0:                                  # the 'plant': one trip done
                    state["k"] = k
                    if k == warm:
                        state["t"], state["c"] = time.perf_counter(), time.process_time()
                    if k == warm + trips:
                        state["t_end"], state["c_end"] = time.perf_counter(), time.process_time()
                        return
                    k += 1
                m = out_t()
                m.step = k
                pub.publish(m)
            return cb

        for i, nd in enumerate(nodes):
            prev = (i - 1) % hops
            nd.create_subscription(types[prev], f"hop{prev}", relay(i), STREAM_SUB)
        ex = make_executor(ctx)
        for nd in nodes:
            ex.add_node(nd)
        t_start = time.monotonic()
        while pubs[0].get_subscription_count() < 1 or any(p.get_subscription_count() < 1 for p in pubs):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() - t_start > 20:
                raise RuntimeError("ping-pong peers did not match")
        first = types[0]()
        first.step = 0
        pubs[0].publish(first)
        while state["t_end"] is None:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() - t_start > 120:
                raise RuntimeError(f"ping-pong stalled at trip {state['k']}")
        return (state["t_end"] - state["t"]) / trips, (state["c_end"] - state["c"]) / trips
    finally:
        for nd in nodes:
            nd.destroy_node()
        rclpy.try_shutdown(context=ctx)
        os.environ["AGB_EXECUTOR"] = "events"


def rt(step_s: float) -> str:
    f = TS / step_s
    return f"{f:.2f}x real time" + (f" ({1 / f:.2f}x slower than the rig)" if f < 1 else "")


def main():
    rep = Report("ros_loop")
    from agb_common.params import load
    valves = load("plant").str("loop.valves")
    hops = 3 if valves == "node" else 2
    print(f"load average {os.getloadavg()[0]:.2f}; loop.valves = {valves}: {hops} hops per step")
    # interleave loop and floor so both see the same load; best of three each
    other = "internal" if valves == "node" else "node"
    loops, floors, loops2, floors2 = [], [], [], []
    for _ in range(3):
        loops.append(loop_step_s("events"))
        floors.append(pingpong_s(hops, "events"))
        loops2.append(loop_step_s("events", valves=other))
        floors2.append(pingpong_s(5 - hops, "events"))
    ev, n, _ = min(loops)
    fl = min(f[0] for f in floors)
    fl_cpu = min(f[1] for f in floors)
    rep.add(f"ROS loop, fe_linear, PID, bag recorded, events executor ({n} steps)", ev,
            median=float(np.median([x[0] for x in loops])), n=3, floor=fl,
            floor_label=f"{hops}-hop ping-pong, same executor", real_time=TS / ev)
    rep.note(f"  -> {rt(ev)}; the floor alone would be {rt(fl)}")
    # issue 15: the cost of the valve node's hop, against what the hop costs a bare ring
    ev2v, n2v, _ = min(loops2)
    fl2 = min(f[0] for f in floors2)
    rep.add(f"ROS loop, the same with loop.valves = {other} ({5 - hops} hops, {n2v} steps)", ev2v,
            median=float(np.median([x[0] for x in loops2])), n=3, floor=fl2,
            floor_label=f"{5 - hops}-hop ping-pong, same executor", real_time=TS / ev2v)
    (l3, f3), (l2, f2) = ((ev, fl), (ev2v, fl2)) if hops == 3 else ((ev2v, fl2), (ev, fl))
    rep.note(f"  -> the valve node's hop costs {1e6 * (l3 - l2):.1f} us per step in the loop "
             f"(3 hops {1e6 * l3:.1f} us - 2 hops {1e6 * l2:.1f} us); a bare hop costs {1e6 * (f3 - f2):.1f} us "
             f"(3-hop ping-pong {1e6 * f3:.1f} us - 2-hop {1e6 * f2:.1f} us)")
    cpu = min(loop_cpu_per_step("events") for _ in range(2))
    rep.add("  the same, CPU time per step (all threads; set-up removed)", cpu, n=2, floor=fl_cpu,
            floor_label=f"{hops}-hop ping-pong CPU time per trip")
    st, _, _ = loop_step_s("single")
    fs = pingpong_s(hops, "single", trips=1000)
    rep.add("ROS loop, fe_linear, SingleThreadedExecutor", st, n=1, floor=fs[0],
            floor_label=f"{hops}-hop ping-pong, SingleThreadedExecutor")
    ev2, _, _ = loop_step_s("events", "equivalent_2dof")
    rep.add("ROS loop, equivalent_2dof, events executor", ev2, n=1, floor=fl,
            floor_label=f"{hops}-hop ping-pong, events")
    for model, label in (("fe_linear", "144 states"), ("fe_reduced", "modal reduction"),
                         ("equivalent_2dof", "2-DOF")):
        t = min((core_step_s(model) for _ in range(3)), key=lambda x: x[1])
        rep.add(f"plant core step (PlantSimulation.step), {model} ({label}) + valves", t[0], n=3,
                floor=TS, floor_label="the 200 us sample budget", cpu_s=t[1])
        rep.note(f"  CPU time {t[1] * 1e6:.1f} us = {t[1] / TS:.2f}x the budget")
    if "--long" in sys.argv:
        lg, nl, _ = loop_step_s("events", start=1000, end=11000, rate=10000 / 12.0 * 1.0)
        rep.add(f"ROS loop, 60k-step PID run-up, fe_linear, events ({nl} steps)", lg, n=1, floor=fl,
                floor_label=f"{hops}-hop ping-pong, events", real_time=TS / lg)
        rep.note(f"  -> {rt(lg)}")
    rep.note(f"load average at the end {os.getloadavg()[0]:.2f}")
    rep.emit()


if __name__ == "__main__":
    main()
