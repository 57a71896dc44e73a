"""Gain-scheduled LQR over rotor speed (issue 14): the single-point design of
:mod:`agb_controller.lqr` repeated on a speed grid and interpolated.

Pure numpy/scipy (no rclpy).

Design points
    At every speed of ``controller.yaml`` ``lqr_scheduled.speeds_rpm`` the
    design model of :mod:`agb_controller.design_model` (the same FE + MRE
    model, reduction and ZOH as the single-point LQR, the film coefficients
    at that speed) gets the design of :func:`design_point`: J4's weights,
    state unit and observer poles of the ``lqr`` section (R1, R2, the
    observer of :func:`lqr.design_lqr`), and three changes (NOT in the thesis;
    ``lqr_scheduled`` section; without them the design is exactly the
    single-point design at that speed):

    * the piezo valves' small-signal dynamics in the design model
      (``design_valve_slope``; the local PD loop and the strain gauge's
      one-sample delay, margins.valve_state_space, as the simulated loop has
      them; J4 neglects them, thesis sec. 3.2). Their states are driven by the
      command the controller applied, so the observer runs them open loop
      (zero rows of L: their estimate is exact up to the model);
    * a synchronous (1X) weight: a forward-whirl band filter at the design
      speed on the disc displacement, r+ = rho R(Omega Ts) r + (X, Y), with
      R a rotation (X + iY = e^{i Omega t} is the unbalance's forward whirl),
      rho = exp(-sigma_w Ts), and the weight ``synchronous_weight`` (in R1's units)
      on its output normalised to unit gain at Omega: the LQR cost then
      penalises the disc's 1X orbit at the running speed (frequency-shaped LQ,
      Gupta 1980; Anderson & Moore, Optimal Control, ch. 9), where J4's cost
      weighs the modes' displacements at every frequency alike. The filter is
      driven by the measured y (its rows of L are its input matrix, so its
      estimate is the filter of the measurement). The filter's decay rate
      sigma_w (``synchronous_bandwidth``) is the same at every speed: the 1X
      estimate settles in the same time everywhere, the band is
      +-sigma_w / 2 pi Hz wide (relative width sigma_w / Omega: narrow at top
      speed, where a narrow band costs least margin elsewhere, and wide at low
      speed, where the weighted filter's pole would otherwise sit lightly
      damped on the integral-regulator pair);
    * the integral weight (``integral_weight``, on both error integrals, in
      place of R1's last two entries): the integral-regulator pair (35-60 Hz)
      is where the film's softening and the valve law's gain act first (the
      loop's negative stiffness approaches static divergence), and the 1X
      weight's waterbed puts its amplification there; a larger integral weight
      holds that band's margin over the calibration's uncertainty.

    Why (docs/notes/issue-14.md): the unbalance response relative to the
    uncontrolled rotor is the output sensitivity S(z) = (I - P(z) C(z))^-1 at
    z = exp(i Omega Ts) in the unbalance's direction. J4's design lowers |S|
    at the critical speeds and, by the sensitivity integral (waterbed), raises
    it above 1 just past them, where the speed is after the criticals: the
    1X rises above off (1.1-1.35 x at 10-12 krpm). The scheduled design knows
    the running speed, so it can weigh exactly that frequency; the
    amplification moves to frequencies the unbalance does not excite at that
    speed (below the critical speeds when running above them).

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

from agb_common.params import ParamError, Params, load
from agb_controller.design_model import DesignModel, design_model
from agb_controller.lqr import LQRDesign, StateFeedbackController, design_lqr

__all__ = ["Schedule", "align", "design_schedule", "schedule_from_params", "design_point",
           "synchronous_filter", "ScheduledStateFeedbackController", "flip_design_model"]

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
    #: compensator model states: [rotor's reduced states, valves, synchronous filter] (counts)
    layout: tuple[int, int, int] = (8, 0, 0)

    @classmethod
    def from_designs(cls, rpms, designs: list[LQRDesign], digest: str = "") -> Schedule:
        st = {k: np.stack([getattr(d, k) if k in ("K", "Ki", "L") else getattr(d.dm, "Cr" if k == "C" else k)
                           for d in designs]) for k in ("F", "G", "C", "K", "Ki", "L")}
        nr = designs[0].dm.Ar.shape[0]
        n = st["F"].shape[1]
        # the valves add 4 states, the synchronous filter 2 (design_point's order)
        layout = {0: (nr, 0, 0), 2: (nr, 0, 2), 4: (nr, 4, 0), 6: (nr, 4, 2)}[n - nr]
        return cls(np.asarray(rpms, float), designs, designs[0].dm.ts, digest=digest, layout=layout, **st)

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
        """|K|, |L| on the rotor's reduced states, |Ki| and |K| on the synchronous
        filter (Frobenius) of the interpolated compensator at ``rpms``."""
        nr, nv, nw = self.layout
        out = {"rpm": np.asarray(rpms, float), "K": [], "Ki": [], "L": [], "K_sync": []}
        for r in out["rpm"]:
            m = self.matrices(r)
            out["K"].append(float(np.linalg.norm(m["K"][:, :nr])))        # on the rotor's reduced states
            out["Ki"].append(float(np.linalg.norm(m["Ki"])))
            out["L"].append(float(np.linalg.norm(m["L"][:nr])))
            out["K_sync"].append(float(np.linalg.norm(m["K"][:, nr + nv:])) if nw else 0.0)
        return {k: np.asarray(v) for k, v in out.items()}


def synchronous_filter(rpm: float, ts: float, bandwidth: float) -> tuple[np.ndarray, np.ndarray]:
    """(Aw, b) of the forward-whirl band filter r+ = Aw r + b (X, Y) at ``rpm``
    (module doc): Aw = rho R(Omega Ts), rho = exp(-bandwidth Ts) (``bandwidth``
    sigma_w [1/s]: the filter's decay rate, half-power half-band sigma_w / 2 pi
    [Hz] about the 1X), b the scalar input gain (1 - rho) that gives unit gain
    |r| = |X + iY| for a forward whirl at Omega."""
    om = rpm * RPM
    rho = math.exp(-bandwidth * ts)
    c, s = math.cos(om * ts), math.sin(om * ts)
    return rho * np.array([[c, -s], [s, c]]), 1.0 - rho


def design_point(dm: DesignModel, R1, R2, observer_poles, state_unit: float, observer_speed: float,
                 valve_slope: float = 0.0, sync_weight: float = 0.0, sync_bandwidth: float = 188.0,
                 integral_weight: float | None = None,
                 valve_params: Params | None = None) -> LQRDesign:
    """One design point (module doc): :func:`lqr.design_lqr` on ``dm`` (its
    observer gain L and, without the additions, the whole design), then with
    ``valve_slope`` > 0 the valves and with ``sync_weight`` > 0 the synchronous
    filter appended to the model (states [x_r, valves (2 per channel), r,
    integrals]) and the regulator designed again on it with Q = diag(R1 on
    x_r, 0 on the valves, sync_weight x gain normalisation on r, R1's integral weights or ``integral_weight`` on both
    integrals) / state_unit^2. Returns an :class:`lqr.LQRDesign` whose ``dm.F``,
    ``dm.G``, ``dm.Cr`` are the augmented compensator model (``dm.Ar`` ...
    stay the reduced rotor model's)."""
    import control

    from agb_controller.lqr import augmented

    n = dm.F.shape[0]
    if integral_weight is not None:
        R1 = np.asarray(R1, float)
        if R1.ndim != 1:
            raise ValueError("lqr_scheduled's additions need R1 as a diagonal (list)")
        R1 = np.concatenate([R1[:n], np.full(len(R1) - n, float(integral_weight))])
    d0 = design_lqr(dm, R1, R2, observer_poles, state_unit=state_unit, observer_speed=observer_speed)
    if valve_slope <= 0 and sync_weight <= 0:
        return d0
    R1 = np.asarray(R1, float)
    if R1.ndim != 1:
        raise ValueError("lqr_scheduled's additions need R1 as a diagonal (list)")
    F, G, C, L = dm.F, dm.G, dm.Cr, d0.L
    q = list(R1[:n])
    if valve_slope > 0:
        from agb_controller.margins import valve_state_space
        Av, bv, cv, dv = valve_state_space(valve_slope, valve_params)
        Avb, Bvb, Cvb = np.kron(np.eye(2), Av), np.kron(np.eye(2), bv[:, None]), np.kron(np.eye(2), cv[None, :])
        m = F.shape[0]
        F = np.block([[F, G @ Cvb], [np.zeros((4, m)), Avb]])
        G = np.vstack([G * dv, Bvb])
        C = np.hstack([C, np.zeros((2, 4))])
        L = np.vstack([L, np.zeros((4, 2))])
        q += [0.0] * 4
    if sync_weight > 0:
        if not sync_bandwidth > 0:
            raise ValueError(f"synchronous_bandwidth must be > 0, got {sync_bandwidth}")
        Aw, b = synchronous_filter(dm.rpm, dm.ts, sync_bandwidth)
        m = F.shape[0]
        # the filter's state is kept unscaled (input gain 1, so its rows of F and L do not change with
        # speed and interpolate exactly); the gain normalisation b goes into its weight
        F = np.block([[F, np.zeros((m, 2))], [C, Aw]])
        G = np.vstack([G, np.zeros((2, 2))])
        C = np.hstack([C, np.zeros((2, 2))])
        L = np.vstack([L, np.eye(2)])
        q += [sync_weight * b * b] * 2
    q += list(R1[n:])
    Q = np.diag(q) / state_unit ** 2
    R2m = np.diag(np.asarray(R2, float)) if np.ndim(R2) == 1 else np.asarray(R2, float)
    Fa, Ga = augmented(F, G, C)
    Ka, S, E = control.dlqr(Fa, Ga, Q, R2m)
    Ka = np.asarray(Ka)
    N = F.shape[0]
    return LQRDesign(replace(dm, F=F, G=G, Cr=C), Ka[:, :N], -Ka[:, N:], L, Q, R2m, np.asarray(S),
                     np.asarray(E), np.linalg.eigvals(F - L @ C), state_unit, observer_speed)


def design_schedule(rpms, ts: float = 2e-4, n_modes: int = 4, plant_params: Params | None = None,
                    **lqr_kwargs) -> Schedule:
    """Design points at ``rpms`` (increasing), signs aligned from the first
    point on; ``lqr_kwargs`` go to :func:`design_point` (R1, R2,
    observer_poles, state_unit, observer_speed, valve_slope, sync_weight,
    sync_damping)."""
    rpms = np.asarray(rpms, float)
    if rpms.ndim != 1 or len(rpms) < 1 or np.any(np.diff(rpms) <= 0) or not np.all(np.isfinite(rpms)):
        raise ValueError(f"design speeds must be finite and strictly increasing, got {rpms.tolist()}")
    designs, prev = [], None
    for r in rpms:
        dm = design_model(float(r), ts, n_modes, plant_params)
        if prev is not None:
            dm = align(dm, prev)
        prev = dm
        designs.append(design_point(dm, **lqr_kwargs))
    return Schedule.from_designs(rpms, designs, "|".join(d.dm.digest for d in designs))


_SCHEDULES: dict[str, Schedule] = {}
_FIELDS = ("F", "G", "C", "K", "Ki", "L")
#: bump when the design or the file layout changes (invalidates the disk cache)
CACHE_VERSION = 2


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
            return Schedule(z["rpms"], None, ts, *(z[f] for f in _FIELDS), digest=str(z["digest"]),
                            layout=tuple(int(v) for v in z["layout"]))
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
            np.savez(fh, rpms=sch.rpms, digest=np.array(sch.digest), layout=np.array(sch.layout),
                     **{f: getattr(sch, f) for f in _FIELDS})
        os.replace(tmp, path)           # atomic: parallel runs never read half a file
    except OSError:
        pass                            # a read-only cache only costs the design time


def _design_valve_slope(p: Params, sch) -> float:
    """[V/V] the stack slope of the valves in the design model: ``design_valves`` true -> the
    small-signal slope after a reversal (margins.small_signal_slope, valve.yaml with the calibration:
    the loop's operating condition, micron orbits are minor loops); false -> 0 (no valves)."""
    v = sch.get_any("design_valves", False)
    if not isinstance(v, bool):
        raise ParamError(p.source, "lqr_scheduled.design_valves", f"expected true or false, got {v!r}")
    if not v:
        return 0.0
    from agb_controller.margins import small_signal_slope
    return small_signal_slope()[0]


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
    key = "|".join([s.digest(), sch.digest(), plant.digest(), repr(ts), calibration_digest(),
                    load("agb_plant_sim:valve").digest()])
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
                observer_speed=s.float("observer_speed", 1.0, positive=True),
                valve_slope=_design_valve_slope(p, sch),
                sync_weight=sch.float("synchronous_weight", 0.0, nonnegative=True),
                sync_bandwidth=sch.float("synchronous_bandwidth", 188.0, positive=True),
                integral_weight=(sch.float("integral_weight", nonnegative=True)
                                 if sch.get_any("integral_weight", None) is not None else None))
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
