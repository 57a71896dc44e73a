"""``RigConfig``: the typed, frozen form of ``rotor.yaml`` (issue 13).

:meth:`RigConfig.from_params` reads and checks every key the rig model uses,
at the boundary, with the same one-line :class:`~agb_common.params.ParamError`
(file and key) as before; :func:`~agb_plant_sim.rotor.rig.build_rig` then
builds the finite-element model from the typed values. SI units throughout.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from agb_common.params import ParamError, Params
from agb_common.results import ResultMapping

__all__ = ["RigConfig", "DiscConfig", "SupportConfig", "ElementTable", "element_table", "material"]


@dataclass(frozen=True, eq=False)
class ElementTable(ResultMapping):
    """Per-element arrays of the shaft, disc end first: ``L`` length [m], ``od``
    outer diameter [m], ``E`` Young's modulus [Pa], ``G`` shear modulus [Pa],
    ``rho`` density [kg/m^3], ``nu`` Poisson's ratio [-] (a sleeve section as
    its equivalent solid section), ``name`` the section of each element."""
    L: np.ndarray
    od: np.ndarray
    E: np.ndarray
    G: np.ndarray
    rho: np.ndarray
    nu: np.ndarray
    name: list[str]


@dataclass(frozen=True)
class DiscConfig:
    """The disc: FE ``node``, ``mass`` [kg], ``od`` and ``bore`` [m], ``rho`` its
    material's density [kg/m^3]."""
    node: int
    mass: float
    od: float
    bore: float
    rho: float


@dataclass(frozen=True)
class SupportConfig:
    """Flexible housing of the gas bearing: ``mass`` [kg], ``k`` (kx, ky) [N/m],
    ``c`` (cx, cy) [N s/m]."""
    mass: float
    k: tuple[float, float]
    c: tuple[float, float]


@dataclass(frozen=True, eq=False)
class RigConfig:
    """Everything :func:`build_rig` reads from ``rotor.yaml``.

    Nodes 0-based from the disc end; ``ball_k`` [N/m], ``ball_c`` [N s/m];
    ``gas_K`` [N/m], ``gas_D`` [N s/m] the nominal 2x2 gas-bearing
    coefficients; ``support`` None when the housing is rigid; ``gravity``
    [m/s^2]; ``digest`` and ``source`` of the file (caches, messages)."""
    elements: ElementTable
    disc: DiscConfig
    gas_bearing_node: int
    ball_bearing_node: int
    sensor_node: int
    ball_k: float
    ball_c: float
    gas_K: np.ndarray
    gas_D: np.ndarray
    support: SupportConfig | None
    shear: bool
    rotary: bool
    shaft_gyro: bool
    gravity: float
    digest: str
    source: str

    @classmethod
    def from_params(cls, p: Params) -> RigConfig:
        """Read and check ``rotor.yaml`` (keys in the order the rig always read them).

        Parameters
        ----------
        p : Params
            The rotor parameter file (after overrides).

        Returns
        -------
        RigConfig
            The typed values.
        """
        et = element_table(p)
        n_nodes = et.L.size + 1

        def node(key: str) -> int:
            return p.int(key, lo=0, hi=n_nodes - 1)

        dnode, gnode, bnode, snode = (node("disc.node"), node("gas_bearing.node"),
                                      node("ball_bearing.node"), node("sensor.node"))
        _, drho, _ = material(p, p.str("disc.material"), "disc.material")
        disc = DiscConfig(dnode, p.float("disc.mass", positive=True), p.float("disc.od", positive=True),
                          p.float("disc.bore", nonnegative=True), drho)
        kb = p.float("ball_bearing.k", positive=True)
        cb = p.float("ball_bearing.c", nonnegative=True)
        g = p.section("gas_bearing.nominal")
        K = np.array([[g.float("kxx"), g.float("kxy")], [g.float("kyx"), g.float("kyy")]])
        D = np.array([[g.float("dxx"), g.float("dxy")], [g.float("dyx"), g.float("dyy")]])
        support = None
        sp = p.get_any("gas_bearing.support", None)
        if sp is not None and sp.bool("enabled"):
            support = SupportConfig(sp.float("mass", positive=True),
                                    (sp.float("kx", positive=True), sp.float("ky", positive=True)),
                                    (sp.float("cx", nonnegative=True), sp.float("cy", nonnegative=True)))
        return cls(elements=et, disc=disc, gas_bearing_node=gnode, ball_bearing_node=bnode, sensor_node=snode,
                   ball_k=kb, ball_c=cb, gas_K=K, gas_D=D, support=support,
                   shear=p.bool("shaft.shear_deformation", True), rotary=p.bool("shaft.rotary_inertia", True),
                   shaft_gyro=p.bool("shaft.shaft_gyroscopics", True), gravity=p.float("gravity", 9.81),
                   digest=p.digest(), source=p.source)


def material(p: Params, name: str, key: str) -> tuple[float, float, float]:
    """(E [Pa], rho [kg/m^3], nu [-]) of the material ``name`` of ``materials``.

    Parameters
    ----------
    p : Params
        The rotor parameter file.
    name : str
        The material's name.
    key : str
        The key that named it, for the error message.

    Returns
    -------
    tuple
        E, rho and nu.
    """
    mats = p.section("materials")
    if mats.get_any(name, None) is None:
        raise ParamError(p.source, key, f"unknown material {name!r} (have {sorted(mats)})")
    m = mats.section(name)
    return (m.float("E", positive=True), m.float("rho", positive=True),
            m.float("nu", lo=0.0, hi=0.5))


def element_table(p: Params) -> ElementTable:
    """Per-element arrays from ``shaft.sections``.

    A sleeve section (``core_od`` + ``sleeve_material``) becomes an equivalent
    solid section: mass ``rho_eq A_od = rho_c A_core + rho_s A_sleeve``,
    stiffness ``E_eq I_od = E_c I_core + f E_s I_sleeve`` (f =
    ``stiffness_fraction``), shear modulus scaled the same way.

    Parameters
    ----------
    p : Params
        The rotor parameter file.

    Returns
    -------
    ElementTable
        Lengths, diameters, material constants and section names per element.
    """
    secs = p.get_any("shaft.sections")
    if not isinstance(secs, list) or not secs:
        raise ParamError(p.source, "shaft.sections", "expected a non-empty list of sections")
    cols: dict[str, list[Any]] = {k: [] for k in ("L", "od", "E", "G", "rho", "nu", "name")}
    for i, s in enumerate(secs):
        key = f"shaft.sections[{i}]"
        sp = Params(s, p.source, key + ".") if isinstance(s, Mapping) else None
        if sp is None:
            raise ParamError(p.source, key, "expected a mapping")
        od = sp.float("od", positive=True)
        lengths = sp.floats("lengths", positive=True)
        E, rho, nu = material(p, sp.str("material"), key + ".material")
        G = E / (2 * (1 + nu))
        if sp.get_any("core_od", None) is not None:
            dc = sp.float("core_od", positive=True)
            if dc >= od:
                raise ParamError(p.source, key + ".core_od", "must be smaller than od")
            Es, rhos, nus = material(p, sp.str("sleeve_material"), key + ".sleeve_material")
            f = sp.float("stiffness_fraction", 1.0, lo=0.0, hi=1.0)
            Ac, Ao = dc ** 2, od ** 2                      # pi/4 cancels
            Ic, Io = dc ** 4, od ** 4                      # pi/64 cancels
            rho = (rho * Ac + rhos * (Ao - Ac)) / Ao
            Gs = Es / (2 * (1 + nus))
            E = (E * Ic + f * Es * (Io - Ic)) / Io
            G = (G * Ac + f * Gs * (Ao - Ac)) / Ao
        for L in lengths:
            cols["L"].append(L); cols["od"].append(od); cols["E"].append(E)
            cols["G"].append(G); cols["rho"].append(rho); cols["nu"].append(nu)
            cols["name"].append(sp.str("name", f"section{i}"))
    out = ElementTable(L=np.array(cols["L"]), od=np.array(cols["od"]), E=np.array(cols["E"]), G=np.array(cols["G"]),
                       rho=np.array(cols["rho"]), nu=np.array(cols["nu"]), name=cols["name"])
    total = out.L.sum()
    exp_len = p.float("shaft.expected_length", total)
    if abs(total - exp_len) > 1e-6:
        raise ParamError(p.source, "shaft.sections",
                         f"element lengths sum to {total:.6f} m, expected {exp_len} m")
    return out
