"""Typed results (issue 13): public functions that returned plain dicts return
frozen dataclasses on :class:`agb_common.results.ResultMapping` (typed fields
with units; still read-only mappings with the old dicts' keys, ``to_dict()`` for
``--json``). Report dicts whose keys depend on the case (``bag_info``,
``RunupAnalysis.summary``) and lookups (``read_bag``, ``fields``) stay dicts."""
from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from agb_common.results import ResultMapping


def _record(n: int = 6000, dt: float = 2e-4) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    omega = 300.0 + 50.0 * t
    angle = np.mod(300.0 * t + 25.0 * t ** 2, 2 * math.pi)
    return {"step": np.arange(n), "x": 1e-6 * np.cos(angle), "y": 1e-6 * np.sin(angle),
            "omega": omega, "angle": angle}


def _check(res: object, cls: type, keys: set[str]) -> None:
    assert isinstance(res, cls) and isinstance(res, ResultMapping)
    assert set(res) == keys                                   # the old dict's keys  # type: ignore[call-overload]
    json.dumps(res.to_dict())                                 # type: ignore[attr-defined]
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.rpm = None                                        # type: ignore[attr-defined]


def test_analysis_curves_are_typed() -> None:
    from agb_tools.analysis import Envelope, SyncAmplitude, Waterfall, envelope, synchronous_amplitude, waterfall

    a = _record()
    env, sync, wf = envelope(a), synchronous_amplitude(a), waterfall(a, 2e-4, window=0.1)
    _check(env, Envelope, {"rpm", "peak"})
    _check(sync, SyncAmplitude, {"rpm", "x_amp", "y_amp", "x_phase", "y_phase"})
    _check(wf, Waterfall, {"rpm", "freq_hz", "amp"})
    assert env["peak"] is env.peak and np.allclose(env.peak, 1e-6)          # a 1 um circular orbit
    assert np.allclose(sync.x_amp, 1e-6, rtol=1e-3) and np.allclose(sync.y_amp, 1e-6, rtol=1e-3)


def test_root_locus_and_mode_summary_are_typed() -> None:
    from agb_controller.root_locus import ModeSummary, RootLocus, root_locus, summary

    w, zeta = 2 * math.pi * 100.0, 0.05                       # one 100 Hz, 5 % mode per axis
    Ar = np.block([[np.zeros((2, 2)), np.eye(2)], [-w ** 2 * np.eye(2), -2 * zeta * w * np.eye(2)]])
    dm = SimpleNamespace(Ar=Ar, Br=np.vstack([np.zeros((2, 2)), np.eye(2)]), Cr=np.hstack([np.eye(2), np.zeros((2, 2))]))
    rl = root_locus(dm, [0.0, -1e3], [0.0, 1.0], n_modes=1)   # type: ignore[arg-type]
    _check(rl, RootLocus, {"kp", "kd", "kp_tracks", "kd_tracks", "kp_stable", "kd_stable", "kd_fixed", "kp_fixed"})
    s = summary(np.linalg.eigvals(Ar))
    _check(s, ModeSummary, {"eigenvalues", "fn_hz", "zeta"})
    assert s.fn_hz[0] == pytest.approx(100.0 * math.sqrt(1 - zeta ** 2))   # |Im λ| / 2π (thesis eq. 3.11)
    assert s.zeta[0] == pytest.approx(zeta)


def test_closed_loop_frf_is_typed() -> None:
    from agb_controller.frf import ClosedLoopFRF, closed_loop_frf

    r = closed_loop_frf(0.0, [50.0], None, None, 2e-4)
    assert isinstance(r, ClosedLoopFRF) and set(r) == {"freqs_hz", "H", "rpm", "Bstar", "K"}
    assert r["H"].shape == (1, 2, 2) and r.rpm == 0.0
    json.dumps(r.to_dict())


def test_element_table_is_typed() -> None:
    from agb_common.params import load
    from agb_plant_sim.rotor.config import ElementTable, element_table

    et = element_table(load("agb_plant_sim:rotor"))
    assert isinstance(et, ElementTable) and list(et) == ["L", "od", "E", "G", "rho", "nu", "name"]
    assert et["L"].sum() == pytest.approx(0.5) and len(et.name) == et.L.size == 17
