"""The preallocated speed-blended step (scheduled_step.py) against the plants' former
formulas: the same blend, the sums grouped differently, so equal to round-off.

Reference: ``fe_plant.FELinearPlant.step`` as it was before issue 10's core work,
z+ = (1 - w)(Ad_i z + Ed_i f) + w(Ad_{i+1} z + Ed_{i+1} f) with
f = [((1 - w) B_i + w B_{i+1})(u - bias), f_disc] (w = 0: Ad_i z + Ed_i f), and
``FEReducedPlant.step``'s out = (1 - w) S_i x + w S_{i+1} x.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_common.params import load
from agb_plant_sim.scheduled_step import ScheduledStep

pytestmark = pytest.mark.verification

RTOL = 1e-12          # of the largest |entry|: far below any physical effect, far above round-off


def _blend(t, i, w):
    return t[i] if w == 0.0 else (1 - w) * t[i] + w * t[i + 1]


def _reference_step(Ad, Ed, B, bias, z, u, fd, i, w):
    f_act = _blend(B, i, w) @ (u - bias)
    f = np.concatenate([f_act, fd])
    if w == 0.0:
        return Ad[i] @ z + Ed[i] @ f, f_act
    return (1 - w) * (Ad[i] @ z + Ed[i] @ f) + w * (Ad[i + 1] @ z + Ed[i + 1] @ f), f_act


def _inputs(rng, n_steps, ns):
    """Bracket (i, w) sweeping the grid (w = 0 included), voltages about a 5 V bias, disc forces."""
    rpm = np.linspace(0.0, ns - 1, n_steps)
    rpm[::7] = np.round(rpm[::7])                     # exactly on grid points now and then
    i = np.minimum(np.floor(rpm).astype(int), ns - 2)
    w = rpm - i
    return i, w, 5.0 + rng.normal(0, 1.0, (n_steps, 4)), rng.normal(0, 0.5, (n_steps, 2))


def test_random_operator_matches_the_former_blend():
    """A random stable (ns, n, n + 4) table: state and actuator force over 400 steps."""
    rng = np.random.default_rng(1)
    ns, n = 6, 30
    Ad = 0.9 * rng.normal(size=(ns, n, n)) / math.sqrt(n)
    Ed = rng.normal(size=(ns, n, 4))
    B = rng.normal(size=(ns, 2, 4))
    core = ScheduledStep(np.concatenate([Ad, Ed], axis=2), B, bias=5.0)
    z = np.zeros(n)
    for i, w, u, fd in zip(*_inputs(rng, 400, ns)):
        z, f_ref = _reference_step(Ad, Ed, B, 5.0, z, u, fd, i, w)
        core.step(u, fd, int(i), float(w))
        assert np.abs(core.f_act - f_ref).max() <= RTOL * np.abs(f_ref).max()
        assert np.abs(core.x[:n] - z).max() <= RTOL * np.abs(z).max()
        z = core.x[:n].copy()                          # compare one step at a time


def test_bad_shapes_rejected():
    with pytest.raises(ValueError, match="need S"):
        ScheduledStep(np.zeros((3, 4, 8)), np.zeros((3, 2, 3)), 5.0)


@pytest.fixture(scope="module")
def fe_linear():
    from agb_plant_sim.fe_plant import FELinearPlant
    p = load("plant", ["model=fe_linear"])
    return FELinearPlant(p, p.float("step.dt"))


def _paths():
    """The numpy path, and the compiled kernel when numba is installed."""
    from agb_common import jit
    return [False] + ([True] if jit.available() else [])


def _on_path(pl, compiled):
    pl.core = ScheduledStep(pl.core.S, pl.B_inj, pl.bias, compiled=compiled)
    assert pl.core.compiled is compiled
    return pl


@pytest.mark.parametrize("compiled", _paths())
def test_fe_linear_run_matches_the_former_step(fe_linear, compiled):
    """The 144(+4)-state plant over a 2,000-step ramp through the whole grid with random
    voltages and disc forces: each step equal to the former formula's step from the same
    state to round-off (over the run the two drift apart by the accumulated round-off,
    6e-12 of the state after 2,000 steps)."""
    pl = _on_path(fe_linear, compiled)
    rng = np.random.default_rng(2)
    pl.z = 0.0
    z = np.zeros(pl.n)
    worst = 0.0
    ns = len(pl.speeds_rpm)
    for i, w, u, fd in zip(*_inputs(rng, 2000, ns)):
        omega = (pl.speeds_rpm[i] + w * (pl.speeds_rpm[i + 1] - pl.speeds_rpm[i])) * math.pi / 30
        pl.step(u, fd, omega)
        z, f_ref = _reference_step(pl.Ad, pl.Ed, pl.B_inj, pl.bias, z, u, fd, pl._i, pl._w)
        worst = max(worst, np.abs(pl.z - z).max() / np.abs(z).max())
        assert np.abs(pl.f_act - f_ref).max() <= RTOL * np.abs(f_ref).max()
        z = pl.z.copy()
    assert worst <= RTOL
    # outputs read the state as before
    assert np.array_equal(pl.disc(), pl.z[pl.i_disc])
    assert np.array_equal(pl.journal(), _blend(pl.eq, pl._i, pl._w) + (pl.z[pl.i_journal] - pl.z[pl.i_housing]))
    assert pl.journal_xy() == tuple(pl.journal().tolist())


@pytest.mark.parametrize("compiled", _paths())
def test_fe_reduced_run_matches_the_former_step(compiled):
    from agb_plant_sim.fe_reduced_plant import FEReducedPlant
    p = load("plant", ["model=fe_reduced"])
    pl = _on_path(FEReducedPlant(p, p.float("step.dt")), compiled)
    rng = np.random.default_rng(3)
    r = pl.r
    x = np.zeros(r + 4)
    ns = len(pl.speeds_rpm)
    worst = 0.0
    for i, w, u, fd in zip(*_inputs(rng, 2000, ns)):
        omega = (pl.speeds_rpm[i] + w * (pl.speeds_rpm[i + 1] - pl.speeds_rpm[i])) * math.pi / 30
        pl.step(u, fd, omega)
        x[r:r + 2] = _blend(pl.B_inj, pl._i, pl._w) @ (u - pl.bias)
        x[r + 2:] = fd
        out = _blend(pl.S, pl._i, pl._w) @ x if pl._w == 0.0 else \
            (1 - pl._w) * (pl.S[pl._i] @ x) + pl._w * (pl.S[pl._i + 1] @ x)
        worst = max(worst, np.abs(pl.zr - out[:r]).max() / np.abs(out[:r]).max(),
                    np.abs(pl.y - out[r:]).max() / np.abs(out[r:]).max())
        x[:r] = pl.zr                                  # one step at a time
    assert worst <= RTOL
    assert np.array_equal(pl.journal(), _blend(pl.eq, pl._i, pl._w) + pl.y[2:4])
    assert pl.journal_xy() == tuple(pl.journal().tolist())


def test_plant_set_up_is_memoised_and_shared_read_only(fe_linear):
    """A second plant of the same rig and dt reuses the discretised operators (in-process),
    with its own state."""
    from agb_plant_sim.fe_plant import FELinearPlant
    p = load("plant", ["model=fe_linear"])
    other = FELinearPlant(p, p.float("step.dt"))
    assert other.core.S is fe_linear.core.S
    assert other.core.x is not fe_linear.core.x and not np.any(other.z)
    assert not other.core.S.flags.writeable           # shared: read-only


# -- the compiled kernel (numba, optional) against the numpy path ----------------------------
def _compiled_vs_numpy(S, B, bias, n_steps, seed):
    rng = np.random.default_rng(seed)
    fast = ScheduledStep(S, B, bias, compiled=True)
    ref = ScheduledStep(S, B, bias, compiled=False)
    assert fast.compiled and not ref.compiled
    worst = 0.0
    for i, w, u, fd in zip(*_inputs(rng, n_steps, S.shape[0])):
        ref.x[:] = fast.x                              # the same state: one step at a time
        yf = fast.step(u, fd, int(i), float(w)).copy()
        yr = ref.step(u, fd, int(i), float(w))
        assert np.abs(fast.f_act - ref.f_act).max() <= RTOL * np.abs(ref.f_act).max()
        worst = max(worst, np.abs(yf - yr).max() / np.abs(yr).max())
    return worst


def test_compiled_kernel_matches_numpy_path_random():
    pytest.importorskip("numba")
    rng = np.random.default_rng(4)
    ns, n = 5, 40
    S = np.concatenate([0.9 * rng.normal(size=(ns, n, n)) / math.sqrt(n), rng.normal(size=(ns, n, 4))], axis=2)
    S = np.concatenate([S, rng.normal(size=(ns, 6, n + 4))], axis=1)     # m > k - 4 (as fe_reduced)
    assert _compiled_vs_numpy(S, rng.normal(size=(ns, 2, 4)), 5.0, 300, 5) <= RTOL


def test_compiled_kernel_matches_numpy_path_fe_linear(fe_linear):
    """The FE plant's operators (148 x 152 per grid speed), 1,000 steps across the grid."""
    pytest.importorskip("numba")
    assert _compiled_vs_numpy(fe_linear.core.S, fe_linear.B_inj, fe_linear.bias, 1000, 6) <= RTOL


def test_compiled_step_takes_read_only_views_without_a_new_specialisation(fe_linear):
    """Voltages decoded with np.frombuffer (read-only) give the same step and no second
    compiled signature (a compile in the middle of a run would stall it)."""
    pytest.importorskip("numba")
    a = ScheduledStep(fe_linear.core.S, fe_linear.B_inj, fe_linear.bias, compiled=True)
    b = ScheduledStep(fe_linear.core.S, fe_linear.B_inj, fe_linear.bias, compiled=True)
    n_sig = len(a._kernel.signatures)
    u = np.array([5.5, 4.5, 5.2, 4.8])
    ro = np.frombuffer(u.tobytes())
    assert not ro.flags.writeable
    for _ in range(3):
        a.step(u, (0.1, -0.2), 4, 0.25)
        b.step(ro, np.frombuffer(np.array([0.1, -0.2]).tobytes()), 4, 0.25)
    assert np.array_equal(a.x, b.x) and len(a._kernel.signatures) == n_sig


def test_numpy_path_is_the_fallback(monkeypatch):
    """Without numba (simulated) or with AGB_NUMBA=0 the step runs on numpy; asking for
    the compiled kernel without numba is a clear error."""
    from agb_common import jit
    S, B = np.zeros((2, 6, 6)), np.zeros((2, 2, 4))
    monkeypatch.setitem(jit._STATE, "numba", None)           # numba not importable
    monkeypatch.setattr(jit, "_KERNELS", {})
    assert not ScheduledStep(S, B, 5.0).compiled
    with pytest.raises(ImportError, match="numba is not installed"):
        ScheduledStep(S, B, 5.0, compiled=True)
    monkeypatch.undo()
    monkeypatch.setenv("AGB_NUMBA", "0")
    assert not jit.enabled() and not ScheduledStep(S, B, 5.0).compiled


def test_plant_runs_on_the_fallback_in_a_fresh_process(tmp_path):
    """AGB_NUMBA=0 in a fresh interpreter: numba is never imported, the plant steps."""
    import os
    import subprocess
    import sys
    code = ("import sys, numpy as np\n"
            "from agb_plant_sim.plant import PlantSimulation\n"
            "s = PlantSimulation(overrides=['model=fe_linear'])\n"
            "s.set_speed(300.0)\n"
            "for _ in range(50): s.step((0.1, -0.1))\n"
            "print(s.plant.core.compiled, 'numba' in sys.modules, np.isfinite(s.y).all())\n")
    env = dict(os.environ, AGB_NUMBA="0")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False", "True"]


def test_zoh_operators_come_from_the_disk_cache_bit_identical(fe_linear, tmp_path, monkeypatch):
    """A fresh process's plant reads the 25 grid models' ZOH from the disk cache (keyed on
    the exact continuous matrices and dt): the same operator, without one expm; an
    unreadable file is recomputed."""
    from agb_plant_sim import fe_plant
    from agb_plant_sim.bearing import table
    monkeypatch.setattr(table, "cache_dir", lambda params=None: tmp_path)
    p = load("plant", ["model=fe_linear"])
    dt = p.float("step.dt")
    monkeypatch.setattr(fe_plant, "_OPERATORS", {})           # as in a new process
    first = fe_plant.FELinearPlant(p, dt)
    files = list(tmp_path.glob("fe_linear_zoh_*.npz"))
    assert len(files) == 1 and np.array_equal(first.core.S, fe_linear.core.S)

    def no_expm(*a, **k):
        raise AssertionError("recomputed")
    with monkeypatch.context() as m:
        m.setattr(fe_plant, "_OPERATORS", {})
        m.setattr(fe_plant, "zoh", no_expm)
        cached = fe_plant.FELinearPlant(p, dt)
    assert np.array_equal(cached.core.S, fe_linear.core.S)
    files[0].write_bytes(b"not an npz")
    monkeypatch.setattr(fe_plant, "_OPERATORS", {})
    again = fe_plant.FELinearPlant(p, dt)
    assert np.array_equal(again.core.S, fe_linear.core.S)
