"""Piezo valve core (pure numpy): hysteresis calibration, local PD loop,
differential pairing and bad-input handling (thesis §2.2.4.2, Fig. 2.9)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import ParamError, load
from agb_plant_sim.piezo_valve import (
    DiscretePD,
    FourValves,
    PiezoStacks,
    PIHysteresis,
    ValveParams,
    hysteresis_width,
    literal_pd_matrix,
    staircase_levels,
    staircase_response,
)


@pytest.fixture(scope="module")
def prm():
    return ValveParams.from_params(load("valve"))


def test_yaml_matches_defaults(prm):
    # the dataclass defaults and the shipped YAML describe the same valve;
    # N is written to 8 significant digits in the YAML (kp/|kd| = 97.3262032...)
    a, b = prm.__dict__, ValveParams().__dict__
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == (pytest.approx(b[k], rel=1e-8) if isinstance(b[k], float) else b[k]), k


def test_open_loop_staircase_width_and_stroke(prm):
    r = staircase_response(prm, closed_loop=False, step_v=1.0, dwell=0.01)
    w = hysteresis_width(r["levels"], r["settled"], prm.travel)
    # issue 5: 15 +/- 2 % (thesis "approx. 15 %"); the calibration is exact, so
    # 1e-9 absolute would do, the band is what is asserted
    assert abs(w - 0.15) <= 0.02
    up = r["settled"][: (r["levels"].size + 1) // 2]
    # 45 um at 10 V and 0 at 0 V (loop closes at both ends); 1e-12 m is
    # rounding of a sum of ~10 products of 1e-6-sized numbers
    assert up[-1] == pytest.approx(45e-6, abs=1e-12)
    assert r["settled"][0] == pytest.approx(0.0, abs=1e-12)
    assert r["settled"][-1] == pytest.approx(0.0, abs=1e-12)
    # descending branch above ascending (counter-clockwise loop, as measured)
    down = r["settled"][(r["levels"].size - 1) // 2:][::-1]
    assert np.all(down - up >= -1e-12)


def test_width_is_rate_independent_and_resolution_robust(prm):
    # rate independence: the settled staircase does not depend on the dwell
    a = staircase_response(prm, False, 1.0, dwell=0.002)["settled"]
    b = staircase_response(prm, False, 1.0, dwell=0.05)["settled"]
    assert np.allclose(a, b, atol=1e-15, rtol=0)
    # a finer staircase (0.5 V) sees the same maximum width (it sits at 5 V);
    # 0.5 % of travel allows for the coarser grid missing the exact peak
    r = staircase_response(prm, False, 0.5, dwell=0.002)
    assert hysteresis_width(r["levels"], r["settled"], prm.travel) == pytest.approx(0.15, abs=0.005)


def test_calibration_follows_width_parameter():
    for frac in (0.05, 0.15, 0.2):
        p = ValveParams(width_fraction=frac)
        r = staircase_response(p, False, 1.0, dwell=0.002)
        # exact closed-form calibration: 1e-9 is float rounding
        assert hysteresis_width(r["levels"], r["settled"], p.travel) == pytest.approx(frac, abs=1e-9)


def test_closed_loop_removes_hysteresis(prm):
    r = staircase_response(prm, closed_loop=True, step_v=1.0, dwell=0.05)
    w = hysteresis_width(r["levels"], r["settled"], prm.travel)
    # issue 5: under 2 %; theory: residual ~ 15 % / (1 + KP) = 0.78 %
    assert w < 0.02
    # static accuracy with the reference fed forward: every settled point within
    # 2 % of travel of the 45 um/10 V line (same bound as the width)
    ideal = r["levels"] * prm.travel / prm.u_max
    assert np.max(np.abs(r["settled"] - ideal)) < 0.02 * prm.travel
    # full command closes the injector: 10 V -> full extension (1 nm of 45 um)
    assert r["settled"][r["levels"].argmax()] == pytest.approx(prm.travel, abs=1e-9)


def test_literal_pd_is_unstable():
    # v_k = KP e_k + KD (e_k - e_{k-1})/Ts at Ts = 0.2 ms with the one-sample
    # delay: product of the poles is |KD|/Ts = 935 -> far outside the unit circle
    lam = np.abs(np.linalg.eigvals(literal_pd_matrix(18.2, -0.187, 2e-4)))
    assert lam.max() > 100
    # and no sample rate rescues the unfiltered form (KP alone gives |z| ~ 18)
    for ts in (1e-5, 1e-4, 1e-3, 1e-2, 1e-1):
        assert np.abs(np.linalg.eigvals(literal_pd_matrix(18.2, -0.187, ts))).max() > 1


def test_filtered_pd_poles_inside_unit_circle(prm):
    pd = DiscretePD(prm.kp, prm.kd, prm.derivative_filter, prm.sample_time)
    assert prm.sample_time == pytest.approx(2e-4)  # the chosen (thesis) rate is what is tested
    g_lo, g_hi = PIHysteresis(prm).slope_range
    # slopes the PI model can present: a0 after a reversal ... 1 + width mid-branch
    # closed form: a0 = 0.6045 (printed to 4 digits, hence 1e-3); steepest = 1 + 0.15 exactly
    assert g_lo == pytest.approx(0.6045, abs=1e-3) and g_hi == pytest.approx(1.15, abs=1e-9)
    worst = max(np.abs(pd.poles(g)).max() for g in np.linspace(g_lo, g_hi, 50))
    # 0.70 leaves margin: computed 0.64 at g = 1.15 (det A = 0.354 g)
    assert worst < 0.70
    # gain margin: stable up to g = 1/(Ts N KP) = 2.82, i.e. > 2x the steepest branch
    assert np.abs(pd.poles(2.7)).max() < 1
    assert np.abs(pd.poles(2.9)).max() > 1
    # the form only works for Ts below |KD|/(g KP^2) = 0.49 ms at g = 1.15
    slow = DiscretePD(prm.kp, prm.kd, prm.derivative_filter, 6e-4)
    assert np.abs(slow.poles(g_hi)).max() > 1


def test_simulink_default_filter_is_marginal(prm):
    # for the record: N = 100 1/s (Simulink default) is stable at 0.2 ms only up
    # to g = 1/(0.5 + 0.364) = 1.157, barely above the steepest PI branch
    pd = DiscretePD(prm.kp, prm.kd, 100.0, prm.sample_time)
    assert np.abs(pd.poles(1.15)).max() < 1 < np.abs(pd.poles(1.17)).max()


@pytest.mark.parametrize("v0,v1", [(0.0, 10.0), (10.0, 0.0), (0.0, 5.0), (5.0, 5.5),
                                   (2.0, 8.0), (9.0, 1.0)])
def test_pd_step_commands_settle(prm, v0, v1):
    st = PiezoStacks(ValveParams(**{**prm.__dict__, "settle_steps": 0}), 1)
    st.reset(v0)
    for _ in range(250):                       # 50 ms at v0
        st.step(np.array([v0]))
    pos = np.array([st.step(np.array([v1]))[0] for _ in range(250)])   # 50 ms at v1
    assert np.all(np.isfinite(pos))
    target = v1 * prm.travel / prm.u_max
    # settled within 2 % of travel (the hysteresis bound of the issue) after 10 ms
    # (closed-loop |z| <= 0.64 per 0.2 ms: 50 samples shrink an error by 1e-9)
    assert np.max(np.abs(pos[50:] - target)) < 0.02 * prm.travel
    # and the tail is still: no limit cycle (< 1 nm peak-to-peak over the last 10 ms)
    assert np.ptp(pos[-50:]) < 1e-9


def test_pd_stable_with_stack_resonance(prm):
    # optional 10 kHz second-order stack (damping 0.1 assumed): still settles,
    # because the lag controller has |C| = 0.18 at Nyquist
    p = ValveParams(**{**prm.__dict__, "dynamics": "second_order", "settle_steps": 0})
    st = PiezoStacks(p, 1)
    st.reset(0.0)
    pos = np.array([st.step(np.array([7.0]))[0] for _ in range(500)])
    assert np.all(np.isfinite(pos))
    assert abs(pos[-1] - 7.0 * p.travel / p.u_max) < 0.02 * p.travel
    assert np.ptp(pos[-50:]) < 1e-9


def test_pairing_signs_and_order(prm):
    v = FourValves(prm)
    s0 = v.step(0.0, 0.0)
    assert np.allclose(s0.command, prm.bias)
    for _ in range(100):
        s = v.step(2.0, -1.0)
    # bottom, top, left, right = bias + ux, bias - ux, bias + uy, bias - uy
    # exact sums of small binary fractions: allclose's default 1e-8 is ample
    assert np.allclose(s.command, [7.0, 3.0, 4.0, 6.0])
    assert not s.saturated.any()
    # positive ux closes the bottom injector (larger extension, smaller gap)
    # and opens the top one: the film then pushes the journal toward +X
    assert s.gap[0] < s0.gap[0] and s.gap[1] > s0.gap[1]
    # negative uy opens the left and closes the right
    assert s.gap[2] > s0.gap[2] and s.gap[3] < s0.gap[3]
    # gap + extension = 45 um; u_eff = 10 V * extension/travel, follows the
    # command within the closed-loop residual (2 % of 10 V)
    # (1e-15 m: one rounding of a 45e-6 subtraction; u_eff is the same formula)
    assert np.allclose(s.gap + s.position, prm.gap0, atol=1e-15)
    assert np.allclose(s.u_eff, 10.0 * s.position / prm.travel)
    assert np.max(np.abs(s.u_eff - s.command)) < 0.2


def test_saturation_flags_and_full_closing(prm):
    v = FourValves(prm)
    for _ in range(100):
        s = v.step(7.0, -5.0)
    assert np.allclose(s.command, [10.0, 0.0, 0.0, 10.0])
    assert s.saturated.tolist() == [True, True, False, False]  # 12, -2 clamped; 0, 10 are in range
    # commanded 10 V closes the gap (1 nm), 0 V leaves it open
    assert s.gap[0] == pytest.approx(0.0, abs=1e-9) and s.gap[1] == pytest.approx(prm.gap0, abs=1e-9)


def test_bad_inputs_rejected_and_held(prm):
    v = FourValves(prm)
    good = v.step(1.5, -0.5)
    bad = [(math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan), ("x", 1.0), (None, 0.0)]
    for ux, uy in bad:
        s = v.step(ux, uy)
        assert s.rejected
        assert (s.ux, s.uy) == (1.5, -0.5)
        assert np.allclose(s.command, good.command)
    assert v.rejected_commands == len(bad)
    # huge finite values are accepted, clamped and flagged; the state stays finite
    for ux, uy in [(1e308, -1e308), (-1.7e308, 1e300), (1e6, 0.0)]:
        s = v.step(ux, uy)
        assert not s.rejected and s.saturated.any()
        for arr in (s.position, s.gap, s.voltage, s.command, s.u_eff):
            assert np.all(np.isfinite(arr))
        assert np.all((s.command >= 0) & (s.command <= 10))
        assert np.all((s.voltage >= 0) & (s.voltage <= 10))
    assert v.rejected_commands == len(bad)


def test_param_errors():
    with pytest.raises(ParamError):
        ValveParams.from_params(load("valve", {"pd.sample_time": -1.0}))
    with pytest.raises(ParamError):
        ValveParams.from_params(load("valve", {"hysteresis.model": "bouc_wen"}))
    with pytest.raises(ParamError):
        ValveParams.from_params(load("valve", {"pairing.order": ["top", "bottom", "left", "right"]}))
    with pytest.raises(ValueError):
        PIHysteresis(ValveParams(width_fraction=0.45, max_threshold=2.5))  # non-monotone


def test_staircase_levels():
    lv = staircase_levels(10.0, 1.0)
    assert lv.tolist() == list(range(11)) + list(range(9, -1, -1))


def test_cli_valve_loop(tmp_path, capsys):
    cli = pytest.importorskip("agb_tools.cli")
    assert cli.main(["valve", "loop", "--out", str(tmp_path), "--dwell", "0.01"]) == 0
    text = capsys.readouterr().out
    assert "open loop" in text and "with PD" in text
    assert (tmp_path / "valve_hysteresis.png").stat().st_size > 10_000   # a real figure, not an empty file
    res = cli.build_parser().parse_args(["valve", "loop", "--no-plot", "--dwell", "0.01"])
    data = res.func(res).data
    assert abs(data["width_open_loop"] - 0.15) <= 0.02 and data["width_closed_loop"] < 0.02
    assert data["pd"]["max_pole_magnitude"] < 1 < data["pd"]["literal_pd_max_pole_magnitude"]
