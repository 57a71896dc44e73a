"""Cost of authenticating the loop's messages (issue 16), against the cost of a step.

    python bench/bench_loop_auth.py [--no-runup]

Measured in the same run (threads pinned to 1):
  * per message: sign (canonical payload + keyed BLAKE2b-64) and verify from the
    message object, for each hot type; the recorder's check from the CDR bytes;
  * the replay guard per checked message;
  * per step, from those: what one lock-stepped step does with a key
    (plant: sign displacement and speed, verify valve_state; controller: verify
    the displacement and the speed, sign the command; valve node: verify the command, sign the
    state; run-up node: verify displacement and speed; recorder: check the four
    from their bytes; bearing_state every 5th step), against the step itself;
  * in context: a keyed PID run-up with the signing/checking calls timed (thread
    CPU time, per call and per step; the timer's own cost, about 0.2 us a call, is
    included), against the main thread's CPU time per step of that run;
  * the same PID run-up through the real nodes with and without the per-run key
    (CPU time per step, set-up removed: the difference of two run lengths each),
    so the measured difference can be compared with the sum of the parts. On a
    shared machine this difference is the noisiest figure (the same configuration
    varies by tens of percent from run to run); the in-context one is the best guide.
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

from benchlib import Report, best_of  # noqa: E402


def per_call(fn, n=200, repeats=300):
    """(best, median) seconds per call of ``fn``: many short repeats of ``n`` calls,
    whose best is the least disturbed by other load on a shared machine."""
    def loop():
        for _ in range(n):
            fn()
    b, m, _ = best_of(loop, repeats)
    return b / n, m / n


def samples():
    from agb_msgs.msg import BearingState, DiscDisplacement, LoopTag, RotorSpeed, ValveCommand, ValveState
    tag = LoopTag(sender=0x1234567890ABCDEF, session=0x0FEDCBA987654321)
    out = {"DiscDisplacement": DiscDisplacement(step=123456, x=1e-6, y=-2e-6, tag=tag),
           "RotorSpeed": RotorSpeed(step=123456, omega=700.0, angle=1.0, tag=tag),
           "ValveCommand": ValveCommand(step=123456, ux=0.1, uy=-0.2, tag=tag),
           "ValveState": ValveState(step=123456, position=np.full(4, 2e-5), gap=np.full(4, 2e-5),
                                    voltage=np.full(4, 5.0), command=np.full(4, 5.0),
                                    effective_voltage=np.full(4, 5.0), pd_filter_state=np.zeros(4),
                                    saturated=[False] * 4, tag=tag),
           "BearingState": BearingState(step=123455, ex=1e-6, ey=2e-6, fx=1.0, fy=2.0, tag=tag)}
    for m in out.values():
        m.header.stamp.sec, m.header.stamp.nanosec = 24, 691_200_000
        m.header.frame_id = "disc"
    return out


def runup_cpu_per_step(authenticate: bool) -> tuple[float, int]:
    """CPU time per step of a PID run-up (difference of two lengths: set-up removed)."""
    from agb_tools.runup import RunupConfig, run_runup
    res = []
    for end in (3000, 5000):
        c0 = time.process_time()
        with tempfile.TemporaryDirectory() as d:
            r = run_runup(RunupConfig(mode="pid", start_rpm=1000, end_rpm=end, rate_rpm_s=4000, dwell=0.02,
                                      hold=0.02, bag=Path(d) / "b", authenticate=authenticate,
                                      namespace=f"/bench_auth_{int(authenticate)}_{end}"))
        res.append((time.process_time() - c0, r.steps))
        assert r.authenticated == authenticate
    (c1, n1), (c2, n2) = res
    return (c2 - c1) / (n2 - n1), n2


def in_context() -> tuple[dict, float, int]:
    """Keyed PID run-up with LoopAuth.sign/verify/verify_cdr and ReplayGuard.fresh
    timed: ({name: (calls, total s)}, main-thread CPU s of the run, steps)."""
    from agb_plant_sim import loop_auth
    from agb_tools.runup import RunupConfig, run_runup
    acc: dict = {}
    saved = []

    def wrap(cls, name):
        f = getattr(cls, name)
        saved.append((cls, name, f))

        def timed(*a, **k):
            t0 = time.thread_time_ns()
            try:
                return f(*a, **k)
            finally:
                e = acc.setdefault(name, [0, 0])
                e[0] += 1
                e[1] += time.thread_time_ns() - t0
        setattr(cls, name, timed)
    for n in ("sign", "verify", "verify_cdr"):
        wrap(loop_auth.LoopAuth, n)
    wrap(loop_auth.ReplayGuard, "fresh")
    try:
        t0 = time.thread_time()
        with tempfile.TemporaryDirectory() as d:
            r = run_runup(RunupConfig(mode="pid", start_rpm=1000, end_rpm=5000, rate_rpm_s=4000, dwell=0.02,
                                      hold=0.02, bag=Path(d) / "b", namespace="/bench_auth_ctx"))
        total = time.thread_time() - t0
    finally:
        for cls, name, f in saved:
            setattr(cls, name, f)
    return {k: (n, ns * 1e-9) for k, (n, ns) in acc.items()}, total, r.steps


def main():
    from rclpy.serialization import serialize_message

    from agb_plant_sim.loop_auth import LoopAuth, new_key, order_from_cdr, tag_from_cdr
    auth = LoopAuth(new_key())
    topic = "/agb/displacement"
    rep = Report("loop_auth")
    msgs = samples()
    sign, verify, cdr = {}, {}, {}
    for name, m in msgs.items():
        auth.sign(topic, m)
        raw = serialize_message(m)
        sign[name] = per_call(lambda m=m: auth.sign(topic, m))[0]
        verify[name] = per_call(lambda m=m: auth.verify(topic, m))[0]

        def rec(raw=raw, name=name):
            auth.verify_cdr(topic, name, raw)
            tag_from_cdr(raw)
            order_from_cdr(name, raw)
        cdr[name] = per_call(rec)[0]
        rep.add(f"{name}: sign / verify / recorder check (bytes)", sign[name], n=5,
                verify_s=verify[name], recorder_s=cdr[name])
        rep.note(f"  verify {verify[name] * 1e6:.2f} us, recorder check from the CDR bytes {cdr[name] * 1e6:.2f} us")
    from agb_plant_sim.loop_auth import ReplayGuard
    guard, k = ReplayGuard(), [0]

    def fresh():
        k[0] += 1
        guard.fresh(topic, 1, 2, k[0], k[0])
    t_guard = per_call(fresh)[0]
    rep.add("replay guard, per checked message", t_guard, n=5)
    D, S, C, V, B = "DiscDisplacement", "RotorSpeed", "ValveCommand", "ValveState", "BearingState"
    per_step = (sign[D] + sign[S] + verify[V]                 # plant
                + verify[D] + verify[S] + sign[C]             # controller (speed: lqr_scheduled)
                + verify[C] + sign[V]                         # valve node
                + verify[D] + verify[S]                       # run-up node
                + cdr[D] + cdr[S] + cdr[C] + cdr[V]           # recorder
                + (sign[B] + cdr[B]) / 5                      # bearing_state every 5th step
                + (10 + 1 / 5) * t_guard)                      # replay guard of every checked message
    if "--no-runup" in sys.argv:
        rep.add("authentication per step (sum of the parts)", per_step, floor=79e-6,
                floor_label="issue 10's step target")
        rep.emit()
        return
    acc, total, steps = in_context()
    ctx = sum(t for _, t in acc.values()) / steps
    for k, (calls, t) in sorted(acc.items()):
        rep.note(f"  in context: {k:10s} {calls:7d} calls, {t / calls * 1e6:5.2f} us a call, "
                 f"{t / steps * 1e6:6.2f} us a step")
    rep.add("authentication per step, in a keyed run-up (timed calls)", ctx, floor=total / steps,
            floor_label="main-thread CPU per step of that run (set-up included)")
    plain, n = runup_cpu_per_step(False)
    keyed, _ = runup_cpu_per_step(True)
    rep.add("PID run-up, CPU per step, unauthenticated", plain, n=1, floor=2e-4,
            floor_label="the 200 us sample budget")
    rep.add("PID run-up, CPU per step, per-run key", keyed, n=1, floor=plain,
            floor_label="the unauthenticated run-up of this run")
    rep.add("authentication per step (sum of the parts)", per_step, floor=plain,
            floor_label="the unauthenticated step of this run")
    rep.add("authentication per step (keyed - unauthenticated run-up)", keyed - plain, floor=plain,
            floor_label="the unauthenticated step of this run")
    rep.note(f"  against issue 10's 79 us step target: {per_step / 79e-6:.2f}x (sum of the parts); "
             f"run-ups of {n} steps (longer of two), CPU time of this process (all nodes)")
    rep.emit()


if __name__ == "__main__":
    main()
