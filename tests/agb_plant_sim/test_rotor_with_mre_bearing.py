"""Rotor FE model with the MRE gas bearing's coefficients (issue 3, last "must show"):
7 bar, 5 V on all four injectors, 3,000 rpm (inside the 2-5 krpm of thesis Fig. 4.2),
journal at its static equilibrium under the gas-bearing share of the rotor weight
computed by the rotor model (rig.gas_bearing_static_load, 35.2 N).

History: at the nominal clearance h0 = 25 um, linear valve law and rigid housing (the
thesis' own model) the bearing model gave K ~ 15.7/16.0e6 N/m and the pair sat at
~169/176 Hz; the 36 um effective clearance of the first calibration (set `previous`)
gave ~147/154 Hz. The calibration in force (config/calibration.yaml `fitted`: 25 um,
valve law n = 2.09, housing support 8.64/6.24 MN/m, 1160 N s/m) gives 127.7/138.3 Hz,
zeta 0.041/0.027 at this point -- inside Fig. 4.2's measured 120-155 Hz band (a
training row), the forward mode within 5 % of J2's 140 Hz, the backward one 6.4 % above
J2's 120 Hz. Those two J2 numbers are THEORETICAL values of the thesis' model at an
operating point J2 does not state (its Fig. 13 shows the model's first forward mode at
113.2 Hz), so that comparison is a strict xfail. What must hold regardless is checked
strictly: backward below forward, the film taking part, and below the pinned limit
(both bearings rigid: 187 Hz) that any finite film stiffness must respect.
"""
from __future__ import annotations

import numpy as np
import pytest

bearing = pytest.importorskip("agb_plant_sim.bearing")

from agb_plant_sim.rotor import modal  # noqa: E402
from agb_plant_sim.rotor.modal import undamped_frequencies  # noqa: E402
from agb_plant_sim.rotor.rig import build_rig, gas_bearing_static_load, with_gas_bearing  # noqa: E402

RPM = np.pi / 30


@pytest.fixture(scope="module")
def coupled():
    rig = build_rig()
    W = gas_bearing_static_load(rig)
    gb = bearing.GasBearing(overrides={"injection.supply_pressure": 7.0e5})
    Om = 3000 * RPM
    eq = gb.equilibrium(load_x=W, omega=Om, voltages=5.0)
    c = gb.coefficients(eq.eX, eq.eY, Om, voltages=5.0)
    r = modal(rig, Om, bearings=with_gas_bearing(rig, c.K, c.D), n_modes=4)
    return rig, c, r


def test_mre_bearing_first_pair_is_physical(coupled):
    rig, c, r = coupled
    assert r.direction[:2] == ["B", "F"]
    assert r.freq_hz[0] < r.freq_hz[1]
    g = 4 * rig.meta["gas_bearing_node"]
    h = rig.housing_dofs("gas")
    for i in (0, 1):
        q = r.shapes[:, i]
        dq = q[g:g + 2] - (q[h] if h is not None else 0.0)     # the film spans journal - housing
        Ug = np.real(np.conj(dq) @ (0.5 * (c.K + c.K.T)) @ dq)
        Us = np.real(np.conj(q) @ rig.K_shaft @ q)            # shaft (+ the housing's support)
        # measured: ~17 % of the strain energy in the film at the nominal rigid model,
        # ~45 % with the 36 um effective clearance, 65-70 % at k = 3-4e6 N/m: the pair
        # is a mixed bearing/span mode. Only require that the film takes part.
        assert Ug / (Ug + Us) > 0.05
    pinned = undamped_frequencies(rig, [g, g + 1, 60, 61])[0]
    assert r.freq_hz[1] < pinned             # rigid-journal limit (187 Hz)


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="backward 127.7 Hz vs J2's theoretical 120 Hz +-5 % (forward 138.3 Hz "
                   "inside 140 +-5 %), 7 bar / 5 V / 3 krpm with the calibration in force: J2's 0 V measured band "
                   "(122-134 Hz, a training row) and Fig. 4.2's 5 V band put the rig's backward mode above "
                   "J2's theoretical value (operating point not stated)")
def test_mre_bearing_pair_vs_thesis_120_140_hz(coupled):
    _, _, r = coupled
    # J2 reports model-vs-experiment agreement within 5 %: use that as the tolerance.
    assert r.freq_hz[0] == pytest.approx(120, rel=0.05)
    assert r.freq_hz[1] == pytest.approx(140, rel=0.05)
