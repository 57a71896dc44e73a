"""Piezo-actuated injector valves: hysteresis, local PD loop, differential pairing.

Pure numpy (no ROS). Thesis references: §2.1.2 (injection system, initial gap
45 µm), §2.2.4 (P-841.3B stack, Table 2.2), §2.2.4.2 and Fig. 2.9 (≈15 %
hysteresis, local discrete PD with KP = 18.2 V/V, KD = -0.187 V·s/V), §2.3
(dSPACE DS1104 programmed from Matlab/Simulink), J4 (Ts = 0.2 ms).

Model, per stack
----------------
* **Hysteresis: Prandtl–Ishlinskii (PI).** Extension = a0·v + c·Σ ŵ_i (z_i − r_i)
  where z_i are *play operators* z_i ← max(v − r_i, min(v + r_i, z_i)) with
  thresholds 0 < r_i ≤ r_max. Chosen over Bouc–Wen because (1) it is exactly
  rate-independent and exact for *discontinuous* inputs: a 1 V stair or a
  DAC step is one play update, no ODE to sub-step (Bouc–Wen is an ODE in the
  input and needs sub-stepping across jumps); (2) it is piecewise linear with
  bounded state, so the output can never leave [0, travel] or become
  non-finite; (3) it calibrates in closed form: the loop width is linear in
  c and independent of a0, so the two conditions "45 µm at 10 V" and
  "15 % of travel between branches" fix (a0, c) directly; (4) its local slope
  is known analytically (a0 just after a reversal, up to a0 + c·Σŵ on a
  branch), which is what the PD stability analysis needs. The initial history
  is "descended to 0 V" (z_i = r_i), so the major 0↔10 V loop closes at both
  ends (extension 0 at 0 V, full travel at 10 V) like Fig. 2.9.
* **Saturation:** applied voltage clamped to [0, 10] V (amplifier input range,
  Table 2.2 "maximum voltage 10 V"); extension then stays in [0, travel].
* **Stack dynamics:** neglected by default, as in the thesis model (§3.2,
  "the dynamics of the piezoactuator are neglected"): the 10 kHz ±10 %
  resonance is four times the 2.5 kHz Nyquist frequency of the 5 kHz loop.
  The stack is modelled as responding within one sample: the DAC writes v_k
  at sample k, the strain-gauge channel (ADCH5–8, §2.3) reads the resulting
  extension at k+1 (one-sample transport delay). ``stack.dynamics:
  second_order`` adds an exactly discretised 10 kHz resonance (damping
  assumed) between the hysteresis output and the extension.
* **Sensor:** extension scaled to volts, 10 V ↔ 45 µm (strain-gauge monitor).
* **Gap:** pin-to-orifice gap = gap0 − extension, gap0 = 45 µm (§2.1.2), so the
  injector closes at full stroke (10 V).

Local PD loop (discrete)
------------------------
Literal forms of the thesis gains are unstable: with the one-sample delay,
v_k = KP e_k + KD (e_k − e_{k−1})/Ts has closed-loop poles whose product is
g·|KD|/Ts = 935·g at Ts = 0.2 ms (and KP = 18.2 alone already gives a pole at
−18.2 g). The thesis calls them "discrete time gains" of a controller built in
Matlab/Simulink (§2.3); Simulink's Discrete PID block always filters the
derivative: C(z) = KP + KD·N/(1 + N·Ts/(z−1)) (parallel form, forward Euler).
With KD < 0 and N near KP/|KD| = 97.3 s⁻¹ this "PD" is a first-order *lag*:
C(s) = ((KP + N·KD)s + KP·N)/(s + N), DC gain KP = 18.2 (hysteresis divided by
1 + KP ≈ 19) and almost no gain at high frequency. We take N = KP/|KD| (the
thesis does not give N): then C(z) = KP·N·Ts/(z − 1 + N·Ts) exactly, and with
a static stack of local slope g the closed loop is
    [y, x]_{k+1} = A(g) [y, x]_k,
    A = [[−g(KP + N·KD), −g·N], [−Ts·N·KD, 1 − Ts·N]],
det A = g·Ts·N·KP. At the thesis' Ts = 0.2 ms (5 kHz, J4) this is 0.354·g:
stable for every slope g < 2.82 (the PI branches have 0.60 ≤ g ≤ 1.15):
max |pole| = 0.65 (g = 0.60, real poles 0.33, 0.65), 0.595 (g = 1, damping
0.65, 480 Hz), 0.64 (g = 1.15, damping 0.54). The same form is stable only for
Ts < |KD|/(g·KP²) ≈ 0.49 ms at g = 1.15, so the thesis gains "work" at its
5 kHz rate. (Simulink's default N = 100 s⁻¹ is also stable at 0.2 ms, but only
for g < 1.157: |pole| 0.93 at g = 1 (damping 0.11), 0.997 at g = 1.15
(damping 0.005); set ``pd.derivative_filter: 100`` to see.)
The reference is fed forward (v = r + C(z)e, thesis silent) so that the static
gain is exactly 1 and 10 V still closes the injector; without it the loop
settles at KP/(1+KP) = 95 % of the reference.

Differential pairing (order everywhere: bottom, top, left, right)
-----------------------------------------------------------------
A piezo extension *closes* its gap, so "opening" an injector means a *lower*
voltage on its stack. ``agb_msgs/ValveCommand`` (the thesis' convention, J3/J4):
ux is added to the bottom stack and subtracted from the top one, so for ux > 0
the bottom closes while the top opens and the film pushes the journal toward +X
(down; B*xx > 0 as J3 prints it); likewise uy > 0 closes the left (+Y side)
injector, opens the right one and pushes toward +Y:
    command = clip([bias + ux, bias − ux, bias + uy, bias − uy], 0, 10) V.
The bearing model's Cd(u) sees an effective voltage per injector
    u_eff = 10 V × extension / travel  (0 V fully open … 10 V closed),
i.e. the voltage that would produce the actual extension on a hysteresis-free
linear stack; Cd falls linearly to 0 at u_eff = 10 V.

Compiled path (issue 10): with numba importable (``agb_common.jit``; ``AGB_NUMBA=0``
disables it) :class:`FourValves` with static stacks runs one command (pairing, local
PD, hysteresis, the published state) as one compiled call instead of about forty
numpy operations; the same arithmetic per stack, the play operators' weighted sum
in index order (the numpy path's BLAS product may group it otherwise): equal to the
numpy path to 1e-12 (``tests/agb_plant_sim/test_piezo_valve.py``). The numpy path is the fallback.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from agb_common import jit

if TYPE_CHECKING:
    from agb_common.params import Params

__all__ = [
    "INJECTORS", "ValveParams", "PIHysteresis", "DiscretePD", "PiezoStacks",
    "FourValves", "IdealValves", "ValveStateData", "build_valves", "staircase_levels", "staircase_response",
    "hysteresis_width", "literal_pd_matrix",
]

#: injector order used everywhere (theta = 0, 180, 90, 270 deg from X)
INJECTORS = ("bottom", "top", "left", "right")


# --------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------
@dataclass
class ValveParams:
    """All valve parameters (see ``config/valve.yaml`` for provenance)."""
    travel: float = 45e-6            # m at u_max
    u_max: float = 10.0              # V
    gap0: float = 45e-6              # m, initial pin-to-orifice gap
    width_fraction: float = 0.15     # major-loop width / travel
    n_operators: int = 10
    max_threshold: float = 2.5       # V
    threshold_decay: float = 0.0     # 1/V, weight shape exp(-decay*r); 0 = uniform
    dynamics: str = "static"         # or "second_order"
    resonance_hz: float = 10e3
    damping_ratio: float = 0.1
    sensor_full_scale: float = 10.0  # V for `travel`
    pd_enabled: bool = True
    kp: float = 18.2                 # V/V
    kd: float = -0.187               # V s/V
    derivative_filter: float = 18.2 / 0.187   # N [1/s]
    reference_feedforward: bool = True
    sample_time: float = 2e-4        # s, local loop period
    bias: float = 5.0                # V
    settle_steps: int = 250          # steps run at the bias on reset

    @classmethod
    def from_params(cls, p: Params) -> ValveParams:
        """Build from an :class:`agb_common.params.Params` of ``valve.yaml``."""
        travel = p.float("piezo.travel", positive=True)
        u_max = p.float("piezo.u_max", positive=True)
        v = cls(
            travel=travel, u_max=u_max,
            gap0=p.float("piezo.gap0", positive=True),
            width_fraction=p.float("hysteresis.width_fraction", lo=0.0, hi=0.5),
            n_operators=p.int("hysteresis.n_operators", lo=1, hi=1000),
            max_threshold=p.float("hysteresis.max_threshold", positive=True, hi=u_max / 2),
            threshold_decay=p.float("hysteresis.threshold_decay", nonnegative=True),
            dynamics=p.str("stack.dynamics", choices=("static", "second_order")),
            resonance_hz=p.float("stack.resonance_hz", positive=True),
            damping_ratio=p.float("stack.damping_ratio", positive=True),
            sensor_full_scale=p.float("sensor.full_scale", positive=True),
            pd_enabled=p.bool("pd.enabled"),
            kp=p.float("pd.kp"),
            kd=p.float("pd.kd"),
            derivative_filter=p.float("pd.derivative_filter", positive=True),
            reference_feedforward=p.bool("pd.reference_feedforward"),
            sample_time=p.float("pd.sample_time", positive=True),
            bias=p.float("pairing.bias", lo=0.0, hi=u_max),
            settle_steps=p.int("pd.settle_steps", lo=0, hi=100000),
        )
        p.str("hysteresis.model", choices=("prandtl_ishlinskii",))
        order = tuple(p.get_any("pairing.order"))
        if order != INJECTORS:
            from agb_common.params import ParamError
            raise ParamError(p.source, "pairing.order",
                             f"must be {list(INJECTORS)} (fixed by agb_msgs/ValveState), got {list(order)}")
        return v


# --------------------------------------------------------------------------
# hysteresis
# --------------------------------------------------------------------------
class PIHysteresis:
    """Prandtl–Ishlinskii hysteresis of ``n`` independent stacks (vectorised).

    ``step(v)`` takes applied voltages (shape (n,), clamped to [0, u_max]) and
    returns the quasi-static extensions [m]. Calibrated in closed form so the
    major 0↔u_max loop spans 0 … travel with maximum branch separation
    ``width_fraction · travel``.
    """

    def __init__(self, prm: ValveParams, n: int = 1):
        self.prm = prm
        self.n = n
        m = prm.n_operators
        self.r = prm.max_threshold * np.arange(1, m + 1) / m         # V
        shape = np.exp(-prm.threshold_decay * self.r)
        self.w_hat = shape / shape.sum()
        U = prm.u_max
        # major loop per operator (history "descended to 0"): z_up = max(u-r, r),
        # z_down = min(u+r, U-r); width of the loop at u is sum w (z_down - z_up)
        u = np.linspace(0.0, U, 2001)
        zu = np.maximum(u[:, None] - self.r, self.r)
        zd = np.minimum(u[:, None] + self.r, U - self.r)
        wmax = float(((zd - zu) @ self.w_hat).max())                   # V of play output
        span = float(self.w_hat @ (U - 2 * self.r))                    # play span 0 -> U
        self.c = prm.width_fraction * prm.travel / wmax if wmax > 0 else 0.0   # m/V
        self.a0 = (prm.travel - self.c * span) / U                       # m/V
        if self.a0 <= 0:
            raise ValueError("hysteresis calibration gives a non-monotone stack "
                             f"(a0 = {self.a0:g} m/V): width_fraction too large for "
                             "this threshold distribution")
        self.reset()

    # local slopes in sensor volts per applied volt (for the loop analysis)
    @property
    def slope_range(self) -> tuple[float, float]:
        """(slope just after a reversal, steepest branch slope), both in
        metres per volt divided by travel/u_max (i.e. dimensionless V/V)."""
        unit = self.prm.travel / self.prm.u_max
        return self.a0 / unit, (self.a0 + self.c * float(self.w_hat.sum())) / unit

    def reset(self, v0: float = 0.0) -> None:
        """Forget the history: as if every stack had been driven down to 0 V,
        then (if v0 > 0) up to ``v0``."""
        self.z = np.broadcast_to(self.r, (self.n, self.r.size)).copy()
        if v0:
            self.step(np.full(self.n, float(v0)))

    def step(self, v: ArrayLike) -> np.ndarray:
        vc = np.clip(np.asarray(v, dtype=float).reshape(self.n), 0.0, self.prm.u_max)
        vv = vc[:, None]
        self.z = np.maximum(vv - self.r, np.minimum(vv + self.r, self.z))
        ext = self.a0 * vc + self.c * ((self.z - self.r) @ self.w_hat)
        out: np.ndarray = np.clip(ext, 0.0, self.prm.travel)
        return out


# --------------------------------------------------------------------------
# local loop
# --------------------------------------------------------------------------
class DiscretePD:
    """Discrete PD with first-order filtered derivative (Simulink Discrete PID
    block, parallel form, forward-Euler filter), vectorised over ``n`` loops::

        uD_k = N (KD e_k - x_k),   x_{k+1} = x_k + Ts uD_k,
        v_k  = [r_k] + KP e_k + uD_k          (reference fed forward if enabled)
    """

    def __init__(self, kp: float, kd: float, n_filter: float, ts: float, n: int = 1,
                 feedforward: bool = True):
        self.kp, self.kd, self.N, self.ts = float(kp), float(kd), float(n_filter), float(ts)
        self.n, self.feedforward = n, feedforward
        self.x = np.zeros(n)

    def reset(self, e0: float = 0.0) -> None:
        # steady filter state for a constant error e0 (derivative output 0)
        self.x = np.full(self.n, self.kd * float(e0))

    def step(self, ref: np.ndarray, meas: np.ndarray) -> np.ndarray:
        e = ref - meas
        ud = self.N * (self.kd * e - self.x)
        self.x = self.x + self.ts * ud
        out: np.ndarray = (ref if self.feedforward else 0.0) + self.kp * e + ud
        return out

    def closed_loop_matrix(self, g: float) -> np.ndarray:
        """Map [y, x]_k -> [y, x]_{k+1} for a static stack of slope ``g``
        (sensor V per applied V) behind a one-sample delay, r = 0."""
        kp, kd, N, ts = self.kp, self.kd, self.N, self.ts
        return np.array([[-g * (kp + N * kd), -g * N],
                         [-ts * N * kd, 1.0 - ts * N]])

    def poles(self, g: float) -> np.ndarray:
        return np.linalg.eigvals(self.closed_loop_matrix(g))


def literal_pd_matrix(kp: float, kd: float, ts: float, g: float = 1.0) -> np.ndarray:
    """Companion matrix of the *literal* PD v_k = KP e_k + KD (e_k - e_{k-1})/Ts
    around the same delayed static stack: state [y_k, y_{k-1}]. Shown to be
    unstable (for the record and the tests)."""
    a = kd / ts
    # y_{k+1} = g v_k = -g (kp + a) y_k + g a y_{k-1}
    return np.array([[-g * (kp + a), g * a], [1.0, 0.0]])


# --------------------------------------------------------------------------
# stacks = hysteresis + (optional) dynamics + sensor + local loop
# --------------------------------------------------------------------------
class PiezoStacks:
    """``n`` piezo stacks with their local loops, stepped at ``sample_time``.

    ``step(ref)`` takes the voltage commands (references, V, already clamped),
    measures the current extension, runs the local loop (or passes the
    reference straight through when ``pd_enabled`` is false), applies the
    clamped voltage for one sample and returns the extension at the end of it.
    """

    def __init__(self, prm: ValveParams, n: int = 4):
        self.prm, self.n = prm, n
        self.hyst = PIHysteresis(prm, n)
        self.pd = DiscretePD(prm.kp, prm.kd, prm.derivative_filter, prm.sample_time, n,
                             prm.reference_feedforward)
        self.sensor_gain = prm.sensor_full_scale / prm.travel          # V/m
        if prm.dynamics == "second_order":
            from agb_common.discretize import zoh
            wn = 2 * math.pi * prm.resonance_hz
            z = prm.damping_ratio
            Ad, Bd = zoh([[0.0, 1.0], [-wn * wn, -2 * z * wn]], [0.0, wn * wn], prm.sample_time)
            self._Ad, self._Bd = Ad, Bd[:, 0]
        self.reset()

    def reset(self, v0: float | None = None) -> None:
        v0 = self.prm.bias if v0 is None else float(v0)
        self.hyst.reset()
        self.pd.reset()
        self.extension = np.zeros(self.n)
        self.velocity = np.zeros(self.n)
        self.voltage = np.zeros(self.n)
        ref = np.full(self.n, v0)
        for _ in range(self.prm.settle_steps):
            self.step(ref)

    def measure(self) -> np.ndarray:
        """Strain-gauge reading [V] (10 V ↔ travel)."""
        return self.sensor_gain * self.extension

    def step(self, ref: ArrayLike) -> np.ndarray:
        ref = np.asarray(ref, dtype=float)
        if self.prm.pd_enabled:
            v = self.pd.step(ref, self.measure())
        else:
            v = ref
        v = np.clip(v, 0.0, self.prm.u_max)
        target = self.hyst.step(v)
        if self.prm.dynamics == "second_order":
            s = np.stack([self.extension, self.velocity])               # (2, n)
            s = self._Ad @ s + np.outer(self._Bd, target)
            self.extension = np.clip(s[0], -self.prm.travel, 2 * self.prm.travel)
            self.velocity = s[1]
        else:
            self.extension = target
        self.voltage = v
        return self.extension


# --------------------------------------------------------------------------
# the four injector valves
# --------------------------------------------------------------------------
@dataclass
class ValveStateData:
    """State after one command, order bottom, top, left, right."""
    position: np.ndarray          # extension [m]
    gap: np.ndarray               # pin gap [m]
    voltage: np.ndarray           # applied after the local loop [V]
    command: np.ndarray           # bias ± u, clamped [V]
    saturated: np.ndarray         # command clamped this step (bool)
    u_eff: np.ndarray             # 10 V × extension/travel, what Cd(u) sees [V]
    pd_state: np.ndarray          # derivative-filter state of the local PD [V] (0 without a loop)
    rejected_commands: int = 0
    rejected: bool = False        # this command was rejected (non-finite)
    ux: float = 0.0               # command actually used (after holding)
    uy: float = 0.0


def state_bytes(st: ValveStateData) -> tuple[bytes, bytes, bool, float, float]:
    """A valve state as the bytes of agb_msgs/ValveState's arrays: (position, gap,
    voltage, command, u_eff, pd_state as 24 float64 little-endian, saturated as 4
    bytes), with rejected and the (ux, uy) used."""
    arrays = b"".join(np.asarray(a, dtype="<f8").reshape(4).tobytes()
                      for a in (st.position, st.gap, st.voltage, st.command, st.u_eff, st.pd_state))
    return arrays, np.asarray(st.saturated, dtype=bool).reshape(4).tobytes(), st.rejected, st.ux, st.uy


def _four_valves_kernel_py(pv: np.ndarray, r: np.ndarray, wh: np.ndarray, z: np.ndarray, xpd: np.ndarray,
                           ext: np.ndarray, volt: np.ndarray, ux: float, uy: float, spc: int,
                           out: np.ndarray, sat: np.ndarray) -> bool:
    """One command of :class:`FourValves` (static stacks), compiled by numba: the
    arithmetic of ``commands``, ``PiezoStacks.step`` (``DiscretePD.step``,
    ``PIHysteresis.step``) and ``FourValves.state``, per stack. ``pv``: bias, u_max,
    kp, kd, N, Ts, feedforward, pd_enabled, sensor gain, a0, c, travel, gap0. State
    (z, xpd, ext, volt) in place; ``out`` rows: position, gap, voltage, command, u_eff,
    pd_state; ``sat`` the saturation flags. Returns False (outputs not written) if the
    extension or voltage is not finite (the caller resets, as ``state`` does)."""
    bias = pv[0]
    umax = pv[1]
    kp = pv[2]
    kd = pv[3]
    nf = pv[4]
    ts = pv[5]
    ff = pv[6] != 0.0
    pd_on = pv[7] != 0.0
    gain = pv[8]
    a0 = pv[9]
    c = pv[10]
    travel = pv[11]
    gap0 = pv[12]
    m = r.shape[0]
    for j in range(4):
        if j == 0:
            raw = bias + ux
        elif j == 1:
            raw = bias - ux
        elif j == 2:
            raw = bias + uy
        else:
            raw = bias - uy
        sat[j] = raw < 0.0 or raw > umax
        out[3, j] = min(max(raw, 0.0), umax)
    for _ in range(spc):
        for j in range(4):
            ref = out[3, j]
            if pd_on:
                e = ref - gain * ext[j]
                ud = nf * (kd * e - xpd[j])
                xpd[j] = xpd[j] + ts * ud
                v = (ref if ff else 0.0) + kp * e + ud
            else:
                v = ref
            v = min(max(v, 0.0), umax)
            vc = min(max(v, 0.0), umax)
            acc = 0.0
            for q in range(m):
                zq = max(vc - r[q], min(vc + r[q], z[j, q]))
                z[j, q] = zq
                acc += (zq - r[q]) * wh[q]
            ext[j] = min(max(a0 * vc + c * acc, 0.0), travel)
            volt[j] = v
    for j in range(4):
        if not (math.isfinite(ext[j]) and math.isfinite(volt[j])):
            return False
    for j in range(4):
        pos = min(max(ext[j], 0.0), travel)
        out[0, j] = pos
        out[1, j] = min(max(gap0 - pos, 0.0), gap0)
        out[2, j] = volt[j]
        out[4, j] = umax * pos / travel
        out[5, j] = xpd[j]
    return True


class _ValveBank:
    """Command handling shared by the valve models: ``step(ux, uy)``.

    Non-finite ux or uy rejects the whole command (counted; the last valid
    (ux, uy) is held, initially (0, 0), i.e. all stacks at the bias). Finite
    commands whose per-stack value bias ± u leaves [0, u_max] are clamped and
    flagged.
    """

    steps_per_command = 1
    _apply: Callable[[np.ndarray], None]          # defined by each valve model
    state: Callable[..., ValveStateData]

    def __init__(self, prm: ValveParams | None):
        self.prm = prm or ValveParams()
        self.rejected_commands = 0
        self._held = (0.0, 0.0)

    def commands(self, ux: float, uy: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-stack voltage commands (clamped) and saturation flags."""
        b = self.prm.bias
        with np.errstate(over="ignore", invalid="ignore"):
            raw = np.array([b + ux, b - ux, b + uy, b - uy], dtype=float)
        sat = (raw < 0.0) | (raw > self.prm.u_max)
        return np.clip(raw, 0.0, self.prm.u_max), sat

    def _accept(self, ux: float, uy: float) -> tuple[float, float, bool]:
        try:
            ux_f, uy_f = float(ux), float(uy)
        except (TypeError, ValueError):
            ux_f = uy_f = math.nan
        rejected = not (math.isfinite(ux_f) and math.isfinite(uy_f))
        if rejected:
            self.rejected_commands += 1
            ux_f, uy_f = self._held
        else:
            self._held = (ux_f, uy_f)
        return ux_f, uy_f, rejected

    def step_bytes(self, ux: float, uy: float) -> tuple[bytes, bytes, bool, float, float]:
        """:meth:`step` as bytes for the valve node's message: (position, gap, voltage,
        command, u_eff, pd_state as 24 float64 little-endian, saturated as 4 bytes,
        rejected, ux, uy used): the arrays of agb_msgs/ValveState in its order."""
        return state_bytes(self.step(ux, uy))

    def step(self, ux: float, uy: float) -> ValveStateData:
        ux_f, uy_f, rejected = self._accept(ux, uy)
        cmd, sat = self.commands(ux_f, uy_f)
        self._apply(cmd)
        return self.state(cmd, sat, rejected, ux_f, uy_f)


class FourValves(_ValveBank):
    """The four piezo injectors, vectorised: ``step(ux, uy) -> ValveStateData``.

    Each call integrates the command over ``steps_per_command`` local samples
    (default 1 × 0.2 ms: the valve runs at the controller rate).
    """

    def __init__(self, prm: ValveParams | None = None, steps_per_command: int = 1,
                 compiled: bool | None = None):
        super().__init__(prm)
        if steps_per_command < 1:
            raise ValueError("steps_per_command must be >= 1")
        self.steps_per_command = int(steps_per_command)
        self.stacks = PiezoStacks(self.prm, 4)
        # the compiled command (static stacks only; ``compiled``: None auto, True/False force)
        kernel = None
        if self.prm.dynamics == "static":
            kernel = jit.compiled(_four_valves_kernel_py, "four_valves", required=compiled)
        elif compiled:
            raise ValueError("the compiled valve kernel models static stacks only (stack.dynamics: static)")
        self._kernel = kernel
        #: True when commands run the compiled kernel (numba), False on the numpy path
        self.compiled = kernel is not None
        if kernel is not None:
            h, q = self.stacks.hyst, self.prm
            self._pv = np.array([q.bias, q.u_max, q.kp, q.kd, q.derivative_filter, q.sample_time,
                                 float(q.reference_feedforward), float(q.pd_enabled), self.stacks.sensor_gain,
                                 h.a0, h.c, q.travel, q.gap0])
            self._out, self._sat = np.empty((6, 4)), np.empty(4, dtype=bool)    # step_bytes' buffers
            # compile (or load from the cache) now, not in the first command of a run: one
            # command on copies of the state (the stacks are left as they are)
            st = self.stacks
            kernel(self._pv, st.hyst.r, st.hyst.w_hat, st.hyst.z.copy(), st.pd.x.copy(), st.extension.copy(),
                   st.voltage.copy(), 0.0, 0.0, self.steps_per_command, self._out, self._sat)

    def _compiled_command(self, ux: float, uy: float, out: np.ndarray,
                          sat: np.ndarray) -> tuple[float, float, bool, ValveStateData | None]:
        """One command through the compiled kernel into ``out`` (6, 4) and ``sat`` (4,):
        (ux, uy used, rejected, the state if the kernel had to reset the stacks else None)."""
        ux_f, uy_f, rejected = self._accept(ux, uy)
        st, kernel = self.stacks, self._kernel
        assert kernel is not None                       # step / step_bytes call it compiled only
        if kernel(self._pv, st.hyst.r, st.hyst.w_hat, st.hyst.z, st.pd.x, st.extension, st.voltage,
                  ux_f, uy_f, self.steps_per_command, out, sat):
            return ux_f, uy_f, rejected, None
        cmd, sat2 = self.commands(ux_f, uy_f)
        return ux_f, uy_f, rejected, self.state(cmd, sat2, rejected, ux_f, uy_f)      # resets the stacks

    def step(self, ux: float, uy: float) -> ValveStateData:
        if self._kernel is None:
            return super().step(ux, uy)
        out, sat = np.empty((6, 4)), np.empty(4, dtype=bool)     # the state keeps them: new ones
        ux_f, uy_f, rejected, reset = self._compiled_command(ux, uy, out, sat)
        if reset is not None:
            return reset
        return ValveStateData(position=out[0], gap=out[1], voltage=out[2], command=out[3], saturated=sat,
                              u_eff=out[4], pd_state=out[5], rejected_commands=self.rejected_commands,
                              rejected=rejected, ux=ux_f, uy=uy_f)

    def step_bytes(self, ux: float, uy: float) -> tuple[bytes, bytes, bool, float, float]:
        """:meth:`_ValveBank.step_bytes` straight from the compiled kernel's buffers
        (no state object per command; the same numbers as :meth:`step`)."""
        if self._kernel is None:
            return super().step_bytes(ux, uy)
        ux_f, uy_f, rejected, reset = self._compiled_command(ux, uy, self._out, self._sat)
        if reset is not None:
            return state_bytes(reset)
        return self._out.tobytes(), self._sat.tobytes(), rejected, ux_f, uy_f

    @classmethod
    def from_params(cls, p: Params, steps_per_command: int | None = None) -> FourValves:
        spc = p.int("node.steps_per_command", lo=1, hi=1000) if steps_per_command is None \
            else steps_per_command
        return cls(ValveParams.from_params(p), spc)

    def reset(self) -> None:
        self.stacks.reset()
        self._held = (0.0, 0.0)

    def _apply(self, cmd: np.ndarray) -> None:
        for _ in range(self.steps_per_command):
            self.stacks.step(cmd)

    def state(self, cmd: np.ndarray | None = None, sat: np.ndarray | None = None, rejected: bool = False,
              ux: float | None = None, uy: float | None = None) -> ValveStateData:
        if cmd is None:
            ux, uy = self._held
            cmd, sat = self.commands(ux, uy)
        assert sat is not None and ux is not None and uy is not None   # given with cmd
        ext = self.stacks.extension
        if not np.all(np.isfinite(ext)) or not np.all(np.isfinite(self.stacks.voltage)):
            # cannot happen with finite parameters; never publish non-finite numbers
            self.stacks.reset()
            ext = self.stacks.extension
        pos = np.clip(ext, 0.0, self.prm.travel)
        return ValveStateData(
            position=pos.copy(),
            gap=np.clip(self.prm.gap0 - pos, 0.0, self.prm.gap0),
            voltage=self.stacks.voltage.copy(),
            command=cmd.copy(),
            saturated=sat.copy(),
            u_eff=self.prm.u_max * pos / self.prm.travel,
            pd_state=self.stacks.pd.x.copy(),
            rejected_commands=self.rejected_commands,
            rejected=rejected, ux=float(ux), uy=float(uy))


class IdealValves(_ValveBank):
    """Valves without hysteresis or dynamics: each injector's effective voltage
    is its (clamped) command, u_eff = clip(bias ± u, 0, u_max), the stack
    extension travel × u_eff / u_max. For plants modelled without the piezo
    stage (``fe_linear.valves: false``, ``equivalent_2dof``)."""

    def __init__(self, prm: ValveParams | None = None):
        super().__init__(prm)
        self._cmd = self.commands(0.0, 0.0)[0]

    def reset(self) -> None:
        self._held = (0.0, 0.0)
        self._cmd = self.commands(0.0, 0.0)[0]

    def _apply(self, cmd: np.ndarray) -> None:
        self._cmd = cmd

    def state(self, cmd: np.ndarray | None = None, sat: np.ndarray | None = None, rejected: bool = False,
              ux: float | None = None, uy: float | None = None) -> ValveStateData:
        if cmd is None:
            ux, uy = self._held
            cmd, sat = self.commands(ux, uy)
        assert sat is not None and ux is not None and uy is not None   # given with cmd
        pos = self.prm.travel * cmd / self.prm.u_max
        return ValveStateData(
            position=pos, gap=np.clip(self.prm.gap0 - pos, 0.0, self.prm.gap0),
            voltage=cmd.copy(), command=cmd.copy(), saturated=sat.copy(), u_eff=cmd.copy(),
            pd_state=np.zeros(4), rejected_commands=self.rejected_commands,
            rejected=rejected, ux=float(ux), uy=float(uy))


def build_valves(p: Params, steps_per_command: int | None = None) -> FourValves | IdealValves:
    """The valve model named by ``kind`` in ``valve.yaml`` (:class:`agb_common.params.Params`):
    ``piezo`` (:class:`FourValves`) or ``ideal`` (:class:`IdealValves`)."""
    if p.str("kind", choices=("piezo", "ideal")) == "ideal":
        return IdealValves(ValveParams.from_params(p))
    return FourValves.from_params(p, steps_per_command)


# --------------------------------------------------------------------------
# Fig. 2.9 staircase
# --------------------------------------------------------------------------
def staircase_levels(u_max: float = 10.0, step_v: float = 1.0) -> np.ndarray:
    """0, step, ..., u_max, ..., step, 0 (up then down, as in Fig. 2.9)."""
    up = np.arange(0.0, u_max + 1e-9, step_v)
    if up[-1] < u_max - 1e-9:
        up = np.append(up, u_max)
    return np.concatenate([up, up[-2::-1]])


def staircase_response(prm: ValveParams, closed_loop: bool, step_v: float = 1.0,
                       dwell: float = 0.05) -> dict[str, np.ndarray]:
    """Drive one stack with the staircase, each level held ``dwell`` seconds.

    Returns time series (t, ref, voltage, position) and the settled position
    at the end of each level (``levels``, ``settled``, both up then down).
    """
    p = ValveParams(**{**prm.__dict__, "pd_enabled": closed_loop, "settle_steps": 0})
    st = PiezoStacks(p, 1)
    st.reset(0.0)
    levels = staircase_levels(p.u_max, step_v)
    nd = max(1, int(round(dwell / p.sample_time)))
    ref = np.repeat(levels, nd)
    pos = np.empty(ref.size)
    volt = np.empty(ref.size)
    for k, r in enumerate(ref):
        pos[k] = st.step(np.array([r]))[0]
        volt[k] = st.voltage[0]
    settled = pos[nd - 1::nd]
    return {"t": np.arange(ref.size) * p.sample_time, "ref": ref, "voltage": volt,
            "position": pos, "levels": levels, "settled": settled}


def hysteresis_width(levels: np.ndarray, settled: np.ndarray, travel: float) -> float:
    """Largest |descending − ascending| settled position at the same level,
    as a fraction of ``travel``."""
    m = (levels.size + 1) // 2
    up, down = settled[:m], settled[m - 1:][::-1]
    return float(np.max(np.abs(down - up)) / travel)
