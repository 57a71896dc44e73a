"""Grey-box identification (agb_identification, J2/J3): the 2-DOF prediction
error fit, run-out / unbalance subtraction, and the identification of the FE
plant's first pair of modes against its own modal analysis. Pure numpy/scipy."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_identification.experiment import half_sine, impact_test, plant_modes
from agb_identification.grey_box import IdentificationError, ImpactRecord, identify, modes, simulate
from agb_identification.pipeline import identify_stream
from agb_identification.preprocess import amplitude_check, impact_window, subtract_reference

DT = 2e-4                                    # the rig's 5 kHz (plant.yaml step.dt)
# a rotor-like 2-DOF model: about 7 kg, 120 / 131 Hz, zeta 0.06, with gyroscopic
# (skew) damping and cross-coupled stiffness, so C and K are not symmetric
M_TRUE = np.array([[7.0, 0.3], [0.3, 6.5]])
C_TRUE = np.array([[700.0, 60.0], [-40.0, 650.0]])
K_TRUE = np.array([[4.0e6, 1.5e5], [-1.0e5, 4.4e6]])
PULSE = half_sine(50.0, 1e-3, DT)            # 1 ms plastic-tip hammer (identification.yaml)


def _records(M=M_TRUE, C=C_TRUE, K=K_TRUE, n=1000, pre=5):
    recs = []
    for d, name in ((0, "vertical"), (1, "horizontal")):
        f = np.zeros((n, 2))
        f[pre:pre + PULSE.size, d] = PULSE
        recs.append(ImpactRecord(f, simulate(M, C, K, f, DT), name))
    return recs


def test_simulate_is_the_exact_zoh_recursion():
    from agb_identification.grey_box import zoh
    f = _records()[0].force
    Ad, Bd = zoh(M_TRUE, C_TRUE, K_TRUE, DT)
    z, y = np.zeros(4), []
    for k in range(f.shape[0]):
        y.append(z[:2].copy())
        z = Ad @ z + Bd @ f[k]
    # modal-coordinate filtering vs the state recursion: same arithmetic up to rounding
    np.testing.assert_allclose(simulate(M_TRUE, C_TRUE, K_TRUE, f, DT), np.array(y),
                               rtol=0, atol=1e-9 * np.abs(y).max())


def test_exact_recovery_of_a_known_model():
    """Noise-free impacts of a model inside the model class: the PEM minimum is the
    true model (zero residual), and Gauss-Newton converges quadratically, so even with
    J2/J3's 1 % step criterion the last step leaves an error far below 1e-3."""
    res = identify(_records(), DT, omega=300.0)
    assert res.converged
    for est, true in ((res.M, M_TRUE), (res.C, C_TRUE), (res.K, K_TRUE)):
        # every entry, cross terms included, within 1e-3 of its own value (the brief)
        np.testing.assert_allclose(est, true, rtol=1e-3)
    _, fn, zeta, ratio, labels = modes(M_TRUE, C_TRUE, K_TRUE, 300.0)
    np.testing.assert_allclose(res.freq_hz, fn, rtol=1e-6)
    np.testing.assert_allclose(res.zeta, zeta, rtol=1e-4)
    assert res.whirl == labels == ["backward", "forward"]
    assert res.fit_quality > 99.99
    assert res.iterations <= 10


def test_initial_guess_is_decoupled_peak_picking():
    res = identify(_records(), DT)
    M0, C0, K0 = (res.initial[k] for k in "MCK")
    for A in (M0, C0, K0):
        assert A[0, 1] == A[1, 0] == 0.0                    # cross terms zero (J2/J3)
    info = res.initial["modes"]
    # peak of |H| on a zero-padded FFT: within the resolution / coupling shift of 1 %
    fx = info["x"]["freq_hz"]
    assert fx == pytest.approx(res.freq_hz[0], rel=0.01)
    assert res.whirl == ["", ""]                            # omega = 0: no whirl direction


def test_noise_robustness():
    """Probe noise of 2 % of the peak response (0.1 um on 5 um, an eddy-current probe
    with a few tens of nm of noise is better than this). Over 20 seeds (observed) the
    fn error has a standard deviation of 0.05 % (worst 0.13 %) and the zeta error 0.6 %
    (worst 1.2 %); the 1 % / 10 % tolerances are 7-8x the worst case (> 15 standard
    deviations), so three seeds cannot fail by chance, and are the accuracies J2 needs
    (its theory-experiment agreement is 5 % in frequency)."""
    rng = np.random.default_rng(7)
    _, fn, zeta, _, _ = modes(M_TRUE, C_TRUE, K_TRUE)
    clean = _records()
    sigma = 0.02 * max(np.abs(r.response).max() for r in clean)
    for _ in range(3):
        noisy = [ImpactRecord(r.force, r.response + rng.normal(0, sigma, r.response.shape), r.label)
                 for r in clean]
        res = identify(noisy, DT, omega=300.0)
        np.testing.assert_allclose(res.freq_hz, fn, rtol=0.01)
        np.testing.assert_allclose(res.zeta, zeta, rtol=0.10)


def test_symmetric_mass_option_and_bad_input():
    # with a symmetric M the 11-parameter model holds the true one: same recovery
    res = identify(_records(), DT, symmetric_mass=True)
    np.testing.assert_allclose(res.M, M_TRUE, rtol=1e-3)
    with pytest.raises(IdentificationError, match="no horizontal impact"):
        identify(_records()[:1], DT)
    with pytest.raises(IdentificationError, match="no impact records"):
        identify([], DT)
    r = _records()[0]
    with pytest.raises(IdentificationError, match="non-finite"):
        ImpactRecord(r.force, np.full_like(r.response, np.nan))
    with pytest.raises(IdentificationError, match="no force"):
        identify([ImpactRecord(0 * r.force, r.response), r], DT)


# -- pre-processing --------------------------------------------------------------------

def _runout(angle):
    """Synthetic disc run-out (1X and 2X surface errors) plus the 1X unbalance
    response, [m], as functions of the encoder angle."""
    x = 3e-6 * np.cos(angle + 0.4) + 1e-6 * np.cos(2 * angle - 1.0) + 2e-6 * np.cos(angle - 0.9)
    y = 3e-6 * np.sin(angle + 0.4) + 0.8e-6 * np.sin(2 * angle + 0.3) + 2e-6 * np.sin(angle - 0.9)
    return np.column_stack([x, y])


def test_runout_and_unbalance_subtraction_on_encoder_angle():
    w = 3000 * math.pi / 30
    n_ref, n_imp = 300, 1100                 # reference 60 ms (3 revs) shorter than the impact record
    a_ref = (0.7 + w * DT * np.arange(n_ref)) % (2 * math.pi)       # different starting angles
    a_imp = (4.1 + w * DT * np.arange(n_imp)) % (2 * math.pi)
    impact = simulate(M_TRUE, C_TRUE, K_TRUE, _records(n=n_imp)[0].force, DT)
    out = subtract_reference(impact + _runout(a_imp), a_imp, _runout(a_ref), a_ref)
    # linear interpolation of a harmonic of amplitude A at angle step d = w dt has
    # an error <= A (h d)^2 / 8 for harmonic h: 1X and 2X here give < 2.2e-9 m
    d = w * DT
    bound = (5e-6 * d ** 2 + 1e-6 * (2 * d) ** 2) / 8 * 1.05
    assert np.abs(out - impact).max() < bound
    assert np.abs(_runout(a_imp)).max() > 1000 * bound      # the run-out itself is 1000x larger


def test_reference_subtraction_at_standstill_and_errors():
    ref = np.tile([1e-6, -2e-6], (50, 1))
    out = subtract_reference(ref[:10] + 1e-7, np.zeros(10), ref, np.zeros(50))
    np.testing.assert_allclose(out, 1e-7, rtol=1e-9)
    a = np.linspace(0, 1.0, 20)                               # less than one revolution
    with pytest.raises(IdentificationError, match="revolution"):
        subtract_reference(np.zeros((20, 2)), a, np.zeros((20, 2)), a)
    with pytest.raises(IdentificationError, match="empty"):
        subtract_reference(np.zeros((5, 2)), np.zeros(5), np.zeros((0, 2)), np.zeros(0))


def test_amplitude_check_and_window():
    assert amplitude_check(np.array([[3e-6, 0.0]]), 36e-6).ok
    chk = amplitude_check(np.array([[8e-6, 8e-6]]), 36e-6)      # 11.3 um > 10.8 um
    assert not chk.ok and "EXCEEDS" in chk.message
    r = _records(n=400)[1]
    w = impact_window(r.force, r.response, DT, window=0.02, pre=3)
    assert w.force.shape[0] == 3 + 100 and w.direction == 1


def test_stream_pipeline_at_speed_with_runout():
    """The whole chain of the node on a synthetic stream: reference, then a vertical
    and a horizontal impact on a turning rotor with run-out. After the subtraction
    only interpolation error (< 3e-9 m, see above) is left, so the model is recovered
    to 1e-4 in frequency and 1e-3 in damping."""
    w = 3000 * math.pi / 30
    n_ref, n_win = 300, 1000
    n = n_ref + 2 * n_win
    force = np.zeros((n, 2))
    force[n_ref:n_ref + PULSE.size, 0] = PULSE
    force[n_ref + n_win:n_ref + n_win + PULSE.size, 1] = PULSE
    angle = (0.3 + w * DT * np.arange(n)) % (2 * math.pi)
    y = simulate(M_TRUE, C_TRUE, K_TRUE, force, DT) + _runout(angle)
    res = identify_stream(y, angle, np.full(n, w), force, DT, window=0.19, gap=36e-6)
    _, fn, zeta, _, labels = modes(M_TRUE, C_TRUE, K_TRUE, w)
    np.testing.assert_allclose(res.fit.freq_hz, fn, rtol=1e-4)
    np.testing.assert_allclose(res.fit.zeta, zeta, rtol=1e-3)
    assert res.fit.whirl == labels
    assert all(c.ok for c in res.checks) and not res.warnings
    with pytest.raises(IdentificationError, match="reference"):
        identify_stream(y[n_ref - 10:], angle[n_ref - 10:], np.full(n - n_ref + 10, w),
                        force[n_ref - 10:], DT)
    omega = np.full(n, w)
    omega[n_ref:] *= 1.05
    with pytest.raises(IdentificationError, match="same speed"):
        identify_stream(y, angle, omega, force, DT)


# -- the FE plant ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fe_sim():
    from agb_common.params import load
    from agb_plant_sim.plant import PlantSimulation
    # ideal valves: with a zero command the valves add nothing to the open-loop
    # dynamics, and the model builds faster
    return PlantSimulation(load("plant", ["model=fe_linear", "fe_linear.valves=false"]))


@pytest.mark.parametrize("rpm", [0.0, 3000.0])
def test_fe_plant_first_pair_against_its_modal_analysis(fe_sim, rpm):
    """Hammer test on the 144-state FE plant (unbalance on, run-out = 1X response
    subtracted), 2-DOF fit, compared with rotor.modal at the same speed with the
    plant's bearing coefficients. Observed: fn within 0.01 % (0 rpm 123.015/129.832 Hz
    vs 123.008/129.821; 3,000 rpm 123.277/129.932 vs 123.271/129.923), zeta within
    0.2 % (0.06059/0.05363 vs 0.06049/0.05357; 0.06139/0.05079 vs 0.06132/0.05073),
    fit 99.1 %. From rest instead of a fitted initial state: 0.08 % and 0.9 %. The
    2-DOF model only condenses the FE model: the second pair (270-278 Hz) and the
    flexible modes are in the measured response at the 1 % level (the fit is not
    100 %) and pull the fitted pair slightly. Tolerances 0.1 % (fn) and 2 % (zeta):
    10x the observed, and far inside J2's 5 % theory-experiment agreement."""
    s = impact_test(fe_sim, rpm, peak=20.0, duration=1e-3, settle=0.3, reference=0.1, window=0.2,
                    rest=0.05)
    res = identify_stream(s["y"], s["angle"], s["omega"], s["force"], s["dt"], window=0.2,
                          gap=fe_sim.clearance)
    fe = plant_modes(fe_sim, rpm)
    np.testing.assert_allclose(res.fit.freq_hz, fe.freq_hz[:2], rtol=1e-3)
    np.testing.assert_allclose(res.fit.zeta, fe.zeta[:2], rtol=0.02)
    assert res.fit.fit_quality > 97.0                # observed 99.1 %
    assert all(c.ok for c in res.checks)             # under 30 % of the gap
    if rpm == 0:
        assert res.fit.whirl == ["", ""] and fe.direction[:2] == ["L", "L"]
    else:
        assert res.fit.whirl == ["backward", "forward"] and fe.direction[:2] == ["B", "F"]
        # disc whirl ratios of the identified shapes vs the FE whole-rotor ratios (-0.22,
        # 0.25; observed -0.23, 0.24): the first pair whirls alike along the rotor
        np.testing.assert_allclose(res.fit.whirl_ratio, fe.whirl[:2], atol=0.05)


def test_agb_identify_command(tmp_path, capsys):
    """`agb identify`: table vs FE modes and the J2 Figs. 7-8 style PNG; bad input exits 2."""
    import json

    from agb_tools.cli import main
    assert main(["identify", "--rpm", "3000", "--json", "--out", str(tmp_path),
                 "--set", "fe_linear.valves=false"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (row,) = doc["speeds"]
    assert [m["whirl"] for m in row["modes"]] == ["backward", "forward"]
    for m in row["modes"]:
        # same agreement as test_fe_plant_first_pair_against_its_modal_analysis
        assert abs(m["freq_error_pct"]) < 0.1 and abs(m["zeta_error_pct"]) < 2.0
    assert row["amplitude_ok"] and row["converged"]
    assert (tmp_path / "identify_impacts.png").stat().st_size > 10_000
    assert main(["identify", "--rpm", "fast"]) == 2
    assert "--rpm" in capsys.readouterr().err


# -- bad and missing samples (issue 9) ---------------------------------------------------

def _stream_with_runout(w=3000 * math.pi / 30, n_ref=300, n_win=1000):
    n = n_ref + 2 * n_win
    force = np.zeros((n, 2))
    force[n_ref:n_ref + PULSE.size, 0] = PULSE
    force[n_ref + n_win:n_ref + n_win + PULSE.size, 1] = PULSE
    angle = (0.3 + w * DT * np.arange(n)) % (2 * math.pi)
    y = simulate(M_TRUE, C_TRUE, K_TRUE, force, DT) + _runout(angle)
    return y, angle, np.full(n, w), force, n_ref, n_win


def _assert_model(res, w):
    _, fn, zeta, _, _ = modes(M_TRUE, C_TRUE, K_TRUE, w)
    np.testing.assert_allclose(res.fit.freq_hz, fn, rtol=1e-4)     # as the gap-free stream above
    np.testing.assert_allclose(res.fit.zeta, zeta, rtol=1e-3)


def test_a_huge_window_is_cut_to_the_record_not_an_overflow():
    """window = 1e308 s (issue 9: OverflowError in the node): each window runs to the
    next impact or the end of the record, with a warning; the model is recovered."""
    y, angle, omega, force, n_ref, n_win = _stream_with_runout()
    res = identify_stream(y, angle, omega, force, DT, window=1e308, gap=36e-6)
    _assert_model(res, omega[0])
    assert any("cut" in w for w in res.warnings)
    for bad in (math.inf, math.nan, -1.0, 0.0):
        with pytest.raises(IdentificationError, match="window"):
            identify_stream(y, angle, omega, force, DT, window=bad)


def test_a_non_physical_sample_is_missing_not_fitted():
    """One 1e308 m displacement in the vertical window (issue 9: success with 4.15 Hz,
    zeta 0.69, fit "nan %"): the sample is outside identification.yaml's 1 mm range,
    treated as missing, the window is cut there (300 samples, 60 ms, still 7 periods)
    and the model is recovered as from the clean record."""
    y, angle, omega, force, n_ref, n_win = _stream_with_runout()
    y[n_ref + 300, 0] = 1e308
    res = identify_stream(y, angle, omega, force, DT, window=0.19, gap=36e-6)
    _assert_model(res, omega[0])
    assert res.missing == 1 and any("physical range" in w for w in res.warnings)
    assert res.spans["vertical"] == (n_ref - 5, n_ref + 300)
    assert np.isfinite(res.fit.fit_quality)
    y[n_ref + 300, 0] = math.nan                     # non-finite: the same
    res = identify_stream(y, angle, omega, force, DT, window=0.19, gap=36e-6)
    assert res.missing == 1 and res.spans["vertical"] == (n_ref - 5, n_ref + 300)


def test_the_fit_refuses_a_non_finite_quality():
    """identify() straight on records (no stream boundary): a record that is not a
    response to its force gives an error with the reason, never success with nan."""
    r = _records()
    bad = r[0].response.copy()
    bad[100, 0] = 1e300                               # finite, absurd
    with pytest.raises(IdentificationError, match="not usable"):
        identify([ImpactRecord(r[0].force, bad, "vertical"), r[1]], DT)


def test_missing_samples_fit_on_the_complete_windows():
    """A stream with holes (lost in transport): the reference comes from the latest
    unbroken run that is long enough, an impact window with a hole is cut at the hole,
    and a direction with an earlier complete window uses it."""
    y, angle, omega, force, n_ref, n_win = _stream_with_runout()
    n = y.shape[0]
    valid = np.ones(n, bool)
    valid[50:60] = False                              # in the reference: 240 samples remain after it
    valid[n_ref + n_win + 400:n_ref + n_win + 420] = False    # in the horizontal window
    y[~valid] = np.nan                                # values at missing samples are ignored
    res = identify_stream(y, angle, omega, force, DT, window=0.19, gap=36e-6, valid=valid)
    _assert_model(res, omega[0])
    assert res.missing == 30
    assert res.spans["reference"] == (60, n_ref - 5)
    assert res.spans["horizontal"] == (n_ref + n_win - 5, n_ref + n_win + 400)
    assert any("horizontal impact window cut" in w for w in res.warnings)
    # a hole right after the only vertical impact: nothing to fit, and it says so
    valid[n_ref + 3] = False
    with pytest.raises(IdentificationError, match="vertical impact window has missing samples"):
        identify_stream(y, angle, omega, force, DT, valid=valid)
    # a reference broken into pieces too short for two revolutions (16 ms at 3000 rpm... 80 samples)
    valid = np.ones(n, bool)
    valid[40:n_ref:60] = False
    with pytest.raises(IdentificationError, match="missing, longest unbroken run 59"):
        identify_stream(y * 0 + _runout(angle), angle, omega, force, DT, valid=valid)


def test_identification_config_ranges():
    """identification.yaml values are checked when loaded: one line naming the key."""
    from agb_common.params import ParamError, load
    from agb_identification.config import IdentificationConfig

    cfg = IdentificationConfig.from_params(load("identification"), dt=2e-4, gap=36e-6)
    assert cfg.dt == 2e-4 and cfg.window == 0.2 and cfg.limits.displacement == 1e-3
    for ov, key in (("record.sample_time=-2e-4", "record.sample_time"),
                    ("record.sample_time=0.1", "record.sample_time"),      # Nyquist below the band
                    ("record.window=5.0", "record.window"),                 # more than node.buffer
                    ("record.onset_threshold=1.5", "record.onset_threshold"),
                    ("record.pre_samples=-1", "record.pre_samples"),
                    ("record.max_force=0", "record.max_force"),
                    ("hammer.duration=1e-6", "hammer.duration"),            # shorter than a sample
                    ("fit.band=[600.0, 20.0]", "fit.band"),
                    ("fit.max_iterations=0", "fit.max_iterations"),
                    ("node.buffer=1e9", "node.buffer")):
        with pytest.raises(ParamError, match=key.replace(".", r"\.")) as exc:
            IdentificationConfig.from_params(load("identification", [ov]), dt=2e-4, gap=36e-6)
        assert "\n" not in str(exc.value)


def test_core_arguments_have_finite_ranges():
    """Every number the identification cores take is range-checked at their boundary
    (durations, forces, fit settings): one line naming it instead of an overflow, a
    huge allocation or a nan fit."""
    from types import SimpleNamespace

    from agb_identification.preprocess import impact_onsets
    for bad in (1e308, math.nan, -1.0, 0.0):
        with pytest.raises(ValueError, match="pulse duration"):
            half_sine(20.0, bad, DT)
    with pytest.raises(ValueError, match="pulse peak"):
        half_sine(math.inf, 1e-3, DT)
    for kw in (dict(settle=1e308), dict(reference=math.nan), dict(window=-1.0), dict(rest=math.inf)):
        with pytest.raises(ValueError, match=next(iter(kw))):
            impact_test(SimpleNamespace(dt=DT), 0.0, **kw)    # refused before any step
    with pytest.raises(ValueError, match="rpm"):
        impact_test(SimpleNamespace(dt=DT), math.nan)
    r = _records()
    for kw, match in ((dict(tol=0.0), "tolerance"), (dict(max_iter=0), "max_iter"),
                      (dict(band=(600.0, 20.0)), "band"), (dict(omega=math.nan), "spin speed")):
        with pytest.raises(IdentificationError, match=match):
            identify(r, DT, **kw)
    with pytest.raises(IdentificationError, match="gap"):
        amplitude_check(np.zeros((3, 2)), -1.0)
    with pytest.raises(IdentificationError, match="threshold"):
        impact_onsets(np.ones((3, 2)), 1.5)
