"""The thesis rig (Pierart 2016, §2.1, §3.2) built from ``config/rotor.yaml``.

Numbering: 0-based nodes from the disc end (node 0) to the coupling end (17):
disc and sensors at node 1, gas bearing at node 6, ball bearing at node 15 — the
0-based reading of J4 eqs. 16 and 19 (gas-bearing force on DOFs 24-25, sensor on
DOFs 4-5 of 72). Per node ``[x, y, theta_x, theta_y]``; X points DOWN (toward the
bottom injector, theta = 0 of the film-thickness formula), gravity along +X.

Public API
----------
``build_rig(params=None, overrides=None, gas_K=None, gas_D=None, gas_bearing=None)``
    -> :class:`RotorModel` with ``.meta`` (node indices, etc.); ``params`` a
    parameter file or its typed form :class:`RigConfig` (``rotor/config.py``).
``gas_bearing_static_load(model_or_params)`` -> N carried by the gas film (vertical)
``gravity_force(model)`` -> global gravity load vector (72,)
``with_gas_bearing(model, K, D)`` -> bearings list for analyses with given 2x2 K, D
``state_space(model, Omega, gas_K, gas_D, Bstar=None)`` -> (A, B, C) for z = [q, q']
``nominal_gas_coefficients(params)`` -> (K, D) from the ``gas_bearing.nominal`` section
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agb_common.params import Params, load

from .assembly import RotorModel
from .bearing_element import Bearing, LinearBearing
from .bearing_support import BearingSupport
from .config import RigConfig, element_table
from .disc import annular_disc

__all__ = ["load_rig_params", "build_rig", "nominal_gas_coefficients", "with_gas_bearing",
           "gravity_force", "gas_bearing_static_load", "state_space", "element_table", "RigConfig"]

GAS, BALL = "gas", "ball"


def load_rig_params(overrides: Iterable[str] | Mapping[str, Any] | None = None,
                    name: str | Path = "rotor") -> Params:
    return load(name, overrides)


def nominal_gas_coefficients(p: Params):
    g = p.section("gas_bearing.nominal")
    K = np.array([[g.float("kxx"), g.float("kxy")], [g.float("kyx"), g.float("kyy")]])
    D = np.array([[g.float("dxx"), g.float("dxy")], [g.float("dyx"), g.float("dyy")]])
    return K, D


def build_rig(params: Params | RigConfig | None = None, overrides=None, *, gas_K=None, gas_D=None,
              gas_bearing: Bearing | None = None) -> RotorModel:
    """The rig's :class:`RotorModel` from ``rotor.yaml`` (``params``, default the
    file with ``overrides``, read into a :class:`RigConfig` here) or from a
    :class:`RigConfig`. The gas bearing is, in order of precedence,
    ``gas_bearing`` (any :class:`Bearing`, e.g. a table from the MRE model; its
    ``node`` is forced to the rig's), ``gas_K``/``gas_D`` (2x2, N/m and N s/m), or
    the nominal coefficients of ``rotor.yaml``."""
    if isinstance(params, RigConfig):
        if overrides:
            raise TypeError("build_rig: overrides apply to a parameter file, not to a RigConfig")
        c = params
    else:
        p = params if params is not None else load_rig_params(overrides)
        if params is not None and overrides:
            p = p.with_overrides(overrides)
        c = RigConfig.from_params(p)
    et = c.elements
    d = c.disc
    disc, thick = annular_disc(d.node, d.mass, d.od, d.bore, d.rho)
    ball = LinearBearing.isotropic(c.ball_bearing_node, c.ball_k, c.ball_c, BALL)
    gnode = c.gas_bearing_node
    if gas_bearing is not None:
        gas = gas_bearing
        gas.node = gnode
        gas.name = GAS
    else:
        gas = LinearBearing(gnode, c.gas_K if gas_K is None else gas_K,
                            c.gas_D if gas_D is None else gas_D, GAS)
    supports = []
    if c.support is not None:
        supports.append(BearingSupport(GAS, c.support.mass, c.support.k, c.support.c))
    model = RotorModel(et.L, et.od, et.E, et.G, et.rho, et.nu,
                       discs=[disc], bearings=[gas, ball], supports=supports,
                       shear=c.shear, rotary=c.rotary, shaft_gyro=c.shaft_gyro, name="agb_rig")
    model.meta = {"disc_node": d.node, "gas_bearing_node": gnode, "ball_bearing_node": c.ball_bearing_node,
                  "sensor_node": c.sensor_node, "disc_thickness": thick, "disc": disc,
                  "gravity": c.gravity, "sections": et.name,
                  "params_digest": c.digest, "source": c.source}
    return model


def with_gas_bearing(model: RotorModel, K=None, D=None, bearing: Bearing | None = None):
    """Bearings list of ``model`` with the gas bearing replaced (pass to ``modal``,
    ``campbell``, ``unbalance_response`` as ``bearings=``)."""
    gnode = model.meta["gas_bearing_node"]
    new = bearing if bearing is not None else LinearBearing(
        gnode, np.zeros((2, 2)) if K is None else K, np.zeros((2, 2)) if D is None else D, GAS)
    new.node = gnode
    return [new if b.name == GAS else b for b in model.bearings]


def gravity_force(model: RotorModel) -> np.ndarray:
    """Consistent gravity load vector (N, N m) along +X (X points down)."""
    g = model.meta.get("gravity", 9.81)
    f = np.zeros(model.ndof)
    # consistent nodal loads of a uniform distributed load w on each element (EB shape functions)
    w = model.rho * np.pi / 4 * (model.od ** 2 - model.idia ** 2) * g
    L = model.lengths
    for e in range(model.ne):
        f[4 * e] += w[e] * L[e] / 2
        f[4 * (e + 1)] += w[e] * L[e] / 2
        # moments about +Y from a +X load: theta_y = dx/dz, so M_y = +w L^2/12 at node 1, -... at node 2
        f[4 * e + 3] += w[e] * L[e] ** 2 / 12
        f[4 * (e + 1) + 3] -= w[e] * L[e] ** 2 / 12
    for d in model.discs:
        f[4 * d.node] += d.m * g
    return f


def gas_bearing_static_load(model: RotorModel | Params | None = None, *,
                            method: str = "fe") -> float:
    """Vertical static load (N) that the gas film must carry: the gas-bearing share of
    the weight of shaft + disc. The two bearings exert no moment (self-aligning
    ball bearing; a short gas bearing with no tilt stiffness in this model), so the
    share is statically determinate: ``W_gb = sum m_i g (z_bb - z_i)/(z_bb - z_gb)``
    (``method="statics"``). ``method="fe"`` solves the FE statics with both bearings
    stiff and returns the reaction at the gas bearing (same value; a check).
    The film force on the journal points along -X (up)."""
    if model is None or isinstance(model, Params):
        model = build_rig(model)
    zgb = model.z[model.meta["gas_bearing_node"]]
    zbb = model.z[model.meta["ball_bearing_node"]]
    g = model.meta.get("gravity", 9.81)
    if method == "statics":
        me = model.rho * np.pi / 4 * (model.od ** 2 - model.idia ** 2) * model.lengths
        zc = 0.5 * (model.z[:-1] + model.z[1:])
        mom = np.sum(me * g * (zbb - zc)) + sum(d.m * g * (zbb - model.z[d.node])
                                                 for d in model.discs)
        return float(mom / (zbb - zgb))
    k = 1e9
    stiff = [LinearBearing.isotropic(b.node, k, 0.0, b.name) for b in model.bearings]
    Kb, _ = model.bearing_matrices(0.0, None, stiff)
    q = np.linalg.solve(model.K_shaft + Kb, gravity_force(model))
    h = model.housing_dofs(GAS)
    qh = 0.0 if h is None else q[h.start]
    return float(k * (q[4 * model.meta["gas_bearing_node"]] - qh))


def state_space(model: RotorModel, Omega: float = 0.0, gas_K=None, gas_D=None, *,
                Bstar=None, bearings=None):
    """Linear state space of the full model, ``z = [q, q']`` (2 x 72 = 144 states):

        z' = A z + B u,   y = C z

    * ``A = [[0, I], [-M^-1 K, -M^-1 (D + Omega G)]]`` with the gas bearing's 2x2
      ``gas_K``, ``gas_D`` (default: the model's own gas bearing at ``Omega``,
      synchronous) and the ball bearing;
    * ``u = [F_x, F_y]`` actuator force (N) on the journal at the gas-bearing node
      (rows 24-25 of q, J4 eq. 16), its reaction on the housing if the bearing has
      a flexible support; with ``Bstar`` (2x2, N/V, thesis eq. 3.21)
      ``u = [u_x, u_y]`` in volts and ``B = [0; M^-1 B*]``;
    * ``y = [x, y]`` of the disc/sensor node (DOFs 4-5, J4 eq. 19), metres.
    """
    if bearings is None and (gas_K is not None or gas_D is not None):
        bearings = with_gas_bearing(model, gas_K, gas_D)
    A = model.state_matrix(Omega, None, bearings)
    n = model.ndof
    g = model.meta["gas_bearing_node"]
    s = model.meta["sensor_node"]
    Bf = model.bearing_input(GAS, g)      # journal +1, housing -1 (if flexibly supported)
    if Bstar is not None:
        Bf = Bf @ np.asarray(Bstar, float).reshape(2, 2)
    B = np.zeros((2 * n, 2))
    B[n:] = model.Minv @ Bf
    C = np.zeros((2, 2 * n))
    C[0, 4 * s] = 1.0
    C[1, 4 * s + 1] = 1.0
    return A, B, C
