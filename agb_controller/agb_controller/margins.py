"""Stability margins of the sampled-data loop across speed and over the model's
uncertainty (issue 14). Pure numpy/scipy (no rclpy).

The loop, exactly as the simulation runs it (runup.py's delays):

* plant: the full FE + MRE model at the speed (:func:`design_model.full_model`,
  148 states with the calibrated housing), ZOH at Ts for the valve voltages
  and a disc force;
* valves: the piezo valves' small-signal dynamics (:func:`frf.valve_tf`: the
  local PD loop around a stack of slope g behind its one-sample delay, the
  strain gauge of sample k read at k+1), one per differential channel, the
  command of sample k acting on the film over step k; g is the stack's
  slope just after a reversal (small signal, ``PIHysteresis.slope_range``
  [0], 0.61 V/V) unless given;
* controller: the discrete law of pid.py / lqr.py / scheduled_lqr.py as a
  state space y -> u (the LQR's predictor observer: u(k) from y up to k-1,
  its one-sample delay).

Per speed and controller:

* closed-loop eigenvalues, the largest growth rate among the poles the loop
  moves (``growth``; the FE model's untouched undamped modes set aside), and
  the damping of the first two pairs: the oscillating poles (5-400 Hz) that
  dominate the disc response to a disc force (modal peak gain, as
  agb_tools/validation/studies.py ``dominant_pair``), pair 1 the largest;
* disk margins (Seiler, Packard & Gahinet 2020, balanced sigma = 0) at the
  plant input (valve command): loop-at-a-time per channel,
  alpha_j = 1 / max_w |S_jj - 1/2| with S = (I + L)^-1, L = -K(z) P(z), and
  the multiloop bound 1 / max_w sigma_max(S - I/2) (a lower bound of the
  margin against simultaneous independent changes of both channels); with
  the gain margin [(2 - a)/(2 + a), (2 + a)/(2 - a)] and phase margin
  2 atan(a/2) that a disk of size a guarantees. Frequencies: 0.5 Hz to the
  Nyquist 2,500 Hz (log and linear grid) plus every open- and closed-loop
  pole frequency, so no lightly damped peak is stepped over. An unstable
  loop has margin 0.

Uncertainty (:func:`robustness`): the calibration's 1-sigma intervals
(config/calibration.yaml ``fitted``: housing kX, kY, c, valve-law exponent n)
and film stiffness and damping +-20 % (issue 14's default where the
calibration gives no interval: clearance and speed dependence of the film);
the valve-law exponent acts on B* as n / n_fit (B*/K ~ (h0/3) dlnCd/du,
calibrate.py; dlnCd/du ~ n) and the stack slope on the valves over its
whole range (small-signal to steepest branch). Worst case over the
one-at-a-time ends, the corners of the box (``corners``, 2^7) and a Monte
Carlo distribution (uniform in the box).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agb_common.params import Params, load

__all__ = ["SampledPlant", "sampled_plant", "controller_ss", "closed_loop", "loop_frequency_grid",
           "analyse", "speed_sweep", "UNCERTAINTY", "Perturbation", "robustness", "CONTROLLERS",
           "disk_gain_phase", "valve_state_space", "small_signal_slope", "sensitivity_at"]

#: controllers analysed by default (controller.yaml modes)
CONTROLLERS = ("p", "pid", "pid_retuned", "lqr", "lqr_scheduled")

#: [1/s] a moved pole grows only if Re s exceeds this (as agb_tools/validation/studies.py GROWTH_FLOOR): the
#: FE shaft modes above 1.2 kHz carry no structural damping in this model (thesis sec. 3.2: neglected; zeta
#: ~ 1e-5 .. 1e-4), and a loop moves their Re s by < 0.5 1/s either way (measured +0.02 1/s at 1.6 kHz,
#: 1,500 rpm, pid_retuned), less than any structural damping of a steel rotor removes (zeta_s omega >= 1
#: 1/s for zeta_s >= 1e-4 at >= 1.6 kHz). A real divergence (static, spill-over) grows at 20-1000 1/s here.
GROWTH_FLOOR = 1.0

#: [Hz] disk margins are taken up to here (``disk_margin``); ``disk_margin_full`` up to the Nyquist
#: frequency. Above, the FE shaft modes (first at ~1.4-1.7 kHz) have zeta ~ 1e-5 .. 1e-4 without structural
#: damping (see GROWTH_FLOOR): |S| there is a pole-zero pair on the unit circle and the full-band margin is a
#: margin against the model's missing damping (measured 0.018 at 1,000 rpm, 1,625 Hz, lqr_scheduled), not
#: one the controllers' gains or phase set
CONTROL_BAND_HZ = 1200.0

#: [1/s] |s| below this is the integral action's slow drift (controller.yaml: J4's Ki has the sign
#: of Kp): reported, not counted as a growth (as agb_tools/validation/studies.py)
SLOW = 1.0


@dataclass
class SampledPlant:
    """Discrete plant with valves: X(k+1) = A X + B u + E f, y = C X."""
    rpm: float
    ts: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    n_rotor: int
    _eig: tuple | None = field(default=None, repr=False)

    @property
    def eig(self) -> tuple[np.ndarray, np.ndarray]:
        """(eigenvalues, right eigenvectors) of A, computed once."""
        if self._eig is None:
            self._eig = np.linalg.eig(self.A)
        return self._eig

    @property
    def open_loop(self) -> np.ndarray:
        return self.eig[0]


_VALVES: dict = {}


def _valve_params(valve_params: Params | None = None):
    """ValveParams of ``valve_params`` (default valve.yaml with the calibration), memoised."""
    from agb_plant_sim.calibration import calibration_digest
    from agb_plant_sim.piezo_valve import ValveParams
    if valve_params is not None:
        return ValveParams.from_params(valve_params)
    key = calibration_digest()
    if key not in _VALVES:
        _VALVES[key] = ValveParams.from_params(load("agb_plant_sim:valve"))
    return _VALVES[key]


def valve_state_space(slope: float, valve_params: Params | None = None):
    """One valve as w+ = Av w + bv u, u_eff = cv w + dv u (frf.valve_tf's
    V(z) = z e1' (zI - Av)^-1 bv): (Av, bv, cv, dv). Also the valve model of the
    scheduled LQR's design (scheduled_lqr.py)."""
    vp = _valve_params(valve_params)
    kp, kd, N, t = vp.kp, vp.kd, vp.derivative_filter, vp.sample_time
    g = float(slope)
    Av = np.array([[-g * (kp + N * kd), -g * N], [-t * N * kd, 1 - t * N]])
    ff = 1.0 if vp.reference_feedforward else 0.0
    bv = np.array([g * (ff + kp + N * kd), t * N * kd])
    # V(z) = z e1'(zI - Av)^-1 bv = e1' bv + e1' Av (zI - Av)^-1 bv
    return Av, bv, Av[0].copy(), float(bv[0])


_valve_ss = valve_state_space


def small_signal_slope(valve_params: Params | None = None) -> tuple[float, float]:
    """(small-signal slope after a reversal, steepest branch slope) of the stack [V/V]."""
    from agb_plant_sim.piezo_valve import PIHysteresis
    return tuple(float(g) for g in PIHysteresis(_valve_params(valve_params)).slope_range)


def sampled_plant(rpm: float, plant_params: Params | None = None, ts: float = 2e-4,
                  valve_slope: float | None = None, fm=None) -> SampledPlant:
    """The loop's plant at ``rpm`` (module doc). ``valve_slope`` None: the
    small-signal slope; 0 or negative: no valves (quasi-static B*). ``fm``: a
    :class:`design_model.FullModel` to use instead (perturbed models)."""
    from agb_controller.design_model import full_model, zoh

    fm = full_model(rpm, plant_params) if fm is None else fm
    Fd, GE = zoh(fm.A, np.hstack([fm.B, fm.E]), ts)
    Gd, Ed = GE[:, :2], GE[:, 2:]
    n = Fd.shape[0]
    g = small_signal_slope()[0] if valve_slope is None else float(valve_slope)
    if g <= 0:
        return SampledPlant(rpm, ts, Fd, Gd, fm.C, Ed, n)
    Av, bv, cv, dv = _valve_ss(g)
    Avb, Bvb = np.kron(np.eye(2), Av), np.kron(np.eye(2), bv[:, None])
    Cvb = np.kron(np.eye(2), cv[None, :])
    A = np.block([[Fd, Gd @ Cvb], [np.zeros((4, n)), Avb]])
    B = np.vstack([Gd * dv, Bvb])
    C = np.hstack([fm.C, np.zeros((2, 4))])
    E = np.vstack([Ed, np.zeros((4, 2))])
    return SampledPlant(rpm, ts, A, B, C, E, n)


def _diag2(g):
    return np.diag(np.broadcast_to(np.asarray(g, float), (2,)).astype(float))


def controller_ss(mode: str, cp: Params | None = None, rpm: float = 0.0):
    """(Ac, Bc, Cc, Dc) of controller ``mode`` of controller.yaml as the map
    y -> u (r = 0, e = -y, no saturation): xc+ = Ac xc + Bc y, u = Cc xc + Dc y.
    None for ``off``. ``rpm``: the speed ``lqr_scheduled`` is frozen at."""
    cp = cp if cp is not None else load("controller")
    ts = cp.float("sample_time", positive=True)
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    if mode == "off":
        return None
    if mode == "p":
        a = 2 * math.pi * cp.float("p.cutoff", positive=True) * ts
        Kp = _diag2(cp.floats("p.kp", 2))
        # v_k = (v_{k-1} - a Kp y_k)/(1 + a), u = v, state v_{k-1}
        return I2 / (1 + a), -a * Kp / (1 + a), I2 / (1 + a), -a * Kp / (1 + a)
    if mode in ("pid", "pid_retuned"):
        Kp, Ki, Kd = (_diag2(cp.floats(f"{mode}.{k}", 2)) for k in ("kp", "ki", "kd"))
        wf = 2 * math.pi * cp.float(f"{mode}.derivative_cutoff", positive=True)
        b = 1.0 / (1 + wf * ts)
        # state [I_{k-1}, D_{k-1}, e_{k-1}], e = -y:
        # I_k = I + Ki Ts e; D_k = b (D + Kd wf (e - e_prev)); u = Kp e + I_k + D_k
        Ac = np.block([[I2, Z2, Z2], [Z2, b * I2, -b * wf * Kd], [Z2, Z2, Z2]])
        Bc = np.vstack([-Ki * ts, -b * wf * Kd, -I2])
        Cc = np.hstack([I2, b * I2, -b * wf * Kd])
        Dc = -(Kp + Ki * ts + b * wf * Kd)
        return Ac, Bc, Cc, Dc
    if mode in ("lqr", "lqr_scheduled"):
        if mode == "lqr":
            from agb_controller.lqr import design_from_params
            d = design_from_params(cp)
        else:
            from agb_controller.scheduled_lqr import schedule_from_params
            d = schedule_from_params(cp).frozen(rpm)
        return _observer_ss(d)
    raise ValueError(f"unknown controller mode {mode!r}")


def controller_factory(mode: str, cp: Params | None = None):
    """``rpm -> controller_ss(mode, cp, rpm)`` with the design (or schedule)
    made once: for sweeps."""
    cp = cp if cp is not None else load("controller")
    if mode == "lqr":
        ss = controller_ss(mode, cp)
        return lambda rpm: ss
    if mode == "lqr_scheduled":
        from agb_controller.scheduled_lqr import schedule_from_params
        sch = schedule_from_params(cp)
        return lambda rpm: _observer_ss(sch.frozen(rpm))
    ss = controller_ss(mode, cp)
    return lambda rpm: ss


def _observer_ss(d):
    F, G, C, K, Ki, L = d.dm.F, d.dm.G, d.dm.Cr, d.K, d.Ki, d.L
    n = F.shape[0]
    I2 = np.eye(2)
    # x̂+ = (F - G K - L C) x̂ + G Ki zi + L y, zi+ = zi - y, u = -K x̂ + Ki zi
    Ac = np.block([[F - G @ K - L @ C, G @ Ki], [np.zeros((2, n)), I2]])
    Bc = np.vstack([L, -I2])
    Cc = np.hstack([-K, Ki])
    return Ac, Bc, Cc, np.zeros((2, 2))


def closed_loop(pl: SampledPlant, ctrl) -> np.ndarray:
    """Closed-loop matrix of plant and controller state space (states [X, xc])."""
    if ctrl is None:
        return pl.A
    Ac, Bc, Cc, Dc = ctrl
    return np.block([[pl.A + pl.B @ Dc @ pl.C, pl.B @ Cc], [Bc @ pl.C, Ac]])


def loop_frequency_grid(ts: float, extra_hz=()) -> np.ndarray:
    """[Hz] 0.5 Hz .. Nyquist: 300 log + 300 linear points and ``extra_hz`` (pole
    frequencies, with +-0.1 % neighbours), sorted, unique."""
    fn = 0.5 / ts
    e = np.asarray([f for f in np.ravel(extra_hz) if 0.5 < f < fn], float)
    f = np.concatenate([np.geomspace(0.5, fn, 300), np.linspace(1.0, fn, 300), e, e * 0.999, e * 1.001])
    return np.unique(f[(f > 0) & (f <= fn)])


def _frf(A, B, C, z, eig=None):
    """C (zI - A)^-1 B at the points z (vectorised over z by A's eigenbasis)."""
    lam, V = eig if eig is not None else np.linalg.eig(A)
    CV = C @ V
    WB = np.linalg.solve(V, B)
    return np.einsum("ik,fk,kj->fij", CV, 1.0 / (z[:, None] - lam[None, :]), WB)


def _ctrl_frf(ctrl, z):
    Ac, Bc, Cc, Dc = ctrl
    n = Ac.shape[0]
    X = np.linalg.solve(z[:, None, None] * np.eye(n)[None] - Ac[None], np.broadcast_to(Bc, (len(z),) + Bc.shape))
    return np.einsum("ik,fkj->fij", Cc, X) + Dc[None]


def disk_gain_phase(alpha: float) -> dict:
    """Gain interval [dB] and phase margin [deg] a balanced disk margin guarantees."""
    if not alpha > 0:
        return {"gain_db": [0.0, 0.0], "phase_deg": 0.0}
    if alpha >= 2:
        return {"gain_db": [-math.inf, math.inf], "phase_deg": 90.0 if alpha == 2 else
                float(math.degrees(2 * math.atan(alpha / 2)))}
    lo, hi = (2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)
    return {"gain_db": [20 * math.log10(lo), 20 * math.log10(hi)],
            "phase_deg": float(math.degrees(2 * math.atan(alpha / 2)))}


def modal_peak_gains(M, E, C, ts, n_plant: int, eig=None):
    """Poles of the discrete loop ``M`` (s-plane) and their modal peak gain
    ||C v_i|| |w_i E| / (1 - |z_i|) from a disc force (E, C on the first
    ``n_plant`` states): how much each pole shows in the disc response.
    ``eig``: M's (eigenvalues, eigenvectors) if already known."""
    lam, V = np.linalg.eig(M) if eig is None else eig
    W = np.linalg.inv(V)
    gain = (np.linalg.norm(C @ V[:n_plant], axis=0) * np.linalg.norm(W[:, :n_plant] @ E, axis=1)
            / np.maximum(1 - np.abs(lam), 1e-12))
    return np.log(lam.astype(complex)) / ts, gain


#: a pole "shows" in the disc response if its modal peak gain is at least this share of its band's largest
VISIBLE = 0.1


def first_pairs(s, gain, split_hz: float, fmax_hz: float = 400.0) -> dict:
    """The first two pairs (module doc): in the first-mode band (5 Hz ..
    ``split_hz``) and the second (``split_hz`` .. ``fmax_hz``) the two
    oscillating poles (Im > 0) with the largest modal peak gain (the
    backward and forward whirl a hammer test at the disc sees), by frequency;
    ``zeta_min_pairK``: the smallest damping ratio of the band's poles that
    show (gain >= VISIBLE x the band's largest), the conservative figure."""
    f = s.imag / (2 * math.pi)
    out = {}
    for k, (lo, hi) in enumerate(((5.0, split_hz), (split_hz, fmax_hz)), 1):
        idx = np.nonzero((f > lo) & (f < hi))[0]
        if not len(idx):
            out.update({f"pair{k}_fn_hz": [], f"pair{k}_zeta": [], f"zeta_min_pair{k}": math.nan})
            continue
        top = idx[np.argsort(-gain[idx])][:2]
        top = top[np.argsort(f[top])]
        z = -s.real / np.abs(s)
        vis = idx[gain[idx] >= VISIBLE * gain[idx].max()]
        out.update({f"pair{k}_fn_hz": f[top].tolist(), f"pair{k}_zeta": z[top].tolist(),
                    f"zeta_min_pair{k}": float(z[vis].min())})
    return out


def band_split_hz(pl: SampledPlant) -> float:
    """[Hz] between the open loop's first and second modes: geometric mean of
    the 2nd and 3rd of its four most visible poles (5-400 Hz) by frequency."""
    s, g = modal_peak_gains(pl.A, pl.E, pl.C, pl.ts, pl.A.shape[0], pl.eig)
    f = s.imag / (2 * math.pi)
    idx = np.nonzero((f > 5.0) & (f < 400.0))[0]
    top = np.sort(f[idx[np.argsort(-g[idx])][:4]])
    return float(math.sqrt(top[1] * top[2])) if len(top) == 4 else 190.0


def analyse(pl: SampledPlant, ctrl, split_hz: float | None = None, margins: bool = True) -> dict:
    """Eigenvalues, first two pairs and disk margins of one loop (module doc)."""
    ts = pl.ts
    M = closed_loop(pl, ctrl)
    eig = pl.eig if ctrl is None else np.linalg.eig(M)
    cl = eig[0]
    ol = pl.open_loop
    moved = (np.abs(cl[:, None] - ol[None, :]).min(axis=1) > 1e-9) if ctrl is not None else np.ones(len(cl), bool)
    zc = cl[moved & (np.abs(cl) > 0)]
    s = np.log(zc.astype(complex)) / ts
    fast = np.abs(s) >= SLOW
    growth = float(s.real[fast].max()) if np.any(fast) else -math.inf
    slow = float(s.real[~fast].max()) if np.any(~fast) else -math.inf
    i = int(np.argmax(np.where(fast, s.real, -np.inf))) if np.any(fast) else 0
    sp, gain = modal_peak_gains(M, pl.E, pl.C, ts, pl.A.shape[0], eig)
    split = band_split_hz(pl) if split_hz is None else split_hz
    out = {"stable": bool(growth < GROWTH_FLOOR), "growth_per_s": growth, "growth_hz": float(abs(s[i].imag) / 2 / math.pi),
           "slow_drift_per_s": slow, "band_split_hz": split, **first_pairs(sp, gain, split),
           "eigenvalues_s": s}
    if ctrl is None or not margins:
        out.update(disk_margin=math.nan, disk_margin_channels=[math.nan, math.nan], disk_margin_mimo=math.nan,
                   disk_margin_full=math.nan)
        return out
    # frequency grid with every pole frequency of plant and loop
    s_ol = np.log(ol[np.abs(ol) > 0].astype(complex)) / ts
    extra = np.concatenate([np.abs(s_ol.imag), np.abs(s.imag)]) / (2 * math.pi)
    f = loop_frequency_grid(ts, extra)
    z = np.exp(2j * math.pi * f * ts)
    P = _frf(pl.A, pl.B, pl.C, z, pl.eig)
    Kz = _ctrl_frf(ctrl, z)
    Lz = -np.einsum("fij,fjk->fik", Kz, P)            # loop broken at the plant input
    S = np.linalg.inv(np.eye(2)[None] + Lz)
    Sh = S - 0.5 * np.eye(2)[None]
    dia = np.abs(np.diagonal(Sh, axis1=1, axis2=2))          # (f, 2)
    mimo = np.linalg.svd(Sh, compute_uv=False)[:, 0]
    band = f <= CONTROL_BAND_HZ
    ok = out["stable"]
    ch = (1.0 / dia[band].max(axis=0)) if ok else np.zeros(2)
    out.update(disk_margin=float(ch.min()), disk_margin_channels=ch.tolist(),
               disk_margin_mimo=float(1.0 / mimo[band].max()) if ok else 0.0,
               disk_margin_hz=float(f[band][np.argmax(dia[band].max(axis=1))]),
               disk_margin_full=float(1.0 / dia.max()) if ok else 0.0,
               disk_margin_full_hz=float(f[np.argmax(dia.max(axis=1))]),
               **{f"disk_{k}": v for k, v in disk_gain_phase(float(ch.min())).items()})
    return out


def speed_sweep(rpms, modes=CONTROLLERS, cp: Params | None = None, plant_params: Params | None = None,
                valve_slope: float | None = None, fm_factory=None, progress=None,
                margins: bool = True) -> list[dict]:
    """:func:`analyse` at every speed for every mode (plus ``off``): rows
    ``{"rpm", "off": {...}, mode: {...}}``. ``fm_factory(rpm)``: a perturbed
    full model (default the calibrated one). ``margins=False``: eigenvalues
    and pairs only (no frequency response)."""
    cp = cp if cp is not None else load("controller")
    plant_params = plant_params if plant_params is not None else load("agb_plant_sim:plant")
    ts = cp.float("sample_time", positive=True)
    laws = {m: controller_factory(m, cp) for m in modes}
    rows = []
    for k, r in enumerate(np.asarray(rpms, float)):
        fm = fm_factory(float(r)) if fm_factory is not None else None
        pl = sampled_plant(float(r), plant_params, ts, valve_slope, fm=fm)
        split = band_split_hz(pl)
        row = {"rpm": float(r), "off": analyse(pl, None, split)}
        u0 = row["off"]["unbalance_m_per_n"] = unbalance_response(pl, None)
        for m in modes:
            c = laws[m](float(r))
            a = row[m] = analyse(pl, c, split, margins)
            a["unbalance_m_per_n"] = u = unbalance_response(pl, c)
            a["unbalance_ratio_to_off"] = u / u0 if r > 0 and u0 > 0 else math.nan
            a["sync_sensitivity"] = float(sensitivity_at(pl, c, r / 60.0)[0]) if r > 0 else math.nan
        rows.append(row)
        if progress:
            progress(k + 1, len(rpms), float(r))
    return rows


# ------------------------------------------------------------------ uncertainty
#: parameter box: name -> (low, nominal, high) and where it comes from
UNCERTAINTY = {
    "housing_kx": (7.46e6, 8.64e6, 1.00e7),     # [N/m] calibration.yaml `fitted`, 1 sigma
    "housing_ky": (5.61e6, 6.24e6, 6.95e6),     # [N/m] idem
    "housing_c": (787.0, 1160.0, 1712.0),       # [N s/m] idem (both directions)
    "valve_exponent": (1.54, 2.09, 2.65),       # [-] idem, acts on B* as n / 2.09
    "film_k_scale": (0.8, 1.0, 1.2),            # [-] issue 14: film stiffness +-20 %
    "film_d_scale": (0.8, 1.0, 1.2),            # [-] issue 14: film damping +-20 %
    # [V/V] the stacks' local slope (PIHysteresis.slope_range): nominal and low end the small-signal slope
    # after a reversal, high end the steepest branch (a large command swing)
    "valve_slope": (0.6045454545454546, 0.6045454545454546, 1.15),
}


@dataclass
class Perturbation:
    values: dict                 # UNCERTAINTY names -> values (valve_slope is the loop's, not the model's)

    def full_model(self, rpm: float, plant_params: Params | None = None):
        """The full model at ``rpm`` with this perturbation (film K, D, B* of the
        calibrated table scaled; housing support of the rotor model replaced)."""
        from agb_controller.design_model import _context, model_with

        ctx = _context(plant_params)
        K, D, Bs = ctx.coefficients(rpm)
        v = {k: self.values.get(k, UNCERTAINTY[k][1]) for k in UNCERTAINTY}
        K = K * v["film_k_scale"]
        D = D * v["film_d_scale"]
        Bs = Bs * v["valve_exponent"] / UNCERTAINTY["valve_exponent"][1]
        m = _rig_model(v["housing_kx"], v["housing_ky"], v["housing_c"], plant_params)
        return model_with(m, rpm, K, D, Bs)


_RIGS: dict = {}


def _rig_model(kx, ky, c, plant_params):
    from agb_plant_sim.calibration import calibration_digest
    from agb_plant_sim.rotor.rig import build_rig
    p = plant_params if plant_params is not None else load("agb_plant_sim:plant")
    key = (float(kx), float(ky), float(c), p.digest(), calibration_digest())
    if key not in _RIGS:
        ov = list(p.section("fe_linear").strings("rotor_overrides")) + [
            f"gas_bearing.support.kx={kx!r}", f"gas_bearing.support.ky={ky!r}",
            f"gas_bearing.support.cx={c!r}", f"gas_bearing.support.cy={c!r}"]
        _RIGS[key] = build_rig(load("agb_plant_sim:rotor", ov))
    return _RIGS[key]


def corners(names=None) -> list[dict]:
    """Every corner of the uncertainty box (2^n)."""
    names = list(UNCERTAINTY) if names is None else list(names)
    out = []
    for k in range(2 ** len(names)):
        out.append({nm: UNCERTAINTY[nm][2 if (k >> j) & 1 else 0] for j, nm in enumerate(names)})
    return out


def monte_carlo(n: int, seed: int = 0) -> list[dict]:
    """``n`` samples uniform in the uncertainty box."""
    rng = np.random.default_rng(seed)
    return [{k: float(rng.uniform(lo, hi)) for k, (lo, _, hi) in UNCERTAINTY.items()} for _ in range(n)]


def robustness(rpms, samples: list[dict], modes=CONTROLLERS, cp: Params | None = None,
               plant_params: Params | None = None, progress=None) -> dict:
    """:func:`speed_sweep` for every sample (dict of UNCERTAINTY values; missing
    ones nominal; ``valve_slope`` the stacks' slope): per mode the smallest disk
    margin and first-pair damping and the largest growth over speeds, per
    sample, the worst sample, and per speed the largest 1X response / off."""
    cp = cp if cp is not None else load("controller")
    plant_params = plant_params if plant_params is not None else load("agb_plant_sim:plant")
    res = {m: {"disk_margin": [], "zeta_pair1": [], "growth": [], "stable": [], "unbalance_ratio": []}
           for m in modes}
    cases = []
    for si, smp in enumerate(samples):
        pert = Perturbation(smp)
        g = float(smp.get("valve_slope", UNCERTAINTY["valve_slope"][1]))
        rows = speed_sweep(rpms, modes, cp, plant_params, g,
                           fm_factory=lambda r: pert.full_model(r, plant_params))
        cases.append({"sample": dict(smp)})
        for m in modes:
            res[m]["disk_margin"].append(min(r[m]["disk_margin"] for r in rows))
            res[m]["zeta_pair1"].append(min(r[m]["zeta_min_pair1"] for r in rows))
            res[m]["growth"].append(max(r[m]["growth_per_s"] for r in rows))
            res[m]["stable"].append(all(r[m]["stable"] for r in rows))
            res[m]["unbalance_ratio"].append([r[m]["unbalance_ratio_to_off"] for r in rows])
        if progress:
            progress(si + 1, len(samples))
    out = {"cases": cases, "rpms": list(map(float, rpms)), "modes": {}}
    for m in modes:
        r = {k: np.asarray(v) for k, v in res[m].items()}
        w = int(np.argmin(r["disk_margin"]))
        out["modes"][m] = {**{k: v.tolist() for k, v in r.items()},
                           "worst_disk_margin": float(r["disk_margin"].min()), "worst_case": cases[w],
                           "worst_zeta_pair1": float(r["zeta_pair1"].min()),
                           "worst_zeta_case": cases[int(np.argmin(r["zeta_pair1"]))],
                           "stable_fraction": float(r["stable"].mean()),
                           # per speed: the largest steady 1X response / off over the cases (nan at 0 rpm)
                           "unbalance_ratio_max": np.max(r["unbalance_ratio"], axis=0).tolist()}
    return out


def sensitivity_at(pl: SampledPlant, ctrl, freqs_hz) -> np.ndarray:
    """[-] sigma_max of the output sensitivity S_o(z) = (I - P(z) K(z))^-1 at
    z = exp(i 2 pi f Ts) for ``freqs_hz`` (P: valve command -> disc, with the
    valves; K: the controller's y -> u): the factor by which the loop changes
    a disc displacement of that frequency in the worst direction. The steady
    unbalance response relative to off (:func:`unbalance_response`) is
    |S_o Pf f| / |Pf f| at the spin frequency: S_o in the unbalance's direction,
    at most this. 1 for ``ctrl`` None."""
    f = np.atleast_1d(np.asarray(freqs_hz, float))
    if ctrl is None:
        return np.ones(len(f))
    z = np.exp(2j * math.pi * f * pl.ts)
    P = _frf(pl.A, pl.B, pl.C, z, pl.eig)
    Kz = _ctrl_frf(ctrl, z)
    S = np.linalg.inv(np.eye(2)[None] - np.einsum("fij,fjk->fik", P, Kz))
    return np.linalg.svd(S, compute_uv=False)[:, 0]


def unbalance_response(pl: SampledPlant, ctrl) -> float:
    """[m/N] steady 1X disc orbit's semi-major axis per newton of a forward
    rotating disc force at the spin frequency (the unbalance me Omega^2: F =
    [cos, sin] of the encoder angle), through the closed loop ``ctrl``."""
    M = closed_loop(pl, ctrl)
    nM = M.shape[0]
    E = np.vstack([pl.E, np.zeros((nM - pl.E.shape[0], 2))])
    C = np.hstack([pl.C, np.zeros((2, nM - pl.C.shape[1]))])
    z = np.exp(1j * pl.rpm * math.pi / 30 * pl.ts)
    X, Y = C @ np.linalg.solve(z * np.eye(nM) - M, E @ np.array([1.0, -1j]))
    return float(math.sqrt(max(0.0, (abs(X) ** 2 + abs(Y) ** 2 + abs(X * X + Y * Y)) / 2)))
