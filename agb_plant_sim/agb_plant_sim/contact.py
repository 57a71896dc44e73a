"""Touchdown: contact of the journal with the bronze sleeve, with rub (Coulomb friction).

The journal centre at e = (eX, eY) [m] touches the sleeve when |e| reaches the
contact radius ``c`` (the bearing clearance). With the penetration
``delta = |e| - c``, the outward normal ``n = e / |e|`` and the tangent
``t = (-n_Y, n_X)`` (the direction in which the journal surface moves at the
contact point for positive speed, theta from +X toward +Y):

    N = max(0, k delta + d d(delta)/dt)                     (Kelvin-Voigt, no adhesion)
    F = -N n - mu N tanh(v_slip / v_reg) t,   v_slip = v.t + Omega R

on the journal [N]: ``v_slip`` is the sliding speed of the journal surface
over the sleeve, the friction opposes it (rub), ``v_reg`` regularises the
sign at zero slip (a journal at rest pressed on the sleeve). The friction
torque on the shaft is reported but does not slow the rotor: the plant's
speed is imposed by the drive.

Values and provenance: ``plant.yaml`` ``fe_nonlinear.contact``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["SleeveContact", "line_contact_stiffness"]


def line_contact_stiffness(load: float, length: float, r_journal: float, r_bore: float,
                           e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Secant stiffness load / approach [N/m] of a cylinder (radius ``r_journal``,
    modulus ``e1``, Poisson ``nu1``) pressed into a conforming bore (``r_bore`` >
    r_journal; ``e2``, ``nu2``) over ``length``, from Hertz line contact (Johnson,
    Contact Mechanics, 1985, ch. 4-5):

        1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2,   R = r1 r2 / (r2 - r1)  (conformal),
        b = sqrt(4 P R / (pi E*)),   delta = (2 P / (pi E*)) (ln(4 r1 / b) - 1/2),   P = load / length,

    the approach measured to a depth of the order of the journal radius (a 2D
    contact has no finite approach without such a reference length)."""
    if not (load > 0 and length > 0 and r_bore > r_journal > 0):
        raise ValueError("line contact needs load > 0, length > 0 and r_bore > r_journal > 0")
    estar = 1.0 / ((1 - nu1 ** 2) / e1 + (1 - nu2 ** 2) / e2)
    R = r_journal * r_bore / (r_bore - r_journal)
    P = load / length
    b = math.sqrt(4 * P * R / (math.pi * estar))
    delta = 2 * P / (math.pi * estar) * (math.log(4 * r_journal / b) - 0.5)
    return load / delta


@dataclass
class SleeveContact:
    """Penalty contact of journal and sleeve. ``radius`` = contact radius c [m]
    (journal centre displacement at first touch), ``stiffness`` k [N/m],
    ``damping`` d [N s/m], ``friction`` mu [-], ``journal_radius`` R [m],
    ``slip_regularisation`` v_reg [m/s]."""
    radius: float
    stiffness: float
    damping: float
    friction: float
    journal_radius: float
    slip_regularisation: float

    def __post_init__(self) -> None:
        for k in ("radius", "stiffness", "journal_radius", "slip_regularisation"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"contact {k} must be finite and positive, got {v}")
        for k in ("damping", "friction"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"contact {k} must be finite and non-negative, got {v}")

    def force(self, e: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(F (2,), dF/d[e, v] (2, 4), normal force N, friction force -mu N tanh) on the
        journal at position ``e`` [m], velocity ``v`` [m/s], speed ``omega`` [rad/s]."""
        out = self.force_scalar(float(e[0]), float(e[1]), float(v[0]), float(v[1]), float(omega))
        if out is None:
            return np.zeros(2), np.zeros((2, 4)), 0.0, 0.0
        fx, fy, J, N, fr = out
        return np.array([fx, fy]), np.array(J).reshape(2, 4), N, fr

    def force_scalar(self, ex: float, ey: float, vx: float, vy: float,
                     omega: float) -> tuple[float, float, list[float], float, float] | None:
        """Scalar form of :meth:`force`: None without contact, else (Fx, Fy, J as a
        flat row-major list of 8, N, friction)."""
        r = math.hypot(ex, ey)
        delta = r - self.radius
        if delta <= 0.0:
            return None
        nx, ny = ex / r, ey / r
        tx, ty = -ny, nx
        vn = nx * vx + ny * vy
        N = self.stiffness * delta + self.damping * vn
        if N <= 0.0:                                   # separating faster than the spring pushes
            return None
        vt = tx * vx + ty * vy
        vs = vt + omega * self.journal_radius
        th = math.tanh(vs / self.slip_regularisation)
        mu = self.friction
        fr = -mu * N * th
        Fx, Fy = -N * nx + fr * tx, -N * ny + fr * ty
        # dn/de = t t^T / r, dt/de = -n t^T / r; dvn/de = (dn/de)^T v = t (t.v) / r, dvt/de = -t (n.v) / r
        k, d, reg = self.stiffness, self.damping, self.slip_regularisation
        dN_dex = k * nx + d * tx * vt / r
        dN_dey = k * ny + d * ty * vt / r
        dN_dvx, dN_dvy = d * nx, d * ny
        g = (1.0 - th * th) / reg
        dvs_dex, dvs_dey = -tx * vn / r, -ty * vn / r
        dvs_dvx, dvs_dvy = tx, ty
        # F = -N n - mu N th t
        dfr_dex = -mu * (dN_dex * th + N * g * dvs_dex)
        dfr_dey = -mu * (dN_dey * th + N * g * dvs_dey)
        dfr_dvx = -mu * (dN_dvx * th + N * g * dvs_dvx)
        dfr_dvy = -mu * (dN_dvy * th + N * g * dvs_dvy)
        # dn/dex = tx t / r ; dt/dex = -tx n / r  (component j of the derivative w.r.t. e_j uses t_j)
        Jxex = -dN_dex * nx - N * tx * tx / r + dfr_dex * tx - fr * tx * nx / r
        Jxey = -dN_dey * nx - N * ty * tx / r + dfr_dey * tx - fr * ty * nx / r
        Jyex = -dN_dex * ny - N * tx * ty / r + dfr_dex * ty - fr * tx * ny / r
        Jyey = -dN_dey * ny - N * ty * ty / r + dfr_dey * ty - fr * ty * ny / r
        Jxvx = -dN_dvx * nx + dfr_dvx * tx
        Jxvy = -dN_dvy * nx + dfr_dvy * tx
        Jyvx = -dN_dvx * ny + dfr_dvx * ty
        Jyvy = -dN_dvy * ny + dfr_dvy * ty
        return Fx, Fy, [Jxex, Jxey, Jxvx, Jxvy, Jyex, Jyey, Jyvx, Jyvy], N, fr
