"""Linear design model of the rig for model-based control (J4 eqs. 8-19, 21-22).

Pure numpy/scipy (no rclpy). The operating point is the simulated plant's:
the FE rotor (``rotor.yaml`` with ``plant.yaml`` ``fe_linear.rotor_overrides``)
on the MRE gas bearing (``bearing.yaml`` with ``fe_linear.bearing_overrides``,
i.e. J4's injection 4 bar and u0 = 5 V bias on all four piezos), linearised
about the static equilibrium under the rotor's weight share, synchronous
whirl, exactly as :class:`agb_plant_sim.fe_plant.FELinearPlant` builds it:
the same bearing-table call (same speed grid, load and whirl ratio, hence
the same cache file and the same numbers).

Full model (144 states, z = [q, q̇]; 148 when the gas bearing's housing is on its
flexible support, rotor/bearing_support.py: the film and B* act journal-housing)::

    ż = A z + B u,  y = C z,   A = [[0, I], [-M⁻¹K, -M⁻¹(D + ΩG)]],
    B = [0; M⁻¹ B*],  C = disc (sensor node) X, Y,

with B* the MRE bearing's 2x2 dF/du of the differential pairs (table field
``B`` [N/V], equal to ``B_injector @ pairing``: ux = +bottom/-top, uy =
+left/-right). The piezo valves are NOT in the design model (J4 designs on
the rotor-bearing model; the simulated plant keeps them, so the valves are
part of the model error the design must tolerate).

Pseudo-modal reduction (J4 sec. 3.1: "only the first 8 eigenvalues are
kept"), done here as modal truncation of the first-order system:

1. eigen-decompose A; keep the n_modes complex pairs of smallest |λ|
   (4 pairs = 8 eigenvalues: the backward/forward rigid-body modes on the gas
   bearing and the next backward/forward pair);
2. real block form: for λ = σ + iω with right eigenvector v = vr + i vi,
   A [vr, -vi] = [vr, -vi] [[σ, -ω], [ω, σ]]; the left projector is the
   matching rows of the inverse of the full real modal matrix (all 144
   modes), so the truncation is exact: the reduced eigenvalues ARE the full
   model's first 8, and the dropped modes' contribution is lost (which
   includes their static flexibility: the DC gain of the truncated model is
   not the full one; :func:`reduction_check` reports by how much);
3. per mode, the 2 real coordinates are replaced by (η_j, η̇_j) with η_j the
   mode's contribution to the disc displacement along its orbit's major axis
   (the leading left singular vector of the mode's 2x2 output block) and η̇_j
   its time derivative; this makes each block the companion form
   [[0, 1], [-|λ|², 2σ]] of a second-order modal oscillator;
4. order the states like the full model's [q, q̇]: x_r = [η1..η4, η̇1..η̇4],
   modes by increasing |λ|. This is the reading of J4 eq. 28 used here:
   R1's first two entries (3900, 2500) weigh the displacements of the first
   two modes, the "first two critical speeds" J4 wants damped.

The reduced model is discretised with the zero-order hold at Ts (J4 eqs.
21-22: F, G, C).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agb_common.discretize import zoh
from agb_common.params import Params, load

__all__ = ["DesignModel", "full_model", "reduce_modal", "zoh", "design_model",
           "reduction_check", "modal_frequencies", "FullModel", "operating_point"]


@dataclass
class FullModel:
    """Full 144-state model at one speed (continuous time)."""
    rpm: float
    A: np.ndarray
    B: np.ndarray          # [0; M⁻¹ B*], inputs ux, uy [V]
    C: np.ndarray          # disc X, Y [m]
    K: np.ndarray          # gas-film stiffness [N/m]
    D: np.ndarray          # gas-film damping [N s/m]
    Bstar: np.ndarray      # dF/du [N/V]
    E: np.ndarray = field(default=None)   # [0; M⁻¹] on the disc force Fx, Fy [N]


@dataclass
class DesignModel:
    """The reduced, discretised design model and where it comes from."""
    rpm: float
    ts: float
    full: FullModel
    Ar: np.ndarray         # reduced continuous (8x8)
    Br: np.ndarray
    Cr: np.ndarray
    T: np.ndarray          # full state ≈ T x_r        (144x8)
    W: np.ndarray          # x_r = W z (left projector) (8x144)
    lam: np.ndarray        # kept eigenvalues (one per pair, Im > 0), increasing |λ|
    F: np.ndarray          # ZOH discretisation (J4 eq. 21)
    G: np.ndarray
    digest: str            # of every parameter behind the model


class _Context:
    """Rotor model and bearing table of the simulated plant (built once)."""

    def __init__(self, plant_params: Params):
        from agb_plant_sim.fe_plant import linearised_rig

        rig = linearised_rig(plant_params)
        bp = rig.bearing_params
        self.model, self.speeds_rpm, self.table = rig.model, rig.speeds_rpm, rig.table
        self.digest = "|".join([rig.rotor_params.digest(), bp.digest(),
                                plant_params.section("fe_linear").digest(), self.table.key])
        self.supply_pressure = bp.float("injection.supply_pressure")
        self.bias = bp.float("actuation.bias_voltage")

    def coefficients(self, rpm: float):
        """(K, D, B*) at ``rpm``: the table's values, linear in speed between
        grid points (as the plant blends them)."""
        s = self.speeds_rpm
        if not (s[0] <= rpm <= s[-1]):
            raise ValueError(f"design speed {rpm} rpm outside the plant's grid {s[0]:g}-{s[-1]:g} rpm")
        out = []
        for f in ("K", "D", "B"):
            a = self.table.data[f][0, 0, 0].reshape(len(s), 4)
            out.append(np.array([np.interp(rpm, s, a[:, j]) for j in range(4)]).reshape(2, 2))
        return tuple(out)


_CONTEXTS: dict[str, _Context] = {}


def _context(plant_params: Params | None) -> _Context:
    from agb_plant_sim.calibration import calibration_digest
    p = plant_params if plant_params is not None else load("agb_plant_sim:plant")
    key = p.digest() + calibration_digest()      # rotor/bearing values come with the calibration
    if key not in _CONTEXTS:
        _CONTEXTS[key] = _Context(p)
    return _CONTEXTS[key]


def operating_point(plant_params: Params | None = None) -> dict:
    """Supply pressure [Pa] and bias voltage [V] of the simulated plant's bearing."""
    ctx = _context(plant_params)
    return {"supply_pressure_pa": ctx.supply_pressure, "bias_voltage": ctx.bias}


def full_model(rpm: float, plant_params: Params | None = None) -> FullModel:
    """The full 144-state continuous model at ``rpm`` (MRE K, D, B* there)."""
    ctx = _context(plant_params)
    K, D, Bs = ctx.coefficients(rpm)
    return model_with(ctx.model, rpm, K, D, Bs)


def model_with(m, rpm: float, K: np.ndarray, D: np.ndarray, Bs: np.ndarray) -> FullModel:
    """The continuous model of rotor model ``m`` at ``rpm`` with the film's K, D, B* given
    (:func:`full_model`'s, or perturbed ones); E maps a force at the disc/sensor node."""
    from agb_plant_sim.rotor.rig import state_space

    A, B, C = state_space(m, rpm * math.pi / 30, K, D, Bstar=Bs)
    n = m.ndof
    d = m.meta["sensor_node"]
    E = np.zeros((2 * n, 2))
    E[n:] = m.Minv[:, [4 * d, 4 * d + 1]]
    return FullModel(rpm, A, B, C, K, D, Bs, E)


def modal_frequencies(lam) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies ωn = |Im λ| [rad/s] and damping ratios ζ = -Re λ/|λ|
    (thesis eqs. 3.11-3.12) of continuous eigenvalues."""
    lam = np.asarray(lam, complex)
    return np.abs(lam.imag), -lam.real / np.abs(lam)


def _real_modal_basis(A: np.ndarray):
    """Eigenvalues (one per conjugate pair with Im > 0, and the real ones) sorted
    by |λ|, and the real modal matrix V (columns [vr, -vi] per pair, v per real
    eigenvalue) in the same order, with its inverse."""
    lam, V = np.linalg.eig(A)
    order = np.argsort(np.abs(lam), kind="stable")
    lam, V = lam[order], V[:, order]
    cols, kept, sizes = [], [], []
    used = np.zeros(len(lam), bool)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    for i, l in enumerate(lam):
        if used[i]:
            continue
        used[i] = True
        if abs(l.imag) <= tol:
            cols.append(V[:, i].real[:, None]); kept.append(complex(l.real, 0.0)); sizes.append(1)
            continue
        # find the conjugate
        cand = np.where(~used)[0]
        j = cand[np.argmin(np.abs(lam[cand] - np.conj(l)))]
        used[j] = True
        if l.imag < 0:
            l, v = np.conj(l), np.conj(V[:, i])
        else:
            v = V[:, i]
        # scale so the largest component is real: better-conditioned [vr, -vi]
        v = v / (v[np.argmax(np.abs(v))] / abs(v[np.argmax(np.abs(v))]))
        cols.append(np.column_stack([v.real, -v.imag])); kept.append(l); sizes.append(2)
    Vr = np.hstack(cols)
    return np.array(kept), sizes, Vr, np.linalg.inv(Vr)


def reduce_modal(A, B, C, n_modes: int = 4):
    """Modal truncation to the first ``n_modes`` complex pairs (module doc,
    steps 1-4). Returns (Ar, Br, Cr, T, W, lam) with x_r = W z, z ≈ T x_r."""
    lam, sizes, Vr, Vinv = _real_modal_basis(np.asarray(A, float))
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    pairs = [i for i, s in enumerate(sizes) if s == 2][:n_modes]
    if len(pairs) < n_modes:
        raise ValueError(f"only {len(pairs)} oscillating modes available, asked for {n_modes}")
    if any(sizes[i] == 1 for i in range(pairs[-1])):
        raise ValueError("a real (overdamped) eigenvalue lies among the first modes; "
                         "the displacement/velocity form needs oscillating modes")
    Ts_, Ws_ = [], []
    for i in pairs:
        a = starts[i]
        Tm, Wm = Vr[:, a:a + 2], Vinv[a:a + 2]          # z-part and projector of this mode
        l = lam[i]
        Am = np.array([[l.real, -l.imag], [l.imag, l.real]])   # A Tm = Tm Am
        Y = C @ Tm                                            # 2x2 output block
        d = np.linalg.svd(Y)[0][:, 0]                         # orbit's major axis at the disc
        c = d @ Y
        S = np.vstack([c, c @ Am])                            # ξ -> (η, η̇)
        Sinv = np.linalg.inv(S)
        Ts_.append(Tm @ Sinv)                                 # z = Tm ξ = Tm S⁻¹ (η, η̇)
        Ws_.append(S @ Wm)
    # order [η1..ηn, η̇1..η̇n]
    T = np.column_stack([t[:, 0] for t in Ts_] + [t[:, 1] for t in Ts_])
    W = np.vstack([w[0] for w in Ws_] + [w[1] for w in Ws_])
    Ar, Br, Cr = W @ A @ T, W @ B, C @ T
    return Ar, Br, Cr, T, W, lam[pairs]


def design_model(rpm: float = 8000.0, ts: float = 2e-4, n_modes: int = 4,
                 plant_params: Params | None = None) -> DesignModel:
    """The reduced discrete design model at ``rpm`` (default J4's 8,000 rpm)."""
    fm = full_model(rpm, plant_params)
    Ar, Br, Cr, T, W, lam = reduce_modal(fm.A, fm.B, fm.C, n_modes)
    F, G = zoh(Ar, Br, ts)
    dig = _context(plant_params).digest + f"|{rpm!r}|{ts!r}|{n_modes}"
    return DesignModel(rpm, ts, fm, Ar, Br, Cr, T, W, lam, F, G, dig)


def reduction_check(dm: DesignModel, freqs_hz=None) -> dict:
    """Reduced vs full model: eigenvalues, DC gain and frequency response of
    the 2x2 transfer u -> y (continuous)."""
    fm = dm.full
    f = np.asarray(freqs_hz if freqs_hz is not None else np.linspace(50.0, 400.0, 141), float)

    def frf(A, B, C, w):
        n = A.shape[0]
        return np.array([C @ np.linalg.solve(1j * wi * np.eye(n) - A, B) for wi in w])

    w = 2 * math.pi * f
    Hf, Hr = frf(fm.A, fm.B, fm.C, w), frf(dm.Ar, dm.Br, dm.Cr, w)
    dc_f = -fm.C @ np.linalg.solve(fm.A, fm.B)
    dc_r = -dm.Cr @ np.linalg.solve(dm.Ar, dm.Br)
    lam_full = np.linalg.eigvals(fm.A)
    lam_full = lam_full[lam_full.imag > 0]
    lam_full = lam_full[np.argsort(np.abs(lam_full))]
    rel = np.linalg.norm(Hr - Hf, axis=(1, 2)) / np.linalg.norm(Hf, axis=(1, 2))
    return {"freqs_hz": f, "H_full": Hf, "H_reduced": Hr, "rel_error": rel,
            "dc_full": dc_f, "dc_reduced": dc_r,
            "dc_rel_error": float(np.linalg.norm(dc_r - dc_f) / np.linalg.norm(dc_f)),
            "lam_full": lam_full[:len(dm.lam)], "lam_reduced": dm.lam}
