"""One sample of a speed-scheduled sampled linear model (the hot path of ``fe_linear`` and ``fe_reduced``).

The models keep one operator ``S_j`` (m x k) per grid speed j acting on
x = [state (k - 4), f_journal (2), f_disc (2)] and the injectors' force
sensitivity ``B_j`` (2 x 4, N/V). At a speed in the bracket [j = i, i + 1] with
weight w (0 at grid point i) one sample is

    f_journal = ((1 - w) B_i + w B_{i+1}) (u_eff - bias)
    y         = (1 - w) S_i x + w S_{i+1} x          (w = 0: y = S_i x)
    state     <- y[:k - 4]

exactly the blend ``fe_plant.FELinearPlant`` has always stepped (Ad z + Ed f per
bracket, one speed-blended actuator force). :class:`ScheduledStep` does it into
preallocated buffers: the two brackets' operators are adjacent in the (ns, m, k)
table, so ``S[i:i+2]`` is one (2m x k) matrix and a sample is one BLAS product
plus three in-place ufuncs (no temporaries). The sums are grouped differently
from the former ``Ad @ z + Ed @ f``, so results agree to round-off (about 1e-16
relative), not bit for bit (``tests/agb_plant_sim/test_scheduled_step.py``).

Compiled path (optional): with numba importable (``pip install agb[fast]``, which
``scripts/setup.sh`` installs) the whole sample is one call of a compiled kernel
(:func:`agb_common.jit.compiled`, cached on disk): both brackets' rows summed in one
pass over x (reassociation allowed, so the sums vectorise: as fast as the BLAS
product, the force, blend and copies without numpy's per-call overhead). Checked
against the numpy path to 1e-12 per step. ``AGB_NUMBA=0`` (or ``compiled=False``) selects
the numpy path; it is also the path when numba is not installed.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from agb_common import jit

__all__ = ["ScheduledStep"]


def _kernel_py(S, B, i, w, u, bias, fd, x, acc):
    """One sample, compiled by numba (see the module doc)."""
    k = x.shape[0]
    m = S.shape[1]
    v = 1.0 - w
    for r in range(2):
        f = 0.0
        for c in range(4):
            b = B[i, r, c] if w == 0.0 else v * B[i, r, c] + w * B[i + 1, r, c]
            f += b * (u[c] - bias)
        x[k - 4 + r] = f
    x[k - 2] = fd[0]
    x[k - 1] = fd[1]
    if w == 0.0:
        for r in range(m):
            s0 = 0.0
            for c in range(k):
                s0 += S[i, r, c] * x[c]
            acc[r] = s0
    else:
        for r in range(m):                 # both brackets' rows in one pass over x
            s0 = 0.0
            s1 = 0.0
            for c in range(k):
                xc = x[c]
                s0 += S[i, r, c] * xc
                s1 += S[i + 1, r, c] * xc
            acc[r] = v * s0 + w * s1
    for r in range(k - 4):
        x[r] = acc[r]


class ScheduledStep:
    """Preallocated speed-blended step of ``S`` (ns, m, k) with actuator table ``B`` (ns, 2, 4).

    ``x`` (k,) is the operand [state, f_journal, f_disc] (its first k - 4 entries
    are the state, updated in place by :meth:`step`), ``y`` (m,) the last result,
    ``f_act`` (2,) the last actuator force [N].
    """

    def __init__(self, S: ArrayLike, B: ArrayLike, bias: float, compiled: bool | None = None) -> None:
        self.S = np.ascontiguousarray(S, dtype=float)
        self.B = np.ascontiguousarray(B, dtype=float)
        ns, m, k = self.S.shape
        if self.B.shape != (ns, 2, 4) or k < 5 or m < k - 4 or ns < 2:
            raise ValueError(f"need S (ns >= 2, m >= k - 4, k >= 5) and B (ns, 2, 4), got {self.S.shape}, {self.B.shape}")
        self.bias = float(bias)
        self.m, self.k, self.nx = m, k, k - 4
        self.x = np.zeros(k)
        self._buf = np.zeros(2 * m)
        self.y = self._buf[:m]                        # result of the last step (a view)
        self._Bw = np.zeros((2, 2, 4))                # blend of B: (1 - w) B_i, w B_{i+1}
        self._d = np.zeros(4)
        self.f_act = self.x[k - 4:k - 2]              # the actuator force of the last step (a view of x)
        kernel = jit.compiled(_kernel_py, "scheduled_step", required=compiled, reassociate=True)
        #: True when steps run the compiled kernel (numba), False on the numpy path
        self.compiled = kernel is not None
        if kernel is not None:
            self._kernel = kernel
            self.step = self._step_compiled                # type: ignore[method-assign]
            self._u4, self._fd2 = np.full(4, self.bias), np.zeros(2)
            # compile (or load from the cache) now, not in the first sample of a run:
            # with u = bias and f_disc = 0 the zero state stays exactly zero
            kernel(self.S, self.B, 0, 0.0, self._u4, self.bias, self._fd2, self.x, self._buf)

    def actuator_force(self, u_eff: ArrayLike, i: int, w: float) -> NDArray[np.float64]:
        """Film force on the journal [N] from the effective voltages ``u_eff`` [V]
        at bracket (i, w), written into ``x`` (and returned as a view)."""
        Bi = self.B[i]
        d = self._d
        np.subtract(u_eff, self.bias, out=d)
        if w == 0.0:
            np.dot(Bi, d, out=self.f_act)
        else:
            lo, hi = self._Bw
            np.multiply(Bi, 1 - w, out=lo)
            np.multiply(self.B[i + 1], w, out=hi)
            np.add(lo, hi, out=lo)                    # (1 - w) B_i + w B_{i+1}
            np.dot(lo, d, out=self.f_act)
        return self.f_act

    def step(self, u_eff: ArrayLike, f_disc: ArrayLike, i: int, w: float) -> NDArray[np.float64]:
        """One sample at bracket (i, w); returns ``y`` (a view, overwritten by the next step)."""
        self.actuator_force(u_eff, i, w)
        x, k, m, buf = self.x, self.k, self.m, self._buf
        x[k - 2:] = f_disc
        if w == 0.0:
            np.dot(self.S[i], x, out=buf[:m])
        else:
            np.dot(self.S[i:i + 2].reshape(2 * m, k), x, out=buf)
            lo, hi = buf[:m], buf[m:]
            np.multiply(lo, 1 - w, out=lo)
            np.multiply(hi, w, out=hi)
            np.add(lo, hi, out=lo)
        x[:self.nx] = buf[:self.nx]
        return self.y

    def step4(self, a: float, b: float, c: float, d: float, fx: float, fy: float, i: int, w: float) -> None:
        """:meth:`step` with ``u_eff = (a, b, c, d)`` and ``f_disc = (fx, fy)`` given as
        floats (the plant node's per-step path: no arrays made; the same result)."""
        if not self.compiled:
            self.step(np.array((a, b, c, d)), np.array((fx, fy)), i, w)
            return
        u, fd = self._u4, self._fd2
        u[0], u[1], u[2], u[3] = a, b, c, d
        fd[0], fd[1] = fx, fy
        self._kernel(self.S, self.B, i, w, u, self.bias, fd, self.x, self._buf)

    def _step_compiled(self, u_eff: ArrayLike, f_disc: ArrayLike, i: int, w: float) -> NDArray[np.float64]:
        # copied into own buffers: the kernel always sees the one array type it was compiled
        # for (a read-only or unaligned np.frombuffer view would otherwise compile another
        # specialisation in the middle of a run)
        u, fd = self._u4, self._fd2
        u[:] = u_eff
        fd[:] = f_disc
        self._kernel(self.S, self.B, int(i), float(w), u, self.bias, fd, self.x, self._buf)
        return self.y
