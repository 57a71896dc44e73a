"""The rig as simulated by ``plant_node`` with ``model: fe_nonlinear``.

The finite-element rotor (``rotor/``, 144 states; 148 with the flexible
housing support of the calibration in force, the film and the contact then
acting in the gap journal - housing) coupled to the gas film
solved as the TRANSIENT modified Reynolds equation (``bearing/transient.py``:
the static solver's finite volumes, orifices and Cd(e, u) with the squeeze
term, BDF2 in time) and to the touchdown model (``contact.py``: sleeve
contact with rub), integrated together each sample Ts:

* the rotor without film is linear and propagated exactly
  (``rotor/propagator.py``: film force first-order held, disc force and
  gravity zero-order held, contact force held at its end value);
* the film pressure field at the end of the sample is the unknown of one
  nonlinear system, R(P1; e1(F(P1))) = 0, the journal position e1 being the
  rotor's response to the film force F(P1) (a rank-2 coupling). It is solved
  by a chord-Newton iteration started from the extrapolated pressure: the
  sparse film Jacobian J (same pattern as the static solver) is factorised
  only when the iteration contracts slowly, and the coupling enters through
  the Sherman-Morrison-Woodbury formula with the exact rotor compliance of
  the current sample, so the whole step stays implicit in the film;
* when the journal can reach the sleeve within a sample the rotor is
  propagated in ``n_sub`` sub-samples with the contact force implicit in each
  (the impact lasts tens of microseconds), and the film keeps its sample;
  should the coupled film iteration fail, the sample is redone staggered
  (rotor, then the film at the journal's end position, repeated), and should
  that fail too, with the film in 4, 16 or 64 sub-steps along the journal's
  path (variable-step BDF), each counted in ``statistics()``.

Gravity is an input (the journal starts at the static solver's equilibrium
with the rotor in its static shape); unbalance and hammer forces act on the
disc, the valves' effective voltages on the orifices' Cd. Outputs as
``fe_plant.FELinearPlant``: disc displacement from its static equilibrium at
the current speed, journal position from the bearing centre, the film force
minus its static value (the weight share); plus the contact state.
"""
from __future__ import annotations

import math

import numpy as np

from agb_common.params import ParamError, Params, load
from agb_plant_sim.bearing.transient import FilmStepError, FilmStepper

__all__ = ["FENonlinearPlant", "FilmStepError", "static_shape", "film_bearing_params"]

def film_bearing_params(s: Params) -> Params:
    """bearing.yaml with the ``fe_nonlinear`` overrides and, for ``film_grid:
    coarse``, the coarse grid."""
    ov = list(s.strings("bearing_overrides"))
    grid = s.str("film_grid", choices=("production", "coarse"))
    if grid == "coarse":
        c = s.section("coarse_grid")
        ov += [f"grid.n_theta={c.int('n_theta', lo=8)}", f"grid.n_z={c.int('n_z', lo=4)}"]
    return load("bearing", ov)


def static_shape(model, e_journal, f_journal) -> np.ndarray:
    """Static displacement q (ndof,) of the rotor under gravity and the film force
    ``f_journal`` [N] with the film gap held at ``e_journal`` [m] (the rotor pivots
    freely about the ball bearing, so the journal position closes the statics).
    With a flexible housing support the housing carries the film's reaction
    ``-f_journal`` on its springs and the journal sits at housing + ``e_journal``."""
    from agb_plant_sim.rotor.rig import gravity_force, with_gas_bearing

    g = model.meta["gas_bearing_node"]
    Kb, _ = model.bearing_matrices(0.0, None, with_gas_bearing(model, np.zeros((2, 2)), np.zeros((2, 2))))
    K = model.K_shaft + Kb
    f = gravity_force(model)
    j = np.array([4 * g, 4 * g + 1])
    f[j] += f_journal
    q = np.zeros(model.ndof)
    fixed = j
    hs = model.housing_dofs("gas")
    if hs is not None:                       # housing on its support under the film's reaction
        h = np.arange(hs.start, hs.stop)
        q[h] = np.linalg.solve(K[np.ix_(h, h)], -np.asarray(f_journal, float))
        fixed = np.concatenate([j, h])
        q[j] = np.asarray(e_journal, float) + q[h]
    else:
        q[j] = e_journal
    free = np.setdiff1d(np.arange(model.ndof), fixed)
    q[free] = np.linalg.solve(K[np.ix_(free, free)], f[free] - K[np.ix_(free, fixed)] @ q[fixed])
    return q


def _hermite(g0, g1, s: float, h: float) -> np.ndarray:
    """Position (2,) at fraction ``s`` of a sample of length ``h`` on the cubic Hermite path
    between the gap states g0, g1 = [e, e'] (4,) at its ends."""
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    return h00 * g0[:2] + h10 * h * g0[2:] + h01 * g1[:2] + h11 * h * g1[2:]


class FENonlinearPlant:
    """FE rotor + transient MRE film + sleeve contact, stepped at ``dt``.

    ``step(u_eff, f_disc, omega)`` (the plant-model interface of plant.py)
    takes the effective voltage per injector (4,) [V, bottom, top, left,
    right]; the valves that make it from the controller's command are
    PlantSimulation's or the valve node's."""

    def __init__(self, p: Params, dt: float, progress=False):
        from agb_plant_sim.bearing import GasBearing
        from agb_plant_sim.bearing.table import coefficient_table
        from agb_plant_sim.bearing.transient import TransientFilm
        from agb_plant_sim.contact import SleeveContact, line_contact_stiffness
        from agb_plant_sim.rotor.propagator import RotorPropagator
        from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load

        s = p.section("fe_nonlinear")
        self.params = s
        rp = load("rotor", s.strings("rotor_overrides"))
        bp = film_bearing_params(s)
        self.model = model = build_rig(rp)
        if any(sp.bearing != "gas" for sp in model.supports):
            raise ParamError(p.source, "fe_nonlinear.rotor_overrides",
                             "only the gas bearing's housing may have a flexible support in this plant")
        self.speeds_rpm = np.linspace(0.0, s.float("max_rpm", positive=True), s.int("speed_points", lo=2))
        self.weight_share = gas_bearing_static_load(model)
        self.load = np.array([self.weight_share, 0.0])
        self.table = coefficient_table(bp, speeds_rpm=self.speeds_rpm, load=self.load, whirl_ratio=1.0,
                                       progress=progress)
        self.gb = GasBearing(bp)
        self.bias = bp.float("actuation.bias_voltage")
        self.clearance = self.gb.h0
        f = s.section("film")
        self.film = TransientFilm(self.gb, f.float("min_gap", positive=True), f.float("soft_gap", positive=True))
        self.stepper = FilmStepper(self.film, {"euler": 1, "bdf2": 2, "bdf3": 3}[
            f.str("time_scheme", choices=("bdf3", "bdf2", "euler"))], f.float("tolerance", positive=True),
            f.int("max_iterations", lo=2), f.float("refresh_ratio", lo=0.0, hi=1.0))
        self.relax_factor = f.float("relax_factor", lo=1.0)
        c = s.section("contact")
        self.n_sub = c.int("substeps", lo=1)
        self.coupling_tol = c.float("coupling_tolerance", positive=True)
        self.dt = float(dt)
        ok = self.table.ok[0, 0, 0]
        Kt = np.where(ok[:, None, None], self.table.K[0, 0, 0], 0.0)   # no equilibrium: no linear film part
        Dt = np.where(ok[:, None, None], self.table.D[0, 0, 0], 0.0)
        self.K, self.D = Kt, Dt          # synchronous film coefficients on the speed grid (as fe_linear's K, D)
        self.rotor = RotorPropagator(model, self.speeds_rpm, dt, self.n_sub, Kt, Dt)
        kc = c.get_any("stiffness")
        if kc == "line_contact":
            mat = rp.section(f"materials.{c.str('journal_material')}")
            kc = line_contact_stiffness(c.float("reference_load", positive=True), self.gb.L, self.gb.R,
                                        self.gb.R + self.gb.h0, mat.float("E", positive=True),
                                        mat.float("nu"), c.float("sleeve_modulus", positive=True),
                                        c.float("sleeve_poisson"))
        else:
            kc = c.float("stiffness", positive=True)
        self.m_contact = self._journal_mass()
        er = c.float("restitution", lo=1e-6, hi=1.0)
        zeta = -math.log(er) / math.sqrt(math.pi ** 2 + math.log(er) ** 2)
        self.contact = SleeveContact(radius=c.float("radius_fraction", positive=True) * self.gb.h0,
                                     stiffness=float(kc), damping=2 * zeta * math.sqrt(kc * self.m_contact),
                                     friction=c.float("friction", nonnegative=True), journal_radius=self.gb.R,
                                     slip_regularisation=c.float("slip_regularisation", positive=True))
        # static references on the speed grid (disc output is measured from them)
        self._eq = np.stack([self.table.eX[0, 0, 0], self.table.eY[0, 0, 0]], axis=1)
        self._ok = ok
        self._disc_ref = np.full((len(self.speeds_rpm), 2), np.nan)
        for i in np.flatnonzero(ok):
            q = static_shape(model, self._eq[i], -self.load)
            self._disc_ref[i] = q[self.rotor.disc]
        if not np.any(ok):
            rest = np.array([self.contact.radius, 0.0])
            self._disc_ref[:] = static_shape(model, rest, -self.load)[self.rotor.disc]
        self.stats = dict(steps=0, contact_steps=0, film_substeps=0, film_substeps_4=0, film_substeps_16=0,
                          film_substeps_64=0)
        self.u_eff = np.full(4, self.bias)
        self.reset(0.0)

    def statistics(self) -> dict:
        """Counters: samples, film Newton iterations and factorisations, samples with
        contact sub-stepping, samples redone in film sub-steps."""
        return dict(self.stats, **self.stepper.stats)

    def _journal_mass(self) -> float:
        """Effective mass of the journal-sleeve impact [kg]: the rigid rotor pivoting
        about the ball bearing at the journal (phi^T M phi, phi the unit journal
        translation of that rigid motion), in series with the housing mass if the
        housing is flexibly supported (its support, 1e-3 of the contact stiffness,
        is negligible during an impact: two free masses, reduced mass m_j m_h / (m_j + m_h))."""
        m = self.model
        g, b = m.meta["gas_bearing_node"], m.meta["ball_bearing_node"]
        zg, zb = m.z[g], m.z[b]
        phi = np.zeros(m.ndof)
        for k in range(m.n_nodes):
            phi[4 * k] = (zb - m.z[k]) / (zb - zg)
            phi[4 * k + 3] = -1.0 / (zb - zg)            # theta_y = dx/dz
        mj = float(phi @ m.M @ phi)
        sup = [sp for sp in m.supports if sp.bearing == "gas"]
        return mj if not sup else mj * sup[0].mass / (mj + sup[0].mass)

    # ------------------------------------------------------------------ state
    def equilibrium(self, omega: float) -> np.ndarray:
        """Static-solver equilibrium of the journal at ``omega`` [rad/s] (m)."""
        rpm = omega * 30 / math.pi
        s = self.speeds_rpm
        i = int(np.argmin(abs(s - rpm)))
        if abs(s[i] - rpm) < 1e-9 and self._ok[i]:
            return self._eq[i].copy()
        e0 = tuple(self._eq[i]) if self._ok[i] else (0.5 * self.clearance, 0.0)
        q = self.gb.equilibrium(self.load[0], self.load[1], omega, voltages=self.u_eff, e0=e0)
        return np.array([q.eX, q.eY])

    def reset(self, omega: float = 0.0, e=None, dz=None) -> None:
        """At rest at speed ``omega`` [rad/s]: journal at ``e`` [m] (default: the
        static equilibrium) with the rotor in its static shape and the film
        steady there; zero velocities, no film history. ``dz`` (144,): a state
        deviation added to that (e.g. a linear periodic solution); the film
        then starts steady at the displaced journal position."""
        self.omega = float(omega)
        if e is None:
            try:
                e = self.equilibrium(omega)
            except (RuntimeError, ValueError):
                e = np.array([self.contact.radius, 0.0])      # no film equilibrium: resting on the sleeve
        e = np.asarray(e, float)
        dz = np.zeros(self.rotor.n) if dz is None else np.asarray(dz, float)
        q0 = None
        if dz.any():
            q0 = static_shape(self.model, e, -self.load)
            e = e + self.rotor.gap[:2] @ dz
        ef, _ = self.film.film_position(e)
        st = self.gb.static(float(ef[0]), float(ef[1]), omega, voltages=self.u_eff, warm=False)
        P = st.state.P.ravel().copy()
        F = self.film.dF_dP @ (P - 1.0)
        self.z = np.zeros(self.rotor.n)
        self.z[: self.model.ndof] = static_shape(self.model, e, F) if q0 is None else q0
        self.z += dz
        self.P = P
        self.f0 = F
        self.stepper.reset(P, self.gb.solver.film(float(ef[0]), float(ef[1]))[3])
        self._fd = np.zeros(2)
        self._bracket = self.rotor.bracket(self.omega)
        self.contact_events = 0
        self.contact_peak = 0.0
        self._contact = dict(contact=False, normal=0.0, friction=0.0, penetration=0.0, force=np.zeros(2))
        self.balance = dict(injected=0.0, outflow=0.0, dmass_dt=0.0, residual=0.0)

    # ---------------------------------------------------------------- stepping
    def step(self, u_eff, f_disc, omega: float) -> None:
        """One sample with the effective voltages ``u_eff`` (plant.py interface)."""
        self.step_effective(u_eff, f_disc, omega)

    def step_effective(self, u_eff, f_disc, omega: float) -> None:
        """One sample with effective voltages ``u_eff`` (4,) [V], disc force
        ``f_disc`` (2,) [N] held over the sample, speed ``omega`` [rad/s]."""
        u_eff = np.asarray(u_eff, float)
        fd = np.asarray(f_disc, float)
        if u_eff.shape != (4,) or not np.all(np.isfinite(u_eff)):
            raise ValueError(f"u_eff must be 4 finite voltages, got {u_eff!r}")
        if fd.shape != (2,) or not np.all(np.isfinite(fd)) or not math.isfinite(omega):
            raise ValueError(f"disc force and speed must be finite, got {fd!r}, {omega!r}")
        self.u_eff = u_eff
        self._fd = fd
        self.omega = float(omega)
        self._bracket = self.rotor.bracket(self.omega)
        self.stats["steps"] += 1
        try:
            self._advance(self.dt)
        except FilmStepError:
            # the coupled iteration failed: redo the sample staggered (rotor, then the
            # film at the journal's end position, repeated), as in contact
            self.stepper.invalidate()
            self.stats["film_substeps"] += 1
            self.stepper.conservative = True
            try:
                self._advance(self.dt, staggered=True)
            except FilmStepError:
                # a violent transient (journal near the sleeve, large valve steps): the film in m
                # sub-steps along the journal's path of the sample, m = 4, 16, 64 (the last with the
                # tolerance x relax_factor), counted in statistics()
                for m in (4, 16, 64):
                    self.stepper.invalidate()
                    self.stats[f"film_substeps_{m}"] += 1
                    try:
                        self._advance_film_substeps(self.dt, m, relax=self.relax_factor if m == 64 else 1.0)
                        break
                    except FilmStepError:
                        if m == 64:
                            raise
            finally:
                self.stepper.conservative = False

    def _advance_film_substeps(self, h, m: int, relax: float = 1.0):
        """One sample with the film in ``m`` sub-steps: the rotor over the sample with the
        predicted film force (contact sub-samples), the film stepped along the journal's
        cubic Hermite path between the two ends, then the rotor redone with the film force
        reached (one coupling pass). The film history is restored if a sub-step fails."""
        film, rot, st = self.film, self.rotor, self.stepper
        i, w = self._bracket
        z0, f0 = self.z, self.f0
        lam = self.gb.bearing_number(self.omega)
        cm = rot.contact.blended(i, w)
        saved = (list(st.m_hist), list(st.P_hist), list(st.h_hist))
        f1 = film.dF_dP @ (st.start(h) - 1.0)
        z1, _ = self._contact_pass(cm, z0, f0, f1, self._fd)
        g0, g1 = rot.gap_of(z0), rot.gap_of(z1)
        fixed = np.zeros((2, 2))
        bal = dict(injected=0.0, outflow=0.0, dmass_dt=0.0, residual=0.0)
        st.relax = relax
        try:
            for j in range(1, m + 1):
                e = _hermite(g0, g1, j / m, h)
                P, ev, _ = self._solve(h / m, lambda f: (e, fixed, None), lam)
                b = st.commit(h / m, P, ev, lam)
                for k in bal:
                    bal[k] += b[k] / m
        except FilmStepError:
            st.m_hist, st.P_hist, st.h_hist = saved
            raise
        finally:
            st.relax = 1.0
        f1 = film.dF_dP @ (P - 1.0)
        z1, diag = self._contact_pass(cm, z0, f0, f1, self._fd)
        if not (np.all(np.isfinite(z1)) and np.all(np.isfinite(P))):
            st.m_hist, st.P_hist, st.h_hist = saved
            raise FilmStepError("non-finite state after film sub-steps")
        self.balance = bal
        self.P = P
        self.z, self.f0 = z1, f1
        self._contact = {k: diag[k] for k in ("contact", "normal", "friction", "penetration", "force")}
        self.contact_events += diag["events"]
        self.contact_peak = max(self.contact_peak, diag["peak"])

    def _advance(self, h, staggered: bool = False):
        """One sample: free (film and rotor solved together) or, when the journal can
        touch the sleeve, in contact sub-samples with the film staggered."""
        film, rot = self.film, self.rotor
        i, w = self._bracket
        z0, f0 = self.z, self.f0
        lam = self.gb.bearing_number(self.omega)
        fdisc = self._fd
        ev0 = rot.gap_of(z0)
        contact = staggered or math.hypot(ev0[0], ev0[1]) >= self.contact.radius
        if not contact:
            Ad, Bj, Bd, bg, B1 = rot.full.blended(i, w)
            L = rot.film_part(i, w)
            # remainder g = f + L [e, e'] first-order held: z1 = az + B1 g1, g1 = f1 + L ev1
            g0 = f0 + L @ ev0
            az = Ad @ z0 + (Bj - B1) @ g0 + Bd @ fdisc + bg
            CB = rot.gap @ B1
            G = np.linalg.inv(np.eye(4) - CB @ L)
            Ga, GCB = G @ rot.gap_of(az), G @ CB
            S, ae = GCB[:2], Ga[:2]
            P, ev, _ = self._solve(h, lambda f1: (ae + S @ f1, S, None), lam)
            f1 = film.dF_dP @ (P - 1.0)
            z1 = az + B1 @ (f1 + L @ (Ga + GCB @ f1))
            contact = self._touches(z0, z1)
            diag = dict(contact=False, normal=0.0, friction=0.0, penetration=0.0, peak=0.0, events=0,
                        force=np.zeros(2))
        if contact:
            self.stats["contact_steps"] += 1
            cm = rot.contact.blended(i, w)
            f1 = film.dF_dP @ (self.stepper.start(h) - 1.0)
            fixed = np.zeros((2, 2))
            for _ in range(8):
                z1, diag = self._contact_pass(cm, z0, f0, f1, fdisc)
                e1 = rot.gap_of(z1)[:2]
                P, ev, _ = self._solve(h, lambda f: (e1, fixed, None), lam)
                f_new = film.dF_dP @ (P - 1.0)
                done = np.abs(f_new - f1).max() < self.coupling_tol
                f1 = f_new
                if done:
                    break
        if not (np.all(np.isfinite(z1)) and np.all(np.isfinite(P))):
            raise FilmStepError("non-finite state after a film step")
        self.balance = self.stepper.commit(h, P, ev, lam)
        self.P = P
        self.z, self.f0 = z1, f1
        self._contact = {k: diag[k] for k in ("contact", "normal", "friction", "penetration", "force")}
        self.contact_events += diag["events"]
        self.contact_peak = max(self.contact_peak, diag["peak"])

    def _contact_pass(self, cm, z0, f0, f1, fdisc):
        """Rotor over the sample in contact sub-samples for the film force linear
        from f0 to f1: (end state z1, contact diagnostics)."""
        evf = cm["M"] @ z0 + cm["F0"] @ f0 + cm["F1"] @ f1 + cm["Fd"] @ fdisc + cm["fg"]     # (N, 4)
        H = cm["H"]
        N = len(evf)
        cs = np.zeros((N, 2))
        peak, events, was = 0.0, 0, self._contact["contact"]
        Nf = fr = 0.0
        for j in range(N):
            c, Nf, fr = self._contact_solve(evf[j], H[0])
            touching = c is not None
            if touching:
                cs[j] = c
                if j + 1 < N:
                    evf[j + 1:] += H[1:N - j] @ c
                peak = max(peak, Nf)
            if touching and not was:
                events += 1
            was = touching
        z1 = (cm["Ad"] @ z0 + cm["Q0"] @ f0 + cm["Q1"] @ f1 + cm["Qd"] @ fdisc + cm["qg"]
              + np.einsum("kmi,ki->m", cm["R"][::-1], cs))
        e1 = self.rotor.gap_of(z1)[:2]
        pen = max(0.0, math.hypot(e1[0], e1[1]) - self.contact.radius)
        return z1, dict(contact=was, normal=Nf, friction=fr, penetration=pen, peak=peak, events=events,
                        force=cs[-1].copy())

    def _solve(self, h, endpoint, lam):
        P, ev, diag = self.stepper.solve(h, endpoint, lam, self.u_eff)
        if not np.all(np.isfinite(P)):
            raise FilmStepError("non-finite film pressure")
        return P, ev, diag

    def _touches(self, z0, z1) -> bool:
        """Could the journal have reached the sleeve during the sample? (cubic
        Hermite path between the two ends, checked at quarter points)."""
        h, c = self.dt, self.contact.radius
        g0, g1 = self.rotor.gap_of(z0), self.rotor.gap_of(z1)
        p0, v0, p1, v1 = g0[:2], g0[2:], g1[:2], g1[2:]
        for s in (0.25, 0.5, 0.75, 1.0):
            h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
            h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
            p = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
            if math.hypot(p[0], p[1]) >= c:
                return True
        return False

    def _contact_solve(self, a_j, C):
        """Contact force c with c = Fc(a_j + C c) (held over the sub-sample at its
        end value; C (4, 2) the sub-sample's own compliance): (c, normal force,
        friction force). Newton on the two components, in floats."""
        fs, om = self.contact.force_scalar, self.omega
        a0, a1, a2, a3 = (float(x) for x in a_j)
        out = fs(a0, a1, a2, a3, om)
        if out is None:
            return None, 0.0, 0.0
        (c00, c01), (c10, c11), (c20, c21), (c30, c31) = C.tolist()
        cx = cy = 0.0
        for _ in range(30):
            Fx, Fy, J, N, fr = out
            gx, gy = cx - Fx, cy - Fy
            if abs(gx) + abs(gy) < 1e-10 * (1.0 + abs(cx) + abs(cy)):
                break
            # G = I - J C
            j0, j1, j2, j3, j4, j5, j6, j7 = J
            g00 = 1.0 - (j0 * c00 + j1 * c10 + j2 * c20 + j3 * c30)
            g01 = -(j0 * c01 + j1 * c11 + j2 * c21 + j3 * c31)
            g10 = -(j4 * c00 + j5 * c10 + j6 * c20 + j7 * c30)
            g11 = 1.0 - (j4 * c01 + j5 * c11 + j6 * c21 + j7 * c31)
            det = g00 * g11 - g01 * g10
            dx = -(g11 * gx - g01 * gy) / det
            dy = -(-g10 * gx + g00 * gy) / det
            step, gn = 1.0, abs(gx) + abs(gy)
            for _ in range(20):
                nx_, ny_ = cx + step * dx, cy + step * dy
                o = fs(a0 + c00 * nx_ + c01 * ny_, a1 + c10 * nx_ + c11 * ny_,
                       a2 + c20 * nx_ + c21 * ny_, a3 + c30 * nx_ + c31 * ny_, om)
                Fn = (0.0, 0.0) if o is None else o[:2]
                if abs(nx_ - Fn[0]) + abs(ny_ - Fn[1]) < gn:
                    break
                step *= 0.5
            cx, cy = nx_, ny_
            if o is None:                      # pushed out of contact by its own force: no contact
                return None, 0.0, 0.0
            out = o
        return (cx, cy), out[3], out[4]

    # ----------------------------------------------------------------- outputs
    def _blend(self, table):
        i, w = self._bracket
        return table[i] if w == 0.0 else (1 - w) * table[i] + w * table[i + 1]

    def disc(self) -> np.ndarray:
        """Disc (sensor) displacement from its static equilibrium at the current speed [m]."""
        ref = self._blend(self._disc_ref)
        return self.z[self.rotor.disc] - ref

    def journal(self) -> np.ndarray:
        """Journal displacement from the bearing centre [m] (the film gap: journal
        minus housing when the housing is flexibly supported)."""
        return self.rotor.gap_of(self.z)[:2].copy()

    def film_force(self) -> np.ndarray:
        """Film force on the journal minus its static value (the weight share) [N]."""
        return self.f0 + self.load

    def contact_state(self, reset_peak: bool = True) -> dict:
        """Touchdown state: in contact now, normal and friction force [N] and the
        contact force vector on the journal [N] at the end of the last sample,
        penetration [m], cumulative contact events, peak normal force since the
        previous call [N]."""
        d = dict(self._contact, events=self.contact_events, peak=self.contact_peak)
        d["force"] = d["force"].copy()
        if reset_peak:
            self.contact_peak = self._contact["normal"]
        return d
