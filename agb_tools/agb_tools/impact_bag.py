"""Hammer-test records in bags (core, no ROS): write a simulated test, read any test.

:func:`read_impact_stream` turns a bag into the stream that
:func:`agb_identification.pipeline.identify_stream` takes -- per sample k the
disc displacement (X, Y) [m], encoder angle [rad], speed [rad/s] and the
hammer force (Fx, Fy) [N] acting over sample k -- joining
``DiscDisplacement``, ``RotorSpeed`` and ``ImpactForce`` on their ``step``
(the plant's convention: ``ImpactForce.step`` is the sample over which the
force is held; steps without one have no force). The record used is the
newest run of consecutive steps, cut to the samples at the impacts' speed
(a spin-up before the test is dropped), as the identifier node does with its
buffer.

Without an ``ImpactForce`` topic the impacts are found in the response
(:func:`onsets_from_response`):

1. the first ``reference`` seconds (at least two revolutions) are taken as
   impact-free, as the test procedure records them (thesis sec. 2.3.1), and
   subtracted on the encoder angle (run-out and 1X removed);
2. the residual's noise level ``sigma`` is its rms over the second half of
   the reference (with the first half as reference); an impact is where the
   radial residual first exceeds ``max(threshold * peak, 6 sigma)``, after
   at least ``quiet`` seconds below it;
3. from that crossing the onset is walked back (at most two pulse lengths)
   to the last sample within the level before it: ``2 sigma``, or twice the
   largest residual over the ``quiet`` time before (what is left of an earlier
   impact). The response of a force acting over sample k first shows at
   k + 1, so the onset is one sample before; the axis and sign of the force
   are those of the residual's largest component over the pulse length;
4. the hammer pulse is then assumed to be ``identification.yaml``'s half-sine
   (peak, duration), and each onset is moved by one sample either way while
   that improves the prediction-error fit (:func:`refine_onsets`).

Frequencies and damping do not depend on the assumed force amplitude (a
linear model scales M, C, K together); the identified masses do (reported).

:func:`write_impact_bag` writes a simulated hammer test
(:func:`agb_identification.experiment.impact_test`) as a bag with the
plant's topics, so offline identification can be tested on it.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agb_identification.grey_box import IdentificationError
from agb_identification.preprocess import subtract_reference
from agb_tools.bag import BagError, BagReader, BagWriter, new_message, typestore

__all__ = ["ImpactStream", "read_impact_stream", "onsets_from_response", "half_sine_force",
           "refine_onsets", "write_impact_bag", "IMPACT"]

DISPLACEMENT = "agb_msgs/msg/DiscDisplacement"
SPEED = "agb_msgs/msg/RotorSpeed"
IMPACT = "agb_msgs/msg/ImpactForce"


@dataclass
class ImpactStream:
    steps: np.ndarray
    y: np.ndarray                 # (N, 2) [m]
    angle: np.ndarray             # (N,) [rad]
    omega: np.ndarray             # (N,) [rad/s]
    force: np.ndarray | None      # (N, 2) [N]; None: the bag has no force topic
    dt: float                     # [s]
    namespace: str
    notes: list[str] = field(default_factory=list)


def _namespace(r: BagReader, namespace: str | None):
    by_ns: dict[str, dict[str, str]] = {}
    for t, ty in r.topics.items():
        by_ns.setdefault(t.rsplit("/", 1)[0], {})[ty] = t
    ok = sorted(ns for ns, d in by_ns.items() if DISPLACEMENT in d and SPEED in d)
    if namespace is not None:
        ns = namespace.rstrip("/")
        if ns not in ok:
            raise BagError(f"{r.path}: no {DISPLACEMENT} and {SPEED} topics in namespace {namespace!r} "
                           f"(namespaces with both: {ok or 'none'})")
    elif len(ok) == 1:
        ns = ok[0]
    else:
        raise BagError(f"{r.path}: " + (f"several namespaces with displacement and speed: {ok}; choose one "
                                        "with --namespace" if ok else
                                        f"needs {DISPLACEMENT} and {SPEED} topics; has {sorted(r.topics)}"))
    d = by_ns[ns]
    return ns, d[DISPLACEMENT], d[SPEED], d.get(IMPACT)


def read_impact_stream(bag: str | Path, namespace: str | None = None, dt: float | None = None,
                       speed_tolerance: float = 0.01) -> ImpactStream:
    """The identification stream of a bag (see module doc)."""
    with BagReader(bag) as r:
        ns, t_d, t_s, t_f = _namespace(r, namespace)
        disp: dict[int, Any] = {}
        speed: dict[int, Any] = {}
        force: dict[int, Any] = {}
        stamps: dict[int, Any] = {}
        for topic, _, m in r.decoded([t for t in (t_d, t_s, t_f) if t]):
            k = int(m.step)
            if topic == t_d:
                disp[k] = (m.x, m.y)
                stamps[k] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            elif topic == t_s:
                speed[k] = (m.omega, m.angle)
            else:
                f0 = force.get(k, (0.0, 0.0))
                force[k] = (f0[0] + m.fx, f0[1] + m.fy)
    notes = []
    steps = np.array(sorted(set(disp) & set(speed)), dtype=np.int64)
    if steps.size < 2:
        raise BagError(f"{bag}: {steps.size} steps with both a displacement and a speed sample")
    if dt is None:
        # the step period of the header stamps, to the nanosecond they are stamped with
        dt = round((stamps[int(steps[-1])] - stamps[int(steps[0])]) / int(steps[-1] - steps[0])) / 1e9
        if not dt > 0:
            raise BagError(f"{bag}: the header stamps do not give a sample time; pass it (--dt)")
    gaps = np.nonzero(np.diff(steps) != 1)[0]
    if gaps.size:
        notes.append(f"{gaps.size} gaps in the step sequence: using the newest run of consecutive "
                     f"steps ({steps[gaps[-1] + 1]}..{steps[-1]})")
        steps = steps[gaps[-1] + 1:]
    y = np.array([disp[k] for k in steps])
    sp = np.array([speed[k] for k in steps])
    f = np.array([force.get(int(k), (0.0, 0.0)) for k in steps]) if t_f else None
    s = ImpactStream(steps, y, sp[:, 1].copy(), sp[:, 0].copy(), f, float(dt), ns, notes)
    return _at_test_speed(s, speed_tolerance)


def _at_test_speed(s: ImpactStream, tol: float) -> ImpactStream:
    """Drop the samples before the last one whose speed differs by more than ``tol``
    from the speed at the end of the record (a spin-up before the test)."""
    w = s.omega
    ref = float(np.median(w[-max(1, w.size // 4):]))
    off = np.nonzero(np.abs(w - ref) > tol * max(abs(ref), 1.0))[0]
    if off.size == 0:
        return s
    k = int(off[-1]) + 1
    if k >= w.size - 2:
        raise BagError(f"the speed is not constant at the end of the record ({w[-1]:.2f} rad/s)")
    s.notes.append(f"dropped {k} samples before the speed settled at {ref:.2f} rad/s "
                   f"({ref * 30 / math.pi:.1f} rpm)")
    cut = slice(k, None)
    return ImpactStream(s.steps[cut], s.y[cut], s.angle[cut], s.omega[cut],
                        None if s.force is None else s.force[cut], s.dt, s.namespace, s.notes)


def half_sine_force(n: int, onsets, axes, signs, peak: float, duration: float, dt: float) -> np.ndarray:
    """Force (n, 2) of half-sine pulses (the plant's hammer) at ``onsets``."""
    m = max(1, int(round(duration / dt)))
    pulse = peak * np.sin(math.pi * (np.arange(m) + 0.5) / m)
    f = np.zeros((n, 2))
    for k, ax, sg in zip(onsets, axes, signs):
        j = min(n, k + m)
        if k < 0 or k >= n:
            raise BagError(f"impact onset {k} outside the record of {n} samples")
        f[k:j, ax] += sg * pulse[:j - k]
    return f


def onsets_from_response(y, angle, omega, dt: float, *, reference: float = 0.2, threshold: float = 0.05,
                         quiet: float = 0.02, duration: float = 1e-3):
    """Impacts found in the response (module doc, steps 1-3):
    ``(onsets, axes, signs, info)``."""
    y = np.asarray(y, float)
    n = y.shape[0]
    w = float(np.mean(omega[: max(2, int(reference / dt))]))
    n_ref = int(round(reference / dt))
    if w > 0:
        n_ref = max(n_ref, int(math.ceil(2 * 2 * math.pi / (w * dt))) + 2)
    if n_ref * 2 > n:
        raise BagError(f"the record ({n} samples) is too short for a {n_ref}-sample impact-free reference "
                       "and the impacts")
    half = n_ref // 2
    probe = subtract_reference(y[half:n_ref], angle[half:n_ref], y[:half], angle[:half])
    sigma = float(np.sqrt(np.mean(np.sum(probe ** 2, axis=1))))
    res = subtract_reference(y, angle, y[:n_ref], angle[:n_ref])
    r = np.hypot(res[:, 0], res[:, 1])
    after = r[n_ref:]
    thr = max(threshold * float(after.max()), 6 * sigma)
    m = max(1, int(round(duration / dt)))
    q = max(1, int(round(quiet / dt)))
    onsets, axes, signs = [], [], []
    last_above = -10 ** 9
    for k in np.nonzero(r > thr)[0]:
        if k < n_ref:
            continue
        if k - last_above > q:
            # walk back to where the response leaves the level before it: the noise, or what is
            # left of an earlier impact (its largest value over the quiet time before this one)
            lo = max(n_ref, k - 2 * m - 2)
            before = r[max(n_ref, lo - q):lo]
            floor = max(2 * sigma + 1e-12, 2 * float(before.max()) if before.size else 0.0)
            j = k
            while j > lo and r[j - 1] > floor:
                j -= 1
            k0 = max(n_ref, j - 1)
            seg = res[k0 + 1:min(n, k0 + 1 + m + 2)]
            ax = int(np.argmax(np.max(np.abs(seg), axis=0)))
            i = int(np.argmax(np.abs(seg[:, ax])))
            onsets.append(int(k0))
            axes.append(ax)
            signs.append(1.0 if seg[i, ax] >= 0 else -1.0)
        last_above = k
    return onsets, axes, signs, {"reference_samples": n_ref, "sigma_m": sigma, "threshold_m": thr}


def refine_onsets(fit_fn, onsets, axes, signs, n: int, peak: float, duration: float, dt: float,
                  span: int = 1, passes: int = 3):
    """Move each onset by up to ``span`` samples (one onset at a time, while it
    helps, at most ``passes`` rounds) to the best fit quality of
    ``fit_fn(force) -> StreamResult``. Returns (onsets, result)."""
    best_on = list(onsets)

    def quality(ons):
        try:
            res = fit_fn(half_sine_force(n, ons, axes, signs, peak, duration, dt))
        except (IdentificationError, ValueError, np.linalg.LinAlgError):
            return -math.inf, None        # a candidate onset the fit cannot use is a bad candidate
        q = res.fit.fit_quality
        return (q if math.isfinite(q) else -math.inf), res

    best_q, best_res = quality(best_on)
    for _ in range(passes):
        moved = False
        for i in range(len(best_on)):
            for d in [d for d in range(-span, span + 1) if d]:
                cand = list(best_on)
                cand[i] += d
                if cand[i] < 0:
                    continue
                q, res = quality(cand)
                if q > best_q + 1e-9:
                    best_q, best_res, best_on, moved = q, res, cand, True
        if not moved:
            break
    return best_on, best_res


def write_impact_bag(path: str | Path, stream: Mapping[str, Any], namespace: str = "/agb", overwrite: bool = False,
                     force_topic: bool = True) -> Path:
    """Write a hammer-test stream (:func:`agb_identification.experiment.impact_test`'s
    dict: y, angle, omega, force, dt) as a bag with the plant's topics and
    conventions: ``displacement`` and ``speed`` every step, ``impact_force`` on
    the steps where the force acts (omitted with ``force_topic=False``),
    stamped with simulated time."""
    ts = typestore()
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    ns = namespace.rstrip("/")
    topics = {f"{ns}/displacement": DISPLACEMENT, f"{ns}/speed": SPEED}
    if force_topic:
        topics[f"{ns}/impact_force"] = IMPACT
    y, ang, om, fo = (np.asarray(stream[k]) for k in ("y", "angle", "omega", "force"))
    dt = float(np.asarray(stream["dt"]))

    def cdr(msgtype, **v):
        return bytes(ts.serialize_cdr(new_message(ts, msgtype, **v), msgtype))

    with BagWriter(path, topics, overwrite=overwrite) as w:
        for k in range(y.shape[0]):
            t_ns = int(round(k * dt * 1e9))
            stamp = T(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
            if force_topic and np.any(fo[k]):
                w.write(f"{ns}/impact_force", t_ns, cdr(IMPACT, header=H(stamp=stamp, frame_id="disc"), step=k,
                                                       fx=float(fo[k, 0]), fy=float(fo[k, 1])))
            w.write(f"{ns}/speed", t_ns, cdr(SPEED, header=H(stamp=stamp, frame_id=""), step=k,
                                              omega=float(om[k]), angle=float(ang[k])))
            w.write(f"{ns}/displacement", t_ns, cdr(DISPLACEMENT, header=H(stamp=stamp, frame_id="disc"),
                                                     step=k, x=float(y[k, 0]), y=float(y[k, 1])))
    return Path(path)
