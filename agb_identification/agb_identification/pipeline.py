"""From a continuous measurement stream to a grey-box modal estimate.

The stream is what the rig (or ``plant_node``) delivers per sample k:
disc displacement ``y[k] = (X, Y)`` [m], encoder angle ``angle[k]`` [rad],
speed ``omega[k]`` [rad/s] and the hammer force ``force[k] = (Fx, Fy)`` [N]
applied over sample k (zero where no impact). ``valid[k]`` (optional) is
False where the sample is missing (lost in transport, rejected): the values
there are ignored. Samples that are non-finite or outside the physical range
(:class:`~.config.SampleLimits`) are treated as missing too, and said so in
the warnings. :func:`identify_stream`

1. finds the impacts in the force (:func:`~.preprocess.impact_onsets`);
2. takes as reference record the latest unbroken run of impact-free samples
   before the first impact that is long enough (two revolutions, 20 ms), and
   checks it was taken at the impacts' speed;
3. for each direction takes the last impact whose window is complete (no
   missing sample from ``pre`` samples before the onset to ``window`` after
   it, or to the next impact); if none is, the one with the longest complete
   stretch, cut at its first missing sample (warned);
4. subtracts the reference aligned on the encoder angle (run-out + 1X);
5. checks the amplitude against 30 % of the gap (flag, not an error);
6. fits the 2-DOF model (:mod:`.grey_box`) to the two windows.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from agb_identification.config import SampleLimits
from agb_identification.grey_box import GreyBoxResult, IdentificationError, ImpactRecord, identify
from agb_identification.preprocess import (
    AmplitudeCheck,
    amplitude_check,
    impact_onsets,
    impact_window,
    subtract_reference,
)

__all__ = ["StreamResult", "identify_stream"]


@dataclass
class StreamResult:
    fit: GreyBoxResult
    records: list[ImpactRecord]          # windows actually fitted (after subtraction)
    raw: list[np.ndarray]                # the same windows before subtraction
    checks: list[AmplitudeCheck]
    omega: float
    reference_samples: int
    warnings: list[str] = field(default_factory=list)
    missing: int = 0                     # samples of the stream missing or rejected
    spans: dict[str, tuple[int, int]] = field(default_factory=dict)   # {"reference"|"vertical"|"horizontal": (k0, k1)}


def _runs(valid: np.ndarray, lo: int, hi: int) -> list[tuple[int, int]]:
    """Unbroken runs [a, b) of valid samples inside [lo, hi)."""
    v = np.zeros(max(hi - lo, 0) + 2, bool)
    v[1:-1] = valid[lo:hi]
    d = np.diff(v.astype(np.int8))
    return [(lo + a, lo + b) for a, b in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0])]


def _complete_until(valid: np.ndarray, k0: int, stop: int) -> int:
    """First missing sample in [k0, stop), or stop."""
    bad = np.nonzero(~valid[k0:stop])[0]
    return k0 + int(bad[0]) if bad.size else stop


def identify_stream(y: ArrayLike, angle: ArrayLike, omega: ArrayLike, force: ArrayLike, dt: float, *, window: float = 0.2, gap: float | None = None,
                    amplitude_fraction: float = 0.30, pre: int = 5, speed_tolerance: float = 0.01,
                    min_reference: float = 0.02, onset_threshold: float = 0.05, valid: ArrayLike | None = None,
                    limits: SampleLimits | None = None, **fit_kwargs: Any) -> StreamResult:
    """Identify from one stream (arrays of equal length N; see module doc).
    An impact starts where the force first exceeds ``onset_threshold`` of its
    peak. ``limits``: the physical sample range (default: identification.yaml)."""
    y = np.asarray(y, float)
    angle = np.asarray(angle, float)
    omega = np.asarray(omega, float)
    force = np.asarray(force, float)
    n = y.shape[0] if y.ndim == 2 else 0
    if n == 0:
        raise IdentificationError("no displacement samples recorded")
    if angle.shape != (n,) or omega.shape != (n,) or force.shape != (n, 2) or y.shape != (n, 2):
        raise IdentificationError(f"stream arrays disagree: y {y.shape}, angle {angle.shape}, "
                                  f"omega {omega.shape}, force {force.shape}")
    valid = np.ones(n, bool) if valid is None else np.asarray(valid, bool).copy()
    if valid.shape != (n,):
        raise IdentificationError(f"valid mask has shape {valid.shape}, the stream {n} samples")
    if not (np.isfinite(dt) and 0 < dt <= 1.0):
        raise IdentificationError(f"sample time must be in (0, 1] s, got {dt}")
    if not (np.isfinite(window) and window > 0):
        raise IdentificationError(f"window must be a positive number of seconds, got {window}")
    if isinstance(pre, bool) or not isinstance(pre, (int, np.integer)) or not 0 <= pre < n:
        raise IdentificationError(f"pre must be an integer in [0, {n}), got {pre!r}")
    limits = limits if limits is not None else SampleLimits.from_params()
    warnings = []
    bad = valid & ~limits.mask(y, angle, omega, force)
    if bad.any():
        warnings.append(f"{int(bad.sum())} samples non-finite or outside the physical range "
                        f"({limits.describe()}) treated as missing")
        valid &= ~bad
    missing = int(n - valid.sum())
    if not valid.any():
        raise IdentificationError("no valid displacement and speed samples")
    # missing samples take no part in anything below; the force is kept where it
    # is itself valid (a pulse with a missing displacement sample is still one pulse)
    with np.errstate(invalid="ignore"):
        force_ok = (np.abs(force) <= limits.force).all(axis=1)
    force = np.where(force_ok[:, None], force, 0.0)
    y = np.where(valid[:, None], y, 0.0)
    omega = np.where(valid, omega, 0.0)
    angle = np.where(valid, angle, 0.0)
    n_win = n if window / dt >= n else int(round(window / dt))      # no int overflow
    onsets = impact_onsets(force, onset_threshold)
    if not onsets:
        raise IdentificationError("no impact force recorded (trigger a vertical and a horizontal impact)")
    dirs = [int(np.argmax(np.abs(force[k]))) for k in onsets]
    missing_dirs = [name for d, name in ((0, "vertical"), (1, "horizontal")) if d not in dirs]
    if missing_dirs:
        raise IdentificationError(f"no {' and no '.join(missing_dirs)} impact recorded: the 2-DOF model "
                                  "needs one in each direction")
    # reference: the latest unbroken impact-free run before the first impact that is long enough
    k_ref_end = max(onsets[0] - pre, 0)
    runs = _runs(valid, 0, k_ref_end)
    need = int(np.ceil(min_reference / dt))

    def need_for(a: int, b: int) -> int:
        w = float(np.mean(omega[a:b]))
        return max(need, int(np.ceil(2 * np.pi / (w * dt))) + 2) if w > 0 else need

    good = [(a, b) for a, b in runs if b - a >= need_for(a, b)]
    if not good:
        a, b = max(runs, key=lambda r: r[1] - r[0], default=(0, 0))
        lost = k_ref_end - int(valid[:k_ref_end].sum())
        raise IdentificationError(
            f"the reference record before the first impact has {k_ref_end} samples"
            + (f" ({lost} missing, longest unbroken run {b - a})" if lost else "")
            + f"; need {need_for(a, b) if b > a else need} unbroken (same speed, no impact, "
            "two revolutions when turning)")
    r0, r1 = good[-1]
    n_ref = r1 - r0
    w_ref = float(np.mean(omega[r0:r1]))
    after = valid[onsets[0]:]
    w_imp = float(np.mean(omega[onsets[0]:][after]))
    if abs(w_imp - w_ref) > speed_tolerance * max(abs(w_ref), 1.0):
        raise IdentificationError(f"the reference was taken at {w_ref:.2f} rad/s but the impacts at "
                                  f"{w_imp:.2f} rad/s: take it at the same speed")
    records, raw, checks = [], [], []
    spans = {"reference": (r0, r1)}
    for d, name in ((0, "vertical"), (1, "horizontal")):
        complete, longest = None, None       # latest complete window; longest broken one
        for k, dk in zip(onsets, dirs):
            if dk != d:
                continue
            later = [o for o in onsets if o > k]
            stop = min(n, k + n_win, (later[0] - pre) if later else n)
            k0 = max(0, k - pre)
            end = _complete_until(valid, k0, stop)
            if end == stop:
                complete = (k, k0, end)
            elif longest is None or end - k0 >= longest[2] - longest[1]:
                longest = (k, k0, end)
        chosen = complete if complete is not None else longest
        assert chosen is not None        # every direction has an impact (checked above)
        k, k0, end = chosen
        last_k = max(o for o, dk in zip(onsets, dirs) if dk == d)
        if end - k <= 8:
            raise IdentificationError(
                f"every {name} impact window has missing samples right after the impact "
                f"(longest unbroken stretch {end - k0} samples): hit again")
        if complete is None:
            warnings.append(f"{name} impact window cut to {(end - k0) * dt:.3f} s by a missing sample "
                            f"at sample {end} of the stream")
        elif k != last_k:
            warnings.append(f"{name} impact: the last one's window has missing samples; used the one "
                            f"at sample {k}")
        seg = subtract_reference(y[k0:end], angle[k0:end], y[r0:r1], angle[r0:r1])
        rec = impact_window(force[k0:end], seg, dt, window, onset=k - k0, pre=pre, label=name)
        if complete is not None and rec.force.shape[0] < n_win + pre - 1:
            warnings.append(f"{name} impact window cut to {rec.force.shape[0] * dt:.3f} s "
                            "(end of record or next impact)")
        records.append(rec)
        raw.append(y[k0:end])
        spans[name] = (k0, k0 + rec.force.shape[0])
        if gap is not None:
            c = amplitude_check(seg, gap, amplitude_fraction)
            checks.append(c)
            if not c.ok:
                warnings.append(f"{name} impact: {c.message}")
    fit = identify(records, dt, omega=w_imp, **fit_kwargs)
    return StreamResult(fit=fit, records=records, raw=raw, checks=checks, omega=w_imp,
                        reference_samples=n_ref, warnings=warnings, missing=missing, spans=spans)
