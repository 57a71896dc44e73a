"""From a continuous measurement stream to a grey-box modal estimate.

The stream is what the rig (or ``plant_node``) delivers per sample k:
disc displacement ``y[k] = (X, Y)`` [m], encoder angle ``angle[k]`` [rad],
speed ``omega[k]`` [rad/s] and the hammer force ``force[k] = (Fx, Fy)`` [N]
applied over sample k (zero where no impact). :func:`identify_stream`

1. finds the impacts in the force (:func:`~.preprocess.impact_onsets`) and
   takes the last vertical and the last horizontal one;
2. takes the impact-free samples before the first impact as the reference
   record and checks they were taken at the impacts' speed;
3. subtracts the reference aligned on the encoder angle (run-out + 1X);
4. checks the amplitude against 30 % of the gap (flag, not an error);
5. cuts each impact's window and fits the 2-DOF model (:mod:`.grey_box`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agb_identification.grey_box import GreyBoxResult, IdentificationError, ImpactRecord, identify
from agb_identification.preprocess import (AmplitudeCheck, amplitude_check, impact_onsets,
                                           impact_window, subtract_reference)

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


def identify_stream(y, angle, omega, force, dt: float, *, window: float = 0.2, gap: float | None = None,
                    amplitude_fraction: float = 0.30, pre: int = 5, speed_tolerance: float = 0.01,
                    min_reference: float = 0.02, onset_threshold: float = 0.05,
                    **fit_kwargs) -> StreamResult:
    """Identify from one continuous stream (arrays of equal length N; see module doc).
    An impact starts where the force first exceeds ``onset_threshold`` of its peak."""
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
    for name, a in (("displacement", y), ("angle", angle), ("speed", omega), ("force", force)):
        if not np.all(np.isfinite(a)):
            raise IdentificationError(f"the {name} record has non-finite samples")
    if not (window > 0):
        raise IdentificationError(f"window must be positive, got {window}")
    onsets = impact_onsets(force, onset_threshold)
    if not onsets:
        raise IdentificationError("no impact force recorded (trigger a vertical and a horizontal impact)")
    dirs = [int(np.argmax(np.abs(force[k]))) for k in onsets]
    last = {}
    for k, d in zip(onsets, dirs):
        last[d] = k
    missing = [name for d, name in ((0, "vertical"), (1, "horizontal")) if d not in last]
    if missing:
        raise IdentificationError(f"no {' and no '.join(missing)} impact recorded: the 2-DOF model "
                                  "needs one in each direction")
    k_ref_end = onsets[0] - pre
    n_ref = max(k_ref_end, 0)
    warnings = []
    w_ref = float(np.mean(omega[:n_ref])) if n_ref else float("nan")
    turning = n_ref and w_ref > 0
    need = int(np.ceil(min_reference / dt))
    if turning:
        need = max(need, int(np.ceil(2 * np.pi / (w_ref * dt))) + 2)
    if n_ref < need:
        raise IdentificationError(f"the reference record before the first impact has {n_ref} samples; "
                                  f"need {need} (same speed, no impact{', one revolution' if turning else ''})")
    w_imp = float(np.mean(omega[onsets[0]:]))
    if abs(w_imp - w_ref) > speed_tolerance * max(abs(w_ref), 1.0):
        raise IdentificationError(f"the reference was taken at {w_ref:.2f} rad/s but the impacts at "
                                  f"{w_imp:.2f} rad/s: take it at the same speed")
    records, raw, checks = [], [], []
    for d, name in ((0, "vertical"), (1, "horizontal")):
        k = last[d]
        later = [o for o in onsets if o > k]
        stop = min(n, k + int(round(window / dt)), (later[0] - pre) if later else n)
        k0 = max(0, k - pre)
        seg = subtract_reference(y[k0:stop], angle[k0:stop], y[:n_ref], angle[:n_ref])
        rec = impact_window(force[k0:stop], seg, dt, window, onset=k - k0, pre=pre, label=name)
        if rec.force.shape[0] < int(round(window / dt)) + pre - 1:
            warnings.append(f"{name} impact window cut to {rec.force.shape[0] * dt:.3f} s "
                            "(end of record or next impact)")
        records.append(rec)
        raw.append(y[k0:stop])
        if gap is not None:
            c = amplitude_check(seg, gap, amplitude_fraction)
            checks.append(c)
            if not c.ok:
                warnings.append(f"{name} impact: {c.message}")
    fit = identify(records, dt, omega=w_imp, **fit_kwargs)
    return StreamResult(fit=fit, records=records, raw=raw, checks=checks, omega=w_imp,
                        reference_samples=n_ref, warnings=warnings)
