"""`agb identify --bag`: the grey-box identification from a recorded hammer
test equals the simulated one, with the force topic or with the onsets found
in the response, against the FE model's modes."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from agb_tools.cli import main

FAST = ["--set", "fe_linear.valves=false"]          # as test_agb_identify_command


def _run(capsys, *argv):
    assert main(["identify", *argv, "--json", "--no-plot", *FAST]) == 0
    return json.loads(capsys.readouterr().out)


def test_bag_of_the_simulated_test_gives_the_simulated_identification(tmp_path, capsys):
    sim = _run(capsys, "--rpm", "3000", "--save-bag", str(tmp_path))
    bag = tmp_path / "impact_3000rpm"
    assert sim["bags"] == [str(bag)]
    off = _run(capsys, "--bag", str(bag))
    (a,), (b,) = sim["speeds"], off["speeds"]
    assert off["onsets_from"] == "force" and b["rpm"] == pytest.approx(3000, rel=1e-9)
    for ma, mb in zip(a["modes"], b["modes"]):      # the same samples: the same fit
        assert mb["freq_hz"] == pytest.approx(ma["freq_hz"], rel=1e-9)
        assert mb["zeta"] == pytest.approx(ma["zeta"], rel=1e-9)
        assert mb["fe_freq_hz"] == ma["fe_freq_hz"] and mb["whirl"] == ma["whirl"]
        assert abs(mb["freq_error_pct"]) < 0.1 and abs(mb["zeta_error_pct"]) < 2.0


def test_noise_and_runout_with_and_without_the_force_topic(tmp_path, capsys):
    """Probe noise 20 nm and a 2 um run-out with 2X and 3X harmonics on the
    encoder angle. Without the force topic the onsets found in the response
    are the true ones and the modes equal those identified with the force
    (the Must-show tolerance of offline vs online: 0.1 % in frequency, 1 % in
    damping); against the FE modes the noisy fit keeps the accuracy of
    test_noise_robustness (1 % / 10 %, J2's needs)."""
    from agb_common.params import load
    from agb_identification.experiment import impact_test
    from agb_plant_sim.plant import PlantSimulation
    from agb_tools.impact_bag import onsets_from_response, read_impact_stream, write_impact_bag

    noise = ["noise.displacement_rms=2e-8", "fe_linear.valves=false"]
    s = impact_test(PlantSimulation(load("plant", noise)), 3000.0)
    a = s["angle"]
    s = dataclasses.replace(s, y=s["y"] + np.column_stack([2e-6 * np.cos(a + 0.3) + 0.5e-6 * np.cos(2 * a),
                                                           1.5e-6 * np.sin(a + 0.3) + 0.4e-6 * np.sin(3 * a)]))
    write_impact_bag(tmp_path / "force", s)
    write_impact_bag(tmp_path / "noforce", s, force_topic=False)
    st = read_impact_stream(tmp_path / "noforce")
    assert st.force is None
    ons, axes, signs, _ = onsets_from_response(st.y, st.angle, st.omega, st.dt)
    # within a sample of the true onsets before the fit refines them (noise shifts the walk-back)
    assert np.abs(np.array(ons) - s["onsets"]).max() <= 1 and axes == [0, 1] and signs == [1.0, 1.0]
    wf = _run(capsys, "--bag", str(tmp_path / "force"), "--set", noise[0])
    nf = _run(capsys, "--bag", str(tmp_path / "noforce"), "--set", noise[0])
    assert nf["onsets_from"] == "response" and any("assumed" in n for n in nf["notes"])
    for mf, mn in zip(wf["speeds"][0]["modes"], nf["speeds"][0]["modes"]):
        assert mn["freq_hz"] == pytest.approx(mf["freq_hz"], rel=1e-3)
        assert mn["zeta"] == pytest.approx(mf["zeta"], rel=1e-2)
        assert abs(mn["freq_error_pct"]) < 1.0 and abs(mn["zeta_error_pct"]) < 10.0


def test_bad_bags_are_one_line_errors(tmp_path, capsys):
    assert main(["identify", "--bag", str(tmp_path / "none"), *FAST]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such bag" in err
