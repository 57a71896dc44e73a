"""``agb runup``: run-ups over ROS 2 (one per controller mode), bags and figures."""
from __future__ import annotations

import math
import os

from agb_common.params import load
from agb_tools.cli import Result, UserError


def register(sub, common):
    p = sub.add_parser("runup", parents=[common],
                       help="unbalance run-up over ROS 2 with bag and envelope figure")
    p.add_argument("--modes", default="off,pid,lqr",
                   help="comma-separated controller modes to run (off, p, pid, lqr, pid_retuned, lqr_scheduled); "
                        "default off,pid,lqr")
    p.add_argument("--from", dest="start_rpm", type=float, default=1000.0, help="start speed [rpm]")
    p.add_argument("--to", dest="end_rpm", type=float, default=11000.0, help="end speed [rpm]")
    p.add_argument("--rate", type=float, default=4000.0, help="ramp rate [rpm/s]")
    p.add_argument("--controller-set", dest="controller_overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="override a controller parameter (repeatable)")
    p.add_argument("--namespace", default="/agb",
                   help="ROS namespace of the run's nodes and topics (default /agb); two runs in one "
                        "domain need different namespaces")
    p.add_argument("--network", action="store_true",
                   help="let the nodes discover peers on the network (default: this host only, "
                        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; a value already set in the "
                        "environment is kept)")
    p.add_argument("--unauthenticated", dest="authenticate", action="store_false",
                   help="no per-run loop key: the nodes tell each other apart by the tags alone "
                        "(README threat model)")
    p.add_argument("--live", action="store_true",
                   help="serve the run-up live to Foxglove over its WebSocket protocol (needs foxglove-sdk, "
                        "agb[live]); layout: agb_tools/config/foxglove_layout.json")
    p.add_argument("--live-port", type=int, default=8765, help="with --live: port on 127.0.0.1 (default 8765; 0: any)")
    p.add_argument("--live-wait", type=float, default=0.0, metavar="SECONDS",
                   help="with --live: wait up to this long for a client to subscribe before the run starts")
    p.add_argument("--on-contact", dest="on_contact", choices=("continue", "abort"), default="continue",
                   help="sleeve contact (model fe_nonlinear): continue the run-up (default) or abort it "
                        "(the run-up node commands the speed to 0)")
    p.add_argument("--jobs", default="1", metavar="N",
                   help="run the modes' run-ups in N worker processes at once (auto: one per core); each "
                        "worker's nodes discover nobody outside it (ROS_AUTOMATIC_DISCOVERY_RANGE=OFF), so "
                        "not with --network or --live; default 1 (in this process)")
    p.add_argument("--no-health-topics", dest="record_health", action="store_false",
                   help="do not record ROS's /parameter_events and /diagnostics in the bags (recorded by default)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args) -> Result:
    from agb_tools.figures import runup_envelope_figure

    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    from agb_controller.pid import MODES
    bad = [m for m in modes if m not in MODES]
    if bad or not modes:
        raise UserError(f"--modes: unknown mode(s) {bad or modes}; choose from {', '.join(MODES)}")
    for name, v in (("--from", args.start_rpm), ("--to", args.end_rpm), ("--rate", args.rate)):
        if not math.isfinite(v) or v < 0:
            raise UserError(f"{name} must be a finite non-negative number, got {v}")
    if args.end_rpm <= args.start_rpm or args.rate <= 0:
        raise UserError("need --to > --from and --rate > 0")
    ns = _namespace(args.namespace)
    if _jobs(args.jobs, len(modes)) > 1 and (args.network or args.live):
        raise UserError("--jobs runs each run-up isolated in its own process (no discovery outside it): "
                        "not with --network or --live")
    if args.live:
        if not 0 <= args.live_port <= 65535:
            raise UserError(f"--live-port must be 0..65535, got {args.live_port}")
        if not (math.isfinite(args.live_wait) and args.live_wait >= 0):
            raise UserError(f"--live-wait must be a finite number >= 0, got {args.live_wait}")
        try:
            import foxglove  # noqa: F401
        except ImportError:
            raise UserError("--live needs the foxglove-sdk package: pip install foxglove-sdk (or agb[live])") from None
    plant = load("agb_plant_sim:plant", args.overrides)           # validates the overrides up front
    limit = plant.float("limits.displacement", positive=True)
    max_rpm = plant.float("speed.max_omega") * 60 / (2 * math.pi)
    if args.end_rpm > max_rpm + 1e-6:
        raise UserError(f"--to {args.end_rpm:.0f} rpm exceeds the drive limit {max_rpm:.0f} rpm")
    ulim = load("agb_controller:controller", args.controller_overrides).float("output_limit")

    curves, runs, lines, figs, tracks = {}, {}, [], [], {}
    has_contact = plant.str("model") == "fe_nonlinear"          # the plant with a touchdown model
    if has_contact:
        from agb_plant_sim.fe_nonlinear_plant import film_bearing_params
        clearance = film_bearing_params(plant.section("fe_nonlinear")).float("bearing.clearance")
    job = {"args": args, "ns": ns, "ulim": ulim, "has_contact": has_contact,
           "clearance": clearance if has_contact else None}
    jobs = _jobs(args.jobs, len(modes))

    def envelope(curves: dict) -> str:
        return runup_envelope_figure(curves, limit, args.out / "runup_envelope.png",
                                     f"Run-up {args.start_rpm:.0f}-{args.end_rpm:.0f} rpm at {args.rate:.0f} "
                                     f"rpm/s (plant model: {plant.str('model')})")
    fig = None
    if jobs > 1:
        done, fig = _parallel(job, modes, jobs, envelope)
    else:
        done = [_one_mode(job, m) for m in modes]
    for mode, one in zip(modes, done):
        curves[mode], runs[mode] = one["curves"], one["run"]
        figs.append(one["figure"])
        lines.extend(one["lines"])
        if has_contact:
            tracks[mode] = one["track"]
    if fig is None:
        fig = envelope(curves)
    if has_contact:
        from agb_tools.figures import touchdown_figure
        figs.append(touchdown_figure(tracks, clearance, args.out / "runup_touchdown.png",
                                     f"Journal orbit and sleeve contact, run-up {args.start_rpm:.0f}-"
                                     f"{args.end_rpm:.0f} rpm (fe_nonlinear)"))
    if "lqr_scheduled" in modes:                  # issue 14: the schedule the run went through
        from agb_controller.scheduled_lqr import schedule_from_params
        from agb_tools.commands.control import schedule_figure
        figs.append(schedule_figure(schedule_from_params(load("agb_controller:controller", args.controller_overrides)),
                                    args.out / "lqr_schedule.png", (args.start_rpm, args.end_rpm)))
    data = {"modes": runs, "limit_m": limit, "plant_model": plant.str("model"), "namespace": ns,
            "valves": plant.str("loop.valves")}
    if "off" in runs and len(runs) > 1:
        ref = runs["off"]["sync_1x_at_7000rpm_m"]
        for m, r in runs.items():
            if m != "off" and ref and r["sync_1x_at_7000rpm_m"] is not None:
                red = r["reduction_at_7000rpm_pct"] = 100 * (1 - r["sync_1x_at_7000rpm_m"] / ref)
                word = "reduced" if red >= 0 else "increased"
                lines.append(f"{m}: 1X amplitude at 7000 rpm {word} by {abs(red):.0f} % vs off")
            if m != "off":
                r["peak_ratio_to_off"] = r["peak_radial_m"] / runs["off"]["peak_radial_m"]
                lines.append(f"{m}: run-up peak {r['peak_ratio_to_off']:.2f} x the uncontrolled one")
    return Result(data, "\n".join(lines), [fig] + figs)


def _one_mode(job: dict, mode: str) -> dict:
    """One mode's run-up, its analysis, waterfall and summary lines (in this process)."""
    from agb_tools.analysis import analyze_runup
    from agb_tools.figures import waterfall_figure
    from agb_tools.runup import RunupConfig, print_progress, run_runup
    args, ns, ulim, has_contact, clearance = (job["args"], job["ns"], job["ulim"], job["has_contact"],
                                               job["clearance"])
    import numpy as np
    bag = args.out / "bags" / f"runup_{mode}"
    res = run_runup(RunupConfig(mode=mode, start_rpm=args.start_rpm, end_rpm=args.end_rpm,
                                rate_rpm_s=args.rate, bag=bag, plant_overrides=args.overrides,
                                controller_overrides=args.controller_overrides, namespace=ns,
                                network=args.network, authenticate=args.authenticate,
                                live_port=args.live_port if args.live else None,
                                live_wait=args.live_wait, on_contact=args.on_contact,
                                record_health=args.record_health),
                    progress=None if args.quiet or args.json else print_progress)
    # post-run analysis streamed over the bag (bounded memory; `agb analyze --bag` is the same)
    from agb_tools.bag import BagReader
    with BagReader(bag) as reader:           # one opening for the analysis and the rail share
        an = analyze_runup(bag, namespace=ns, wf_window=0.1, reader=reader)
        on_rail = _on_rail_fraction(bag, ns, ulim, reader=reader)
    env, sync, wf, summ = an.envelope, an.sync, an.waterfall, an.summary()
    if _WORKER["curves"] is not None:          # --jobs: the parent draws the envelope meanwhile
        _WORKER["curves"].put((mode, {"envelope": env, "sync": sync}))
        # the parent reads every mode's curves before it lets the workers go; after a Ctrl-C
        # it may not, and a worker must not wait at its exit for a reader that is gone
        _WORKER["curves"].cancel_join_thread()
    figure = waterfall_figure(wf, args.out / f"waterfall_{mode}.png",
                              f"Waterfall, vertical disc displacement, controller {mode}")
    share_1x = summ["waterfall_1x_energy_share"]
    i = int(env["peak"].argmax())
    at7k = summ["sync_1x_at_7000rpm_m"]
    run = {"bag": str(bag), "steps": res.steps, "sim_time_s": res.sim_time,
           "wall_time_s": res.wall_time, "peak_radial_m": float(env["peak"][i]),
           "peak_rpm": float(env["rpm"][i]), "touchdown_samples": res.touchdown_samples,
           "sync_1x_at_7000rpm_m": at7k, "missed_commands": res.missed_commands,
           "waterfall_1x_energy_share": share_1x, "live_max_radius_m": res.max_radius,
           "bag_samples": an.samples, "bag_step_gaps": an.join_gaps, "valves": res.valves,
           "foreign_messages": res.foreign_messages, "command_on_rail_fraction": on_rail,
           "authenticated": res.authenticated, "live": res.live,
           "contact_events": res.contact_events, "contact_peak_n": res.contact_peak,
           "aborted_on_contact": res.aborted}
    out = {"curves": {"envelope": env, "sync": sync}, "run": run, "figure": figure, "lines": []}
    if has_contact:
        td = _journal_track(bag, ns)
        td["events"] = res.contact_events
        out["track"] = td
        run["journal_max_eccentricity_ratio"] = float(np.max(np.hypot(td["ex"], td["ey"]), initial=0.0)
                                                      / clearance)
    lines = out["lines"]
    lines.append(f"{mode:>4}: peak {env['peak'][i] * 1e6:7.2f} um at {env['rpm'][i]:6.0f} rpm, "
                 f"1X at 7000 rpm {at7k * 1e6 if at7k is not None else float('nan'):6.2f} um, "
                 f"touchdown samples {res.touchdown_samples}, 1X share {share_1x * 100:.0f} %, "
                 f"commands on the +-{ulim:g} V rail {on_rail * 100:.0f} % of the steps, "
                 f"{res.steps} steps in {res.wall_time:.1f} s wall -> {bag}")
    if has_contact:
        lines.append(f"{'':>4}  sleeve contact: {res.contact_events} events, peak contact force "
                     f"{res.contact_peak:.1f} N, largest journal eccentricity "
                     f"{run['journal_max_eccentricity_ratio']:.3f} of the clearance"
                     + (f"; run-up ABORTED at {res.aborted[1]:.0f} rpm (t = {res.aborted[0]:.3f} s)"
                        if res.aborted else ""))
    return out


def _jobs(arg: str, n_modes: int) -> int:
    """``--jobs``: a positive number, or ``auto`` (one per core, at most one per mode)."""
    if arg == "auto":
        return max(1, min(os.cpu_count() or 1, n_modes))
    try:
        n = int(arg)
    except ValueError:
        raise UserError(f"--jobs must be a positive number or auto, got {arg!r}") from None
    if n < 1:
        raise UserError(f"--jobs must be a positive number or auto, got {arg!r}")
    return min(n, n_modes)


#: relative cost of a mode's run-up (its stepping and start-up, measured on the main job's
#: profile): --jobs hands the workers the dearest first, so the last one to finish is a short one
#: (J4's PID runs on the rails with touchdowns: ~1.6x the CPU per step of off / pid_retuned)
_COST = {"pid": 1.6, "p": 1.6, "lqr_scheduled": 1.3, "lqr": 1.2, "pid_retuned": 1.0, "off": 1.0}

#: a worker's state: the event the parent sets on Ctrl-C (a mode not started yet is not
#: started); the queue on which it hands the parent each mode's curves as soon as they are
#: analysed (before its figures)
_WORKER: dict = {"stop": None, "curves": None}


def _worker_init() -> None:
    """A ``--jobs`` worker between run-ups ignores SIGINT (a run-up catches it while it runs,
    run_runup's _StopOnSignal, and closes its bag); the parent stops it (module doc of
    :func:`_parallel`)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _isolated(job: dict, mode: str) -> dict:
    """A worker of ``--jobs``: the run-up's nodes discover nobody outside this process
    (ROS_AUTOMATIC_DISCOVERY_RANGE=OFF; the nodes of one process still meet), so runs of
    the same namespace in parallel processes do not hear each other. An interrupted run
    (its bag closed by run_runup) comes back as ``{"interrupted": mode}``, and so does a
    mode not started before the parent's stop."""
    import signal
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    # no shared-memory transport: nothing to share outside the process, and parallel workers
    # would race for the same Fast DDS port lock (an error line each, then another port)
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    stop = _WORKER["stop"]
    if stop is not None and stop.is_set():
        return {"interrupted": mode}
    try:
        return _one_mode(job, mode)
    except KeyboardInterrupt:
        return {"interrupted": mode}
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)       # idle again (rclpy may have set its own)


def _warm(job: dict, modes: list[str]) -> None:
    """What every worker would build the same way, built once before the fork (the workers
    inherit it): the imports, the plant's rig, its discretised operators and compiled kernels
    (memoised in-process on the parameters' digests, fe_plant.py), the valves' kernel, each
    mode's controller class, the bag typestore and reader and matplotlib. Nothing of a run is made
    here: every node is still constructed in its worker, from its own parameters."""
    import agb_tools.analysis
    import agb_tools.runup  # noqa: F401
    from agb_controller import controller_node  # noqa: F401
    from agb_controller.pid import build_controller
    from agb_plant_sim import plant_node, valve_node  # noqa: F401
    from agb_plant_sim.plant import PlantSimulation
    from agb_tools import recorder_node, runup_node  # noqa: F401
    from agb_tools.bag import typestore
    from agb_tools.plotting import pyplot
    args = job["args"]
    PlantSimulation(load("agb_plant_sim:plant", args.overrides))
    ctrl = load("agb_controller:controller", args.controller_overrides)
    for m in dict.fromkeys(modes):
        build_controller(m, ctrl)
    typestore()
    import rosbags.highlevel  # noqa: F401 - the bag reader of the analysis (~0.1 s to import)
    pyplot()
    _warm_ros()


def _warm_ros() -> None:
    """The ROS side of :func:`_warm`: every message and service type's C type support (a
    dlopen per type the first time a node of the process makes a publisher, subscription or
    service with it), and the caches the rclpy logger's caller lookup fills on its first call
    (``inspect`` walks every loaded module; each node file's lines are read once). No context
    is made: nothing of DDS runs before the fork."""
    import inspect
    import linecache

    from rclpy.type_support import check_for_type_support

    import agb_msgs.msg
    import agb_msgs.srv
    from agb_common import loop_link
    from agb_common.ros_common import message_type
    from agb_controller import controller_node
    from agb_plant_sim import plant_node, valve_node
    from agb_tools import recorder_node, runup, runup_node
    types = [message_type(t) for t in runup.RECORDED.values()]
    types += [getattr(mod, n) for mod in (agb_msgs.msg, agb_msgs.srv) for n in dir(mod) if n[:1].isupper()]
    from rosgraph_msgs.msg import Clock
    for cls in [*types, Clock]:
        try:
            check_for_type_support(cls)
        except Exception:        # a warm-up only: the node will say what is wrong
            pass
    inspect.getframeinfo(inspect.currentframe())
    for mod in (plant_node, valve_node, controller_node, recorder_node, runup_node, runup, loop_link):
        linecache.getlines(mod.__file__)


def _parallel(job: dict, modes: list[str], jobs: int, envelope=None) -> tuple[list[dict], str | None]:
    """The modes' run-ups in ``jobs`` worker processes (forked after :func:`_warm`, so the
    imports and the plant's model are done once; each worker takes the next mode when it is
    done with one, the dearest first, :data:`_COST`), results in the order of ``modes``.
    Each worker hands over a mode's curves as soon as they are analysed: once every mode's
    are in, ``envelope(curves)`` (curves in the order of ``modes``) draws the envelope figure
    in this process while the last worker still draws its waterfall; returns (results, what
    ``envelope`` gave or None).

    Ctrl-C (SIGINT to the process group, or to this process alone): this process sets the
    stop event (no mode is started after it) and passes SIGINT on to the workers; a run-up
    that is running stops and closes its bag, one in its analysis finishes it; the workers
    then leave as after a normal end, and the command stops as interrupted."""
    import multiprocessing as mp
    import queue
    import signal

    _warm(job, modes)
    order = sorted(range(len(modes)), key=lambda i: -_COST.get(modes[i], 1.0))    # stable: ties keep --modes
    ctx = mp.get_context("fork")
    curves_q = ctx.Queue() if envelope is not None else None
    stop = ctx.Event()
    _WORKER.update(stop=stop, curves=curves_q)
    fig, out = None, []
    pool = ctx.Pool(jobs, initializer=_worker_init)
    try:
        pending = {i: pool.apply_async(_isolated, (job, modes[i])) for i in order}
        try:
            if curves_q is not None:
                got: dict = {}
                while len(got) < len(modes) and not all(r.ready() for r in pending.values()):
                    try:
                        mode, c = curves_q.get(timeout=0.05)
                    except queue.Empty:
                        continue
                    got[mode] = c
                while len(got) < len(modes):                  # all done: what is still queued
                    try:
                        mode, c = curves_q.get(timeout=0.2)
                    except queue.Empty:
                        break
                    got[mode] = c
                if len(got) == len(modes):
                    fig = envelope({m: got[m] for m in modes})
            out = [pending[i].get() for i in range(len(modes))]
        except KeyboardInterrupt:
            old = signal.signal(signal.SIGINT, signal.SIG_IGN)     # a second Ctrl-C: the same
            try:
                stop.set()
                for w in list(getattr(pool, "_pool", [])):
                    if w.pid is not None and w.exitcode is None:
                        os.kill(w.pid, signal.SIGINT)
                out = [pending[i].get() for i in range(len(modes))]
            finally:
                signal.signal(signal.SIGINT, old)
            out.append({"interrupted": True})
        pool.close()
        pool.join()
    finally:
        pool.terminate()
        _WORKER.update(stop=None, curves=None)
        if curves_q is not None:
            curves_q.close()
    if any("interrupted" in o for o in out):
        raise KeyboardInterrupt
    return out, fig


def _journal_track(bag, ns: str) -> dict:
    """Journal position, contact force (peak per message) and speed at each bearing_state of a bag."""
    import numpy as np

    from agb_tools.bag import fields, read_bag
    rec = read_bag(bag, [f"{ns}/bearing_state", f"{ns}/speed"])
    bs = rec.get(f"{ns}/bearing_state", [])
    sp = rec.get(f"{ns}/speed", [])
    out = fields(bs, "ex", "ey", "contact_force_peak")
    t_b = np.array([t for t, _ in bs], float)
    t_s = np.array([t for t, _ in sp], float)
    om = fields(sp, "omega")["omega"]
    rpm = np.interp(t_b, t_s, om) * 30 / np.pi if len(t_s) else np.zeros(len(t_b))
    return {"ex": out["ex"], "ey": out["ey"], "contact_force": out["contact_force_peak"], "rpm": rpm}


def _on_rail_fraction(bag, ns: str, limit: float, block: int = 4096, reader=None) -> float:
    """Share of the recorded valve commands with |ux| or |uy| on the controller's
    output limit (a loop on the rail is not linear), streamed over the bag in blocks:
    a block of plain little-endian messages of one size is read as two numpy columns
    (:func:`_command_columns`), anything else message by message. ``reader``: the bag
    already open (left open)."""
    import contextlib

    from agb_tools.bag import BagReader
    n = hit = 0
    topic = f"{ns}/valve_command"
    lim = limit * (1 - 1e-9)
    with contextlib.nullcontext(reader) if reader is not None else BagReader(bag) as r:
        if topic not in r.topics:
            return 0.0
        fast = r.raw_decoder(topic)            # loop_codec: ~10x cheaper than decoding objects
        name = r.topics[topic].rsplit("/", 1)[-1]

        def count(raws: list) -> int:
            cols = _command_columns(raws, fast, name)
            if cols is not None:
                import numpy as np
                ax, ay = np.abs(cols[0]), np.abs(cols[1])
                return int(np.count_nonzero(np.where(ay > ax, ay, ax) >= lim))   # Python's max(ax, ay)
            k = 0
            for raw in raws:
                if fast is not None and raw[1] == 1:
                    ux, uy = fast(raw)[4:6]
                else:
                    m = r.deserialize(raw, r.topics[topic])
                    ux, uy = m.ux, m.uy
                k += max(abs(ux), abs(uy)) >= lim
            return k
        raws: list = []
        for _, _, raw in r.messages([topic]):
            raws.append(raw)
            if len(raws) == block:
                n, hit, raws = n + len(raws), hit + count(raws), []
        if raws:
            n, hit = n + len(raws), hit + count(raws)
    return hit / n if n else 0.0


def _command_columns(raws: list, fast, name: str):
    """(ux, uy) of a block of valve commands as float64 arrays, read at their offsets when
    every message is plain little-endian CDR of one size (one frame_id); checked against the
    codec's decode of the block's first and last message; None otherwise."""
    import re
    import struct

    import numpy as np

    from agb_common.loop_codec import LAYOUTS, codec
    if fast is None or not raws or name not in LAYOUTS:
        return None
    size, first = len(raws[0]), raws[0]
    if any(len(x) != size or x[1] != 1 for x in raws):
        return None
    fmt, _ = LAYOUTS[name]
    offsets, pos = [], codec(name).body_offset(first)
    for cnt, ch in re.findall(r"(\d*)([A-Za-z?])", fmt):             # the body's values, in order
        one = struct.calcsize("<" + ch)
        for _ in range(int(cnt or 1)):
            if ch != "x":
                offsets.append(pos)
            pos += one
    if len(offsets) < 3:
        return None
    blob = b"".join(raws)
    dt = np.dtype({"names": ["ux", "uy"], "formats": ["<f8", "<f8"], "offsets": offsets[1:3], "itemsize": size})
    rec = np.frombuffer(blob, dtype=dt)
    for i in (0, len(raws) - 1):                         # the offsets are the codec's
        if not np.array_equal(fast(raws[i])[4:6], (rec["ux"][i], rec["uy"][i]), equal_nan=True):
            return None
    return rec["ux"], rec["uy"]


def _namespace(ns: str) -> str:
    """``--namespace``: an absolute ROS namespace, e.g. ``/agb`` or ``/rig2``."""
    from rclpy.validate_namespace import validate_namespace
    ns = "/" + ns.strip().strip("/") if ns.strip("/ ") else ""
    try:
        validate_namespace(ns or "/")
    except Exception as exc:                  # rclpy's InvalidNamespaceException
        raise UserError(f"--namespace {ns!r}: {' '.join(str(exc).split())}") from None
    if not ns:
        raise UserError("--namespace: give a namespace such as /agb (the root namespace would mix runs)")
    return ns
