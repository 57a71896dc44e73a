"""Discrete-time plant stepped at the controller sample time.

Two models, chosen by ``model`` in ``config/plant.yaml``:

* ``fe_linear`` (:mod:`agb_plant_sim.fe_plant`): the finite-element rotor on
  the MRE gas bearing, linearised about equilibrium and scheduled on speed,
  with the piezo valves in the loop;
* ``fe_reduced`` (:mod:`agb_plant_sim.fe_reduced_plant`): ``fe_linear`` reduced per
  speed to its modes below ``fe_reduced.cutoff_hz`` plus the static residual (cheap);
* ``fe_nonlinear`` (:mod:`agb_plant_sim.fe_nonlinear_plant`): the same rotor
  coupled to the transient MRE film and to the touchdown contact;
* ``equivalent_2dof``: a 2-DOF disc model with a static B*, the foundation's
  plumbing stand-in (fast, no bearing table needed).

``DiscretePlant`` advances ż = A z + B u + E f (u valve voltages [V], f
external force on the disc [N]) exactly over one step with the zero-order
hold (matrix exponential, computed once). The rotor speed, encoder angle
and unbalance force are handled by :class:`PlantSimulation`, the same for
both models.

Interface of a plant model (what :func:`build_plant` returns):
``step(u_eff, f_disc, omega)`` advances one sample with ``u_eff`` the four
injectors' effective voltages [V] (bottom, top, left, right: what the film's
Cd(u) sees, held over the sample), ``f_disc`` the external force on the disc
[N] and ``omega`` the speed [rad/s]; ``disc()``, ``journal()`` and
``film_force()`` give the outputs (None when not modelled). The valves that
turn the controller's differential command (ux, uy) into ``u_eff`` are a
separate stage (:func:`valve_params`, :func:`agb_plant_sim.piezo_valve.build_valves`):
inside :class:`PlantSimulation` (``PlantSimulation.step``) or in their own
node (``valve_node``, ``PlantSimulation.step_effective``). Both run the same
valve model, so both give the same trajectory.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from agb_common.discretize import zoh
from agb_common.params import ParamError, Params, load

if TYPE_CHECKING:
    from agb_plant_sim.plant_model import PlantModel

__all__ = ["DiscretePlant", "TwoDofPlant", "PlantSimulation", "PlantConfig", "equivalent_2dof", "build_plant",
           "valve_params", "valve_overrides"]


@dataclass(frozen=True)
class PlantConfig:
    """What :class:`PlantSimulation` reads from ``plant.yaml`` (the drive, limits
    and noise; each model's own section is the model's): ``dt`` [s],
    ``unbalance_me`` [kg m], ``unbalance_phase`` [rad], ``displacement_limit``
    [m], ``journal_fraction`` [-] of the clearance, ``max_omega`` [rad/s],
    ``max_acceleration`` [rad/s^2], ``noise_rms`` [m], ``noise_seed``."""
    model: str
    dt: float
    unbalance_me: float
    unbalance_phase: float
    displacement_limit: float
    journal_fraction: float
    max_omega: float
    max_acceleration: float
    noise_rms: float
    noise_seed: int

    @classmethod
    def from_params(cls, p: Params) -> PlantConfig:
        """Read and check ``plant.yaml`` (keys in the order the simulation always read them).

        Parameters
        ----------
        p : Params
            The plant parameter file (after overrides).

        Returns
        -------
        PlantConfig
            The typed values.
        """
        return cls(model=p.str("model"), dt=p.float("step.dt", positive=True),
                   unbalance_me=p.float("unbalance.me", nonnegative=True), unbalance_phase=p.float("unbalance.phase"),
                   displacement_limit=p.float("limits.displacement", positive=True),
                   journal_fraction=p.float("limits.journal_fraction", positive=True),
                   max_omega=p.float("speed.max_omega", positive=True),
                   max_acceleration=p.float("speed.max_acceleration", positive=True),
                   noise_rms=p.float("noise.displacement_rms", nonnegative=True), noise_seed=p.int("noise.seed"))


class DiscretePlant:
    """Exact ZOH discretisation of a continuous LTI model, stepped in place."""

    def __init__(self, A: ArrayLike, B: ArrayLike, E: ArrayLike, C: ArrayLike, dt: float) -> None:
        A, B, E, C = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, E, C))
        nu = B.shape[1]
        self.Ad, BEd = zoh(A, np.hstack([B, E]), dt)
        self.Bd, self.Ed = BEd[:, :nu], BEd[:, nu:]
        self.A, self.B, self.E, self.C, self.dt = A, B, E, C, dt
        self.z = np.zeros(A.shape[0])

    def output(self) -> np.ndarray:
        y: np.ndarray = self.C @ self.z
        return y

    def step(self, u: ArrayLike, f: ArrayLike) -> np.ndarray:
        self.z = self.Ad @ self.z + self.Bd @ u + self.Ed @ f
        return self.output()


def equivalent_2dof(p: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, E, C) of the equivalent 2-DOF disc model: states [x, y, ẋ, ẏ]."""
    s = p.section("equivalent_2dof")
    m = s.float("mass", positive=True)
    w = 2 * math.pi * np.array([s.float("frequency_x", positive=True), s.float("frequency_y", positive=True)])
    zeta = np.array([s.float("damping_ratio_x", nonnegative=True), s.float("damping_ratio_y", nonnegative=True)])
    b_star = _matrix(s, "b_star")
    K, Dm = np.diag(m * w**2), np.diag(2 * zeta * m * w)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K / m, -Dm / m]])
    B = np.vstack([np.zeros((2, 2)), b_star / m])
    E = np.vstack([np.zeros((2, 2)), np.eye(2) / m])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return A, B, E, C


def _matrix(s: Params, key: str) -> np.ndarray:
    raw = s.get_any(key)
    try:
        mat = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ParamError(s.source, s.prefix + key, f"expected a 2x2 matrix, got {raw!r}") from None
    if mat.shape != (2, 2) or not np.all(np.isfinite(mat)):
        raise ParamError(s.source, s.prefix + key, f"expected a finite 2x2 matrix, got {raw!r}")
    return mat


class TwoDofPlant:
    """The equivalent 2-DOF model behind the common plant interface. Its B* is
    per differential volt, so it sees the pairs' half differences
    ux = (u_bottom - u_top)/2, uy = (u_left - u_right)/2 of ``u_eff``."""

    def __init__(self, p: Params, dt: float) -> None:
        self.lti = DiscretePlant(*equivalent_2dof(p), dt=dt)

    def step(self, u_eff: ArrayLike, f_disc: ArrayLike, omega: float) -> None:
        ue = np.asarray(u_eff, float)
        u = np.array([0.5 * (ue[0] - ue[1]), 0.5 * (ue[2] - ue[3])])
        self.lti.step(u, f_disc)

    def disc(self) -> np.ndarray:
        return self.lti.output()

    def journal(self) -> None:
        return None

    def film_force(self) -> None:
        return None


def valve_overrides(p: Params) -> list[str]:
    """Overrides of ``valve.yaml`` that give the valve model of the plant's
    ``model``: the section of ``model`` in ``plant.yaml`` says whether it has
    the piezo valves (``valves``) and with which overrides
    (``valve_overrides``); a model without a ``valves`` key
    (``equivalent_2dof``) has ideal valves. A run's valve node is given
    exactly these, so the node and the in-process stage are the same model."""
    model = p.str("model")
    sec = p.get_any(model, None)
    if isinstance(sec, Params) and sec.get_any("valves", None) is not None:
        ov = sec.strings("valve_overrides")
        return ov if sec.bool("valves") else [*ov, "kind=ideal"]
    return ["kind=ideal"]


def valve_params(p: Params) -> Params:
    """``valve.yaml`` as the plant's model uses it (:func:`valve_overrides`)."""
    return load("valve", valve_overrides(p))


def build_plant(p: Params, progress: bool = False) -> PlantModel:
    """The plant model named by ``model``: ``step(u_eff, f_disc, omega)``,
    ``disc()``, ``journal()`` and ``film_force()`` (None when not modelled)."""
    model = p.str("model", choices=("equivalent_2dof", "fe_linear", "fe_reduced", "fe_nonlinear"))
    dt = p.float("step.dt", positive=True)
    if model == "equivalent_2dof":
        return TwoDofPlant(p, dt)
    if model == "fe_reduced":
        from agb_plant_sim.fe_reduced_plant import FEReducedPlant
        return FEReducedPlant(p, dt, progress=progress)
    if model == "fe_nonlinear":
        from agb_plant_sim.fe_nonlinear_plant import FENonlinearPlant
        return FENonlinearPlant(p, dt, progress=progress)
    from agb_plant_sim.fe_plant import FELinearPlant
    return FELinearPlant(p, dt, progress=progress)


class PlantSimulation:
    """Plant plus drive: speed ramp, encoder angle, unbalance and impacts.

    ``step(u, f_ext)`` advances one sample with the differential valve
    command u = (ux, uy) [V] through the in-process valve stage
    (``self.valves``); ``step_effective(u_eff, f_ext)`` advances it with the
    injectors' effective voltages given from outside (the valve node). In
    both, the speed ramps toward the set-point at the commanded rate, the
    unbalance force me·Ω² rotates with the encoder angle, and the returned
    dict holds the outputs.
    """

    def __init__(self, params: Params | None = None,
                 overrides: Iterable[str] | Mapping[str, Any] | None = None, progress: bool = False) -> None:
        self.params = params if params is not None else load("plant", overrides)
        p = self.params
        self.model_name = p.str("model")
        self.plant = build_plant(p, progress=progress)
        from agb_plant_sim.piezo_valve import build_valves
        self.valves = build_valves(valve_params(p))
        #: effective voltages of the last step [V] (a tuple after ``step_effective4``)
        self.u_eff: np.ndarray | tuple[float, float, float, float] = self.valves.state().u_eff
        self.config = c = PlantConfig.from_params(p)
        self.dt = c.dt
        self.me = c.unbalance_me
        self.unb_phase = c.unbalance_phase
        self.limit = c.displacement_limit
        # touchdown of the journal (models with a bearing): its distance from the
        # bearing centre reaches limits.journal_fraction of the clearance
        self.clearance: float | None = getattr(self.plant, "clearance", None)
        self.journal_fraction = c.journal_fraction
        self.max_omega = c.max_omega
        self.max_acc = c.max_acceleration
        self.noise = c.noise_rms
        #: the model's step on floats (step_effective4), None for a model without one
        self._step4 = getattr(self.plant, "step4", None)
        self.rng = np.random.default_rng(c.noise_seed)
        self.k = 0
        self.omega = 0.0
        self.angle = 0.0
        self.omega_target = 0.0
        self.acceleration = self.max_acc
        self.touchdown = False
        self.y = self.plant.disc()

    def set_speed(self, omega: float, acceleration: float = 0.0) -> None:
        """Speed set-point [rad/s] clamped to [0, max]; ramp rate [rad/s²]
        (0 or above the limit: the drive's maximum)."""
        if not (math.isfinite(omega) and math.isfinite(acceleration)):
            raise ValueError(f"non-finite speed command ({omega}, {acceleration})")
        self.omega_target = min(max(omega, 0.0), self.max_omega)
        acc = abs(acceleration)
        self.acceleration = self.max_acc if acc == 0 or acc > self.max_acc else acc

    def unbalance_force(self) -> np.ndarray:
        a = self.angle + self.unb_phase
        return self.me * self.omega**2 * np.array([math.cos(a), math.sin(a)])

    def step(self, u: Sequence[float] | np.ndarray, f_ext: ArrayLike = (0.0, 0.0)) -> dict[str, Any]:
        """One sample with the differential command u = (ux, uy) [V] through
        the in-process valves."""
        return self.step_effective(self.valves.step(u[0], u[1]).u_eff, f_ext)

    def step_effective(self, u_eff: ArrayLike, f_ext: ArrayLike = (0.0, 0.0)) -> dict[str, Any]:
        """One sample with the injectors' effective voltages ``u_eff`` [V]
        (bottom, top, left, right) held over it."""
        u_eff = self.u_eff = np.asarray(u_eff, float)
        f = self.unbalance_force() + np.asarray(f_ext, float)
        self.plant.step(u_eff, f, self.omega)
        self._advance_outputs(self.plant.disc())
        return self.measurement()

    def step_effective4(self, a: float, b: float, c: float, d: float, fx: float = 0.0, fy: float = 0.0) -> None:
        """:meth:`step_effective` with the effective voltages (a, b, c, d) [V] and the
        external disc force (fx, fy) [N] as floats, returning nothing (then
        :meth:`measure`): the plant node's per-step path. The same operations in the
        same order (bit for bit) where the model steps on floats (``step4``), else
        :meth:`step_effective` itself."""
        step4 = self._step4
        if step4 is None:
            self.step_effective(np.array((a, b, c, d)), np.array((fx, fy)))
            return
        self.u_eff = (a, b, c, d)
        ang = self.angle + self.unb_phase
        s = self.me * self.omega**2                      # unbalance_force() on floats
        step4(a, b, c, d, s * math.cos(ang) + fx, s * math.sin(ang) + fy, self.omega)
        self._advance_outputs(self.plant.disc())

    def _advance_outputs(self, y: np.ndarray) -> None:
        """After the model's step: speed ramp, encoder angle, step count, sensor noise,
        touchdown (displacement or journal limit)."""
        dw = self.omega_target - self.omega
        self.omega += math.copysign(min(abs(dw), self.acceleration * self.dt), dw)
        self.angle = (self.angle + self.omega * self.dt) % (2 * math.pi)
        self.k += 1
        if self.noise:
            y = y + self.rng.normal(0.0, self.noise, 2)
        self.y = y
        jxy = getattr(self.plant, "journal_xy", None)      # floats where the model has them
        j = jxy() if jxy is not None else self.plant.journal()
        if math.hypot(y[0], y[1]) > self.limit:
            self.touchdown = True
        elif j is not None:
            assert self.clearance is not None             # a model with a journal has a clearance
            if math.hypot(j[0], j[1]) >= self.journal_fraction * self.clearance:
                self.touchdown = True

    def measure(self) -> tuple[int, float, float, float, float]:
        """``measurement()`` as a tuple of Python numbers: (step, x, y, omega, angle)."""
        x, y = self.y.tolist()
        return self.k, x, y, self.omega, self.angle

    def measurement(self) -> dict[str, Any]:
        y = self.y
        return {"step": self.k, "x": float(y[0]), "y": float(y[1]),
                "omega": self.omega, "angle": self.angle, "touchdown": self.touchdown}

    def bearing(self) -> dict[str, Any] | None:
        """Journal position, dynamic film force and the contact state (zero where
        the model has no touchdown model), when the model has a bearing."""
        j = self.plant.journal()
        if j is None:
            return None
        f = self.plant.film_force()
        assert f is not None and self.clearance is not None   # both come with a journal
        out: dict[str, Any] = {"ex": float(j[0]), "ey": float(j[1]), "fx": float(f[0]), "fy": float(f[1]),
               "eccentricity_ratio": float(math.hypot(j[0], j[1]) / self.clearance),
               "touchdown": self.touchdown, "contact": False, "contact_force": 0.0, "friction_force": 0.0,
               "contact_force_peak": 0.0, "contact_events": 0}
        contact = getattr(self.plant, "contact_state", None)
        if contact is not None:          # models with a touchdown model (fe_nonlinear)
            c = contact()
            out.update(contact=bool(c["contact"]), contact_force=float(c["normal"]),
                       friction_force=float(c["friction"]), contact_force_peak=float(c["peak"]),
                       contact_events=int(c["events"]))
        return out
