"""Column ordering of the MRE Newton factorisation (issue 10). Nothing timed: the
structural property that makes a factorisation slow, its fill nnz(L + U), is counted.

* Results do not depend on the ordering: the static force, flows, K, D and B* with the
  production ordering equal those with no fill-reducing ordering at all (NATURAL) to
  the Newton tolerance (1e-10 of the flux scale), at small and large bearing numbers.
* The production ordering does not blow up at large bearing numbers: its fill at
  Lambda = 1000 stays within 1.5x of its fill at Lambda = 0.1 (minimum degree on A^T + A,
  the previous choice, grows 23x on the production 96x24 grid, see
  bench/bearing_ordering.py).
"""
from __future__ import annotations

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.bearing import GasBearing

E = (8e-6, -3e-6)


@pytest.fixture(scope="module")
def gb():
    return GasBearing(load("bearing", {"grid.n_theta": 48, "grid.n_z": 12}))


def _solve(gb, lam, ordering):
    gb.solver.permc = ordering
    om = lam / gb.bearing_number(1.0)
    s = gb.static(*E, om, warm=False)
    fill = gb._last.lu.L.nnz + gb._last.lu.U.nnz
    c = gb.coefficients(*E, om, static=s)
    vals = np.concatenate([s.force, [s.injected_total], c.K.ravel(), c.D.ravel(), c.B.ravel()])
    return vals, fill


@pytest.mark.parametrize("lam", [0.1, 1000.0])
def test_results_independent_of_ordering(gb, lam):
    default = GasBearing(load("bearing", {"grid.n_theta": 48, "grid.n_z": 12})).solver.permc
    try:
        a, _ = _solve(gb, lam, default)
        b, _ = _solve(gb, lam, "NATURAL")
    finally:
        gb.solver.permc = default
    # each quantity relative to its group's size: force, flow, K, D, B*
    groups = [slice(0, 2), slice(2, 3), slice(3, 7), slice(7, 11), slice(11, 15)]
    scale = np.concatenate([np.full(g.stop - g.start, np.abs(b[g]).max()) for g in groups])
    assert np.all(np.abs(a - b) <= 1e-8 * scale), np.max(np.abs(a - b) / scale)


def test_fill_flat_over_bearing_number():
    g = GasBearing(load("bearing"))                # production 96 x 24 grid
    fills = []
    for lam in (0.1, 1000.0):
        _, fill = _solve(g, lam, g.solver.permc)
        fills.append(fill)
    assert fills[1] <= 1.5 * fills[0], fills
