"""Gain-scheduled LQR over rotor speed (issue 14): the single-point design of
:mod:`agb_controller.lqr` repeated on a speed grid and interpolated.

Pure numpy/scipy (no rclpy).

Design points
    At every speed of ``controller.yaml`` ``lqr_scheduled.speeds_rpm`` the
    design model of :mod:`agb_controller.design_model` (the same FE + MRE
    model, reduction and ZOH as the single-point LQR, the film coefficients
    at that speed) gets the single-point design of :func:`lqr.design_lqr`
    with the weights, state unit and observer poles of the ``lqr`` section
    (J4's R1, R2 and observer poles): only the design speed changes.

One state coordinate system over speed
    The reduced states are modal, x_r = [eta_1..eta_4, deta_1..deta_4], eta_j
    the mode's disc displacement along its orbit's major axis (design_model.py
    step 3). That definition is physical, so the same coordinate means the same
    motion at every speed, up to the sign of the axis (an SVD's choice) and
    the order of the modes. :func:`align` fixes both along the grid: the
    overlap S = W_i T_(i-1) of neighbouring bases (x_r,i ~ S x_r,(i-1)) must be
    a signed permutation on the eta block (|diagonal| > 0.5 of its row:
    checked, a mode swap raises), and mode j is flipped where S_jj < 0.

Interpolation
    Between neighbouring design points every matrix of the compensator
    (F, G, C of the observer model, K, Ki, L) is interpolated linearly in speed
    (clamped outside the grid). In the common coordinates the compensator
    then varies continuously with the measured speed: the gains are bumpless
    across design points by construction (no state transformation, no jump at a
    grid speed). Stability between design points is NOT implied by stability at
    them; :func:`agb_controller.margins.speed_sweep` checks the frozen-speed
    closed loop on a fine grid (tests/agb_controller/test_scheduled_lqr.py, 250 rpm).

Bumpless mode switching
    :meth:`ScheduledStateFeedbackController.bumpless` (and the single-point
    controller's, lqr.py) starts the observer from the state estimate the
    measurement allows (least-norm x_hat with C x_hat = y) and sets the error
    integral so that the first command equals the last command of the
    controller it replaces.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np

from agb_controller.design_model import DesignModel, design_model
from agb_controller.lqr import LQRDesign, StateFeedbackController, design_lqr
from agb_common.params import ParamError, Params, load

__all__ = ["Schedule", "align", "design_schedule", "schedule_from_params",
           "ScheduledStateFeedbackController", "flip_design_model"]

RPM = math.pi / 30.0


def flip_design_model(dm: DesignModel, signs) -> DesignModel:
    """``dm`` in the coordinates x' = P x, P = diag(signs) on [eta, deta]
    (one sign per mode, applied to eta_j and deta_j alike)."""
    s = np.asarray(signs, float)
    p = np.concatenate([s, s])
    return replace(dm, Ar=dm.Ar * p[:, None] * p[None, :], Br=dm.Br * p[:, None], Cr=dm.Cr * p[None, :],
                   T=dm.T * p[None, :], W=dm.W * p[:, None],
                   F=dm.F * p[:, None] * p[None, :], G=dm.G * p[:, None])


def align(dm: DesignModel, ref: DesignModel) -> DesignModel:
    """``dm`` with its modal coordinates' signs matched to ``ref`` (module doc).
    Raises ValueError if the modes of the two bases do not pair one to one
    in order (a mode swap between neighbouring design speeds: refine the grid)."""
    n = dm.Ar.shape[0] // 2
    S = dm.W @ ref.T                   # x_r(dm) ~ S x_r(ref)
    E = S[:n, :n]
    for j in range(n):
        row = np.abs(E[j])
        if row.argmax() != j or row[j] < 0.5 * row.sum():
            raise ValueError(f"design speeds {ref.rpm:g} -> {dm.rpm:g} rpm: mode {j + 1} does not continue "
                             f"mode {j + 1} (overlap row {np.round(E[j], 3).tolist()}); refine the speed grid")
    return flip_design_model(dm, np.where(np.diag(E) < 0, -1.0, 1.0))


@dataclass
class Schedule:
    """Design points on a speed grid (aligned coordinates) and the
    interpolated compensator at any speed."""
    rpms: np.ndarray                   # (m,) increasing
    designs: list[LQRDesign] | None    # None when loaded from the disk cache
    ts: float
    F: np.ndarray                      # (m, n, n) stacked per design point
    G: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Ki: np.ndarray
    L: np.ndarray
    digest: str = ""

    @classmethod
    def from_designs(cls, rpms, designs: list[LQRDesign], digest: str = "") -> Schedule:
        st = {k: np.stack([getattr(d, k) if k in ("K", "Ki", "L") else getattr(d.dm, "Cr" if k == "C" else k)
                           for d in designs]) for k in ("F", "G", "C", "K", "Ki", "L")}
        return cls(np.asarray(rpms, float), designs, designs[0].dm.ts, digest=digest, **st)

    def weights(self, rpm: float) -> tuple[int, float]:
        """(i, w): the compensator at ``rpm`` is (1 - w) point i + w point i + 1."""
        r = self.rpms
        if len(r) == 1 or rpm <= r[0]:
            return 0, 0.0
        if rpm >= r[-1]:
            return len(r) - 2, 1.0
        i = int(np.searchsorted(r, rpm, side="right") - 1)
        return i, float((rpm - r[i]) / (r[i + 1] - r[i]))

    def matrices(self, rpm: float) -> dict:
        """F, G, C, K, Ki, L interpolated at ``rpm``."""
        i, w = self.weights(float(rpm))
        if len(self.rpms) == 1:
            return {k: getattr(self, k)[0] for k in ("F", "G", "C", "K", "Ki", "L")}
        return {k: (1 - w) * getattr(self, k)[i] + w * getattr(self, k)[i + 1]
                for k in ("F", "G", "C", "K", "Ki", "L")}

    def frozen(self, rpm: float):
        """The interpolated compensator at ``rpm`` in the shape of an
        :class:`lqr.LQRDesign` (attributes ``dm.F``, ``dm.G``, ``dm.Cr``,
        ``dm.ts``, ``K``, ``Ki``, ``L``) for lqr.py's and frf.py's loop
        functions."""
        m = self.matrices(rpm)
        dm = SimpleNamespace(F=m["F"], G=m["G"], Cr=m["C"], ts=self.ts, rpm=float(rpm))
        return SimpleNamespace(dm=dm, K=m["K"], Ki=m["Ki"], L=m["L"])

    def gain_norms(self, rpms) -> dict:
        """|K|, |Ki|, |L| (Frobenius) of the interpolated compensator at ``rpms``,
        and the regulator's largest direct position gain per channel [V/m]."""
        out = {"rpm": np.asarray(rpms, float), "K": [], "Ki": [], "L": []}
        for r in out["rpm"]:
            m = self.matrices(r)
            for k in ("K", "Ki", "L"):
                out[k].append(float(np.linalg.norm(m[k])))
        return {k: np.asarray(v) for k, v in out.items()}


def design_schedule(rpms, ts: float = 2e-4, n_modes: int = 4, plant_params: Params | None = None,
                    **lqr_kwargs) -> Schedule:
    """Design points at ``rpms`` (increasing), signs aligned from the first
    point on; ``lqr_kwargs`` go to :func:`lqr.design_lqr` (R1, R2,
    observer_poles, state_unit, observer_speed)."""
    rpms = np.asarray(rpms, float)
    if rpms.ndim != 1 or len(rpms) < 1 or np.any(np.diff(rpms) <= 0) or not np.all(np.isfinite(rpms)):
        raise ValueError(f"design speeds must be finite and strictly increasing, got {rpms.tolist()}")
    designs, prev = [], None
    for r in rpms:
        dm = design_model(float(r), ts, n_modes, plant_params)
        if prev is not None:
            dm = align(dm, prev)
        prev = dm
        designs.append(design_lqr(dm, **lqr_kwargs))
    return Schedule.from_designs(rpms, designs, "|".join(d.dm.digest for d in designs))


_SCHEDULES: dict[str, Schedule] = {}
_FIELDS = ("F", "G", "C", "K", "Ki", "L")
#: bump when the design or the file layout changes (invalidates the disk cache)
CACHE_VERSION = 1


def _cache_path(key: str):
    import hashlib

    import scipy

    from agb_plant_sim.bearing.table import cache_dir
    h = hashlib.sha256(f"{CACHE_VERSION}|{scipy.__version__}|{np.__version__}|{key}".encode()).hexdigest()[:20]
    return cache_dir() / f"lqr_schedule_{h}.npz"


def _load_cached(key: str, ts: float) -> Schedule | None:
    path = _cache_path(key)
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            return Schedule(z["rpms"], None, ts, *(z[f] for f in _FIELDS), digest=str(z["digest"]))
    except (OSError, KeyError, ValueError):
        return None                      # unreadable: designed again and rewritten


def _store(key: str, sch: Schedule) -> None:
    import os
    import tempfile
    path = _cache_path(key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, rpms=sch.rpms, digest=np.array(sch.digest), **{f: getattr(sch, f) for f in _FIELDS})
        os.replace(tmp, path)           # atomic: parallel runs never read half a file
    except OSError:
        pass                            # a read-only cache only costs the design time


def schedule_from_params(p: Params | None = None) -> Schedule:
    """The schedule of ``controller.yaml``: speeds of ``lqr_scheduled``, every
    other setting of ``lqr`` (weights, observer, reduction, plant overrides),
    memoised in-process on the parameter digests and on disk (the bearing
    tables' cache directory, ``lqr_schedule_<hash>.npz``; about 0.5 s per
    design point the first time)."""
    from agb_plant_sim.calibration import calibration_digest

    p = p if p is not None else load("controller")
    s, sch = p.section("lqr"), p.section("lqr_scheduled")
    ts = p.float("sample_time", positive=True)
    ov = s.get_any("plant_overrides", []) or []
    if not isinstance(ov, list) or not all(isinstance(x, str) for x in ov):
        raise ParamError(p.source, "lqr.plant_overrides", f"expected a list of KEY=VALUE strings, got {ov!r}")
    plant = load("agb_plant_sim:plant", ov)
    rpms = sch.get_any("speeds_rpm", None)
    if not isinstance(rpms, list) or not rpms or not all(isinstance(v, (int, float)) for v in rpms):
        raise ParamError(p.source, "lqr_scheduled.speeds_rpm", f"expected a list of speeds [rpm], got {rpms!r}")
    rpms = [float(v) for v in rpms]
    if any(b <= a for a, b in zip(rpms, rpms[1:])) or not all(math.isfinite(v) and v >= 0 for v in rpms):
        raise ParamError(p.source, "lqr_scheduled.speeds_rpm",
                         f"speeds must be finite, >= 0 and strictly increasing, got {rpms}")
    key = "|".join([s.digest(), sch.digest(), plant.digest(), repr(ts), calibration_digest()])
    if key not in _SCHEDULES and (cached := _load_cached(key, ts)) is not None:
        _SCHEDULES[key] = cached
    if key not in _SCHEDULES:
        n_modes = s.int("n_states", lo=2) // 2
        if 2 * n_modes != s.int("n_states"):
            raise ParamError(p.source, "lqr.n_states", "must be even (complex pairs)")
        try:
            _SCHEDULES[key] = design_schedule(
                rpms, ts, n_modes, plant, R1=s.floats("r1", 2 * n_modes + 2), R2=s.floats("r2", 2),
                observer_poles=s.floats("observer_poles", 2 * n_modes),
                state_unit=s.float("state_unit", positive=True),
                observer_speed=s.float("observer_speed", 1.0, positive=True))
        except ValueError as exc:
            raise ParamError(p.source, "lqr_scheduled.speeds_rpm", str(exc)) from None
        _store(key, _SCHEDULES[key])
    return _SCHEDULES[key]


class ScheduledStateFeedbackController(StateFeedbackController):
    """The observer-based state feedback of lqr.py with its matrices taken
    from a :class:`Schedule` at the measured speed (``set_speed``, rad/s).

    Until a speed is given the compensator is the one of ``initial_rpm``
    (default: the grid's first speed). The matrices are re-interpolated when
    the speed has moved by more than ``resolution_rpm`` (default 1 rpm:
    the gains change by < 1e-3 of a 1,000 rpm grid step)."""

    def __init__(self, schedule: Schedule, reference=(0.0, 0.0), ts: float | None = None,
                 limit: float = 5.0, measurement_range: float = sys.float_info.max,
                 initial_rpm: float | None = None, resolution_rpm: float = 1.0):
        self.schedule = schedule
        self.resolution_rpm = float(resolution_rpm)
        super().__init__(schedule.frozen(schedule.rpms[0]), reference, ts, limit, measurement_range)
        self.rpm = float("nan")
        self.set_speed_rpm(schedule.rpms[0] if initial_rpm is None else initial_rpm)

    def set_speed(self, omega: float) -> None:
        """Measured spin speed [rad/s]; a non-finite or negative value is ignored."""
        self.set_speed_rpm(float(omega) / RPM)

    def set_speed_rpm(self, rpm: float) -> None:
        if not (math.isfinite(rpm) and rpm >= 0):
            return
        if abs(rpm - self.rpm) < self.resolution_rpm:        # False while self.rpm is nan
            return
        self.rpm = rpm
        m = self.schedule.matrices(rpm)
        self.F, self.G, self.C = m["F"], m["G"], m["C"]
        self.K, self.Ki, self.L = m["K"], m["Ki"], m["L"]
