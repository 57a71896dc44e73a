"""Cost of authenticating the loop's messages (issue 16), against the cost of a step.

    python bench/bench_loop_auth.py [--no-runup]

Measured in the same run (threads pinned to 1), BEFORE (agb_plant_sim/loop_auth.py as first
landed, commit db3bde9, read from the git history) and AFTER (the installed agb_common.loop_auth),
the two checked to give the same MACs first:
  * per message: sign (canonical payload + keyed BLAKE2b-64) and verify from the
    message object, for each hot type; the recorder's check from the CDR bytes;
  * the replay guard per checked message (after: fused into the node's check, as
    LoopLink.verify and the recorder call it: check + fresh, cdr_checker + fresh);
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

import copy  # noqa: E402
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
    """Keyed PID run-up with LoopAuth.sign/check/verify, the recorder's byte checks
    (cdr_checker's functions) and ReplayGuard.fresh timed:
    ({name: (calls, total s)}, main-thread CPU s of the run, steps)."""
    from agb_common import loop_auth
    from agb_tools.runup import RunupConfig, run_runup
    acc: dict = {}
    saved = []

    def timer(name, f):
        def timed(*a, **k):
            t0 = time.thread_time_ns()
            try:
                return f(*a, **k)
            finally:
                e = acc.setdefault(name, [0, 0])
                e[0] += 1
                e[1] += time.thread_time_ns() - t0
        return timed

    def wrap(cls, name):
        f = getattr(cls, name)
        saved.append((cls, name, f))
        setattr(cls, name, timer(name, f))
    for n in ("sign", "check", "verify", "verify_cdr"):
        wrap(loop_auth.LoopAuth, n)
    wrap(loop_auth.ReplayGuard, "fresh")
    make = loop_auth.LoopAuth.cdr_checker
    saved.append((loop_auth.LoopAuth, "cdr_checker", make))

    def cdr_checker(self, topic, typename):
        f = make(self, topic, typename)
        return None if f is None else timer("cdr check", f)
    loop_auth.LoopAuth.cdr_checker = cdr_checker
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


D, S, C, V, B = "DiscDisplacement", "RotorSpeed", "ValveCommand", "ValveState", "BearingState"


def step_sum(sign, check, cdr):
    """Authentication work of one lock-stepped step (check and cdr include the replay guard)."""
    return (sign[D] + sign[S] + check[V]                  # plant
            + check[D] + check[S] + sign[C]               # controller (speed: lqr_scheduled)
            + check[C] + sign[V]                          # valve node
            + check[D] + check[S]                         # run-up node
            + cdr[D] + cdr[S] + cdr[C] + cdr[V]           # recorder
            + (sign[B] + cdr[B]) / 5)                     # bearing_state every 5th step


def measure(mod, msgs, topic, memo=None):
    """Per message (best of many short repeats): sign (a new step each call), node
    check (MAC + replay guard), recorder check from the bytes (MAC + tag + step +
    replay guard), for ``mod``. After: ``memo`` True = checker and signer in one
    process (the checks find the MAC the signer computed), False = no memo (nodes
    in separate processes: every MAC computed)."""
    from rclpy.serialization import serialize_message
    if memo is None:
        auth = checker = mod.LoopAuth(KEY)
    else:
        auth, checker = mod.LoopAuth(KEY, memo=memo), mod.LoopAuth(KEY, memo=memo)
    guard = mod.ReplayGuard()
    sign, check, cdr = {}, {}, {}
    k = [0]
    for name, m in msgs.items():
        m = copy.deepcopy(m)
        step = m.step

        def signer(m=m):
            k[0] += 1
            m._step = k[0]                  # a new payload each call, as in the loop
            auth.sign(topic, m)
        sign[name] = per_call(signer)[0]
        m.step = step
        auth.sign(topic, m)
        raw = serialize_message(m)
        if memo is not None:                # after: LoopLink.verify's and the recorder's calls
            def node(m=m):
                k[0] += 1
                ok = checker.check(topic, m)
                guard.fresh(topic, ok[0], ok[1], k[0], ok[3])
            f = checker.cdr_checker(topic, name)

            def rec(raw=raw, f=f):
                k[0] += 1
                ok = f(raw)
                guard.fresh(topic, ok[0], ok[1], k[0], ok[3])
        else:                               # before: the same calls as first landed
            def node(m=m):
                k[0] += 1
                tag = m.tag
                auth.verify(topic, m)
                mod.order_of(m)
                guard.fresh(topic, tag.sender, tag.session, k[0], tag.mac)

            def rec(raw=raw, name=name):
                k[0] += 1
                auth.verify_cdr(topic, name, raw)
                mod.order_from_cdr(name, raw)
                sender, session, mac = mod.tag_from_cdr(raw)
                guard.fresh(topic, sender, session, k[0], mac)
        check[name] = per_call(node)[0]
        cdr[name] = per_call(rec)[0]
    return sign, check, cdr


KEY = b""


FIRST_LANDED = "db3bde9"   # loop_auth.py before the speed-up: the "before" of the same-run comparison


def load_first_landed():
    """loop_auth.py as first landed, from the git history (needs a clone with that commit)."""
    import subprocess
    import types
    root = Path(__file__).resolve().parents[1]
    try:
        src = subprocess.run(["git", "-C", str(root), "show",
                              f"{FIRST_LANDED}:agb_plant_sim/agb_plant_sim/loop_auth.py"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(f"bench_loop_auth: needs the git history with commit {FIRST_LANDED} "
                         f"for the 'before' figures ({exc})") from None
    mod = types.ModuleType("loop_auth_first_landed")
    sys.modules[mod.__name__] = mod          # dataclasses look their module up
    exec(compile(src, mod.__name__, "exec"), mod.__dict__)
    return mod


def main():
    global KEY
    before = load_first_landed()

    from agb_common import loop_auth as after
    KEY = after.new_key()
    topic = "/agb/displacement"
    rep = Report("loop_auth")
    msgs = samples()
    a0, a1 = before.LoopAuth(KEY), after.LoopAuth(KEY)
    for name, m in msgs.items():            # same MACs before and after (the semantics are unchanged)
        if a0.sign(topic, m) != a1.sign(topic, m) or not a0.verify(topic, m):
            raise SystemExit(f"bench_loop_auth: {name}: MACs differ before/after")
    res = {"before": measure(before, msgs, topic), "after": measure(after, msgs, topic, memo=False),
           "after1": measure(after, msgs, topic, memo=True)}
    (s0, c0, r0), (s1, c1, r1), (_, c2, r2) = res["before"], res["after"], res["after1"]
    for name in msgs:
        rep.add(f"{name}: sign, after", s1[name], floor=s0[name], floor_label="before", n=5)
        rep.add(f"{name}: node check (MAC + replay guard), after", c1[name], floor=c0[name],
                floor_label="before", n=5, one_process_s=c2[name])
        rep.add(f"{name}: recorder check from the bytes (+ guard), after", r1[name], floor=r0[name],
                floor_label="before", n=5, one_process_s=r2[name])
        rep.note(f"  {name}: us before -> after (separate processes) -> after (one process): "
                 f"sign {s0[name] * 1e6:.2f} -> {s1[name] * 1e6:.2f}; node check {c0[name] * 1e6:.2f} -> "
                 f"{c1[name] * 1e6:.2f} -> {c2[name] * 1e6:.2f}; recorder check {r0[name] * 1e6:.2f} -> "
                 f"{r1[name] * 1e6:.2f} -> {r2[name] * 1e6:.2f}")
    step0, step1, step2 = step_sum(s0, c0, r0), step_sum(s1, c1, r1), step_sum(s1, c2, r2)
    for label, v in (("before", step0), ("after, nodes in separate processes", step1),
                     ("after, nodes in one process (agb runup)", step2)):
        rep.add(f"authentication per step (sum of the parts), {label}", v, floor=79e-6,
                floor_label="issue 10's step target")
    rep.note(f"  per step: before {step0 * 1e6:.1f} us, after {step1 * 1e6:.1f} us (separate processes, "
             f"{step0 / step1:.1f}x less) / {step2 * 1e6:.1f} us (one process, {step0 / step2:.1f}x less); "
             f"against issue 10's 79 us step target: {step0 / 79e-6:.2f}x -> {step1 / 79e-6:.2f}x / "
             f"{step2 / 79e-6:.2f}x")
    step1 = step2
    per_step = step1
    if "--no-runup" in sys.argv:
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
    rep.add("authentication per step (sum of the parts), after", per_step, floor=plain,
            floor_label="the unauthenticated step of this run")
    rep.add("authentication per step (keyed - unauthenticated run-up)", keyed - plain, floor=plain,
            floor_label="the unauthenticated step of this run")
    rep.note(f"  run-ups of {n} steps (longer of two), CPU time of this process (all nodes)")
    rep.emit()


if __name__ == "__main__":
    main()
