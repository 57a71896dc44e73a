"""The per-step cores on floats / compiled (issue 10) against the former array code.

* PID and P ``update2`` on Python floats: the same operations in the same order as the
  former 2-element numpy code (written out here as the reference), so bit-identical.
* LQR ``update2``: one product for u and one for the observer on a preallocated operand;
  the former F x̂ + G u + L (y - C x̂) regrouped as (F - L C) x̂ + G u + L y: equal to
  round-off per step (1e-12 of the state).
* FourValves on the compiled kernel (numba, when installed) against its numpy path:
  equal to 1e-12 per command (the play operators' sum grouped differently).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from agb_controller.pid import PController, PIDController, build_controller

pytestmark = pytest.mark.verification


def _errors(n, seed, scale=2e-6):
    rng = np.random.default_rng(seed)
    e = rng.normal(0.0, scale, (n, 2))
    e[n // 3:n // 3 + 40] *= 1e3              # a stretch on the rails (clamp and anti-windup)
    return e


class _FormerPID:
    """pid.PIDController.update before issue 10 (2-element arrays)."""

    def __init__(self, kp, ki, kd, cutoff_hz, ts, limit):
        self.kp, self.ki, self.kd = (np.asarray(g, float) for g in (kp, ki, kd))
        self.wf, self.ts, self.limit = 2 * math.pi * cutoff_hz, ts, limit
        self.i, self.d, self.e_prev = np.zeros(2), np.zeros(2), None

    def update(self, e):
        e = np.asarray(e, float)
        de = np.zeros(2) if self.e_prev is None else e - self.e_prev
        self.e_prev = e
        self.d = (self.d + self.kd * self.wf * de) / (1 + self.wf * self.ts)
        i_new = self.i + self.ki * self.ts * e
        u = self.kp * e + i_new + self.d
        deeper = (np.abs(u) > self.limit) & (np.sign(u) == np.sign(self.ki * e))
        self.i = np.where(deeper, self.i, i_new)
        u = self.kp * e + self.i + self.d
        self.saturated = np.abs(u) > self.limit
        return np.clip(u, -self.limit, self.limit)


@pytest.mark.parametrize("mode", ["pid", "pid_retuned"])
def test_pid_on_floats_is_bit_identical_to_the_array_code(mode):
    from agb_common.params import load
    p = load("controller")
    args = (p.floats(f"{mode}.kp", 2), p.floats(f"{mode}.ki", 2), p.floats(f"{mode}.kd", 2),
            p.float(f"{mode}.derivative_cutoff"), p.float("sample_time"), p.float("output_limit"))
    new, old = PIDController(*args), _FormerPID(*args)
    for k, e in enumerate(_errors(3000, 1)):
        u = new.update2(*e.tolist()) if k % 2 else new.update(e).tolist()
        ref = old.update(e)
        assert list(u) == ref.tolist(), k
        assert new.saturated.tolist() == old.saturated.tolist()
    assert new.i == old.i.tolist() and new.d == old.d.tolist()


def test_pid_runtime_gain_change_takes_effect():
    """A gain array replaced at run time (controller_node's runtime parameters) is used
    from the next update on, as before."""
    a = PIDController([1.0, 1.0], [0.0, 0.0], [0.0, 0.0], 1e3, 2e-4, 5.0)
    assert a.update2(1.0, 1.0) == (1.0, 1.0)
    a.kp = np.array([2.0, 3.0])
    assert a.update2(1.0, 1.0) == (2.0, 3.0)


def test_p_on_floats_is_bit_identical_to_the_array_code():
    c = PController([2.0e5, -1.5e5], cutoff_hz=700.0, ts=2e-4, limit=5.0)
    v = np.zeros(2)
    a = 2 * math.pi * 700.0 * 2e-4
    kp = np.array([2.0e5, -1.5e5])
    for e in _errors(2000, 2):
        v = (v + a * kp * e) / (1 + a)
        assert c.update(e).tolist() == np.clip(v, -5.0, 5.0).tolist()


def test_lqr_update_equals_the_former_observer_to_round_off():
    """Per step from the same state: command, observer state and integral as the former
    code computed them (rejected errors included: prediction without correction)."""
    c = build_controller("lqr")
    F, G, C, K, Ki, L, r = c.F, c.G, c.C, c.K, c.Ki, c.L, c.r
    worst, saturated = 0.0, False
    es = _errors(3000, 3, scale=2e-7)                    # the stretch x 1e3: on the rails, in range
    es[100] = (math.nan, 0.0)
    es[101] = (2e-3, 0.0)
    for e in es:
        xh, zi = c.xh.copy(), c.zi.copy()
        raw = -K @ xh + Ki @ zi
        u_ref = np.clip(raw, -c.limit, c.limit)
        u = c.update(e)
        saturated |= bool(c.saturated.any())
        assert np.abs(u - u_ref).max() <= 1e-12 * max(1.0, np.abs(u_ref).max())
        u = u_ref
        if not np.all(np.abs(e) <= c.measurement_range):        # rejected (non-finite, beyond the range)
            xh_ref, zi_ref = F @ xh + G @ u, zi
        else:
            xh_ref = F @ xh + G @ u + L @ (r - e - C @ xh)
            deeper = (np.abs(raw) > c.limit) & (np.sign(Ki @ e) == np.sign(raw))
            zi_ref = zi if np.any(deeper) else zi + e
        worst = max(worst, np.abs(c.xh - xh_ref).max() / np.abs(xh_ref).max())
        assert np.array_equal(c.zi, zi_ref)
        c.xh = xh_ref                                   # one step at a time
    assert worst <= 1e-12
    assert c.rejected == 2 and c.resets == 0 and saturated


# -- valves --------------------------------------------------------------------------------
def _valve_pair(**kw):
    from agb_plant_sim.piezo_valve import FourValves, ValveParams
    pytest.importorskip("numba")
    spc = kw.pop("steps_per_command", 1)
    prm = ValveParams(**kw)
    return FourValves(prm, spc, compiled=True), FourValves(prm, spc, compiled=False)


@pytest.mark.parametrize("kw", [{}, {"steps_per_command": 3}, {"pd_enabled": False},
                                {"reference_feedforward": False, "threshold_decay": 0.7}])
def test_compiled_valves_match_the_numpy_path(kw):
    fast, ref = _valve_pair(**kw)
    assert fast.compiled and not ref.compiled
    rng = np.random.default_rng(7)
    cmds = rng.normal(0.0, 1.5, (1500, 2))
    cmds[200:260] *= 6.0                                  # saturated commands
    cmds[300] = (math.nan, 0.0)                           # rejected: held
    worst = 0.0
    for ux, uy in cmds.tolist():
        a, b = fast.step(ux, uy), ref.step(ux, uy)
        for name, scale in (("position", 45e-6), ("gap", 45e-6), ("voltage", 10.0), ("command", 10.0),
                            ("u_eff", 10.0), ("pd_state", 10.0)):
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == np.float64 and x.flags.c_contiguous
            worst = max(worst, np.abs(x - y).max() / scale)
        assert a.saturated.tolist() == b.saturated.tolist()
        assert (a.rejected, a.rejected_commands, a.ux, a.uy) == (b.rejected, b.rejected_commands, b.ux, b.uy)
        # the same state for the next command: one command at a time
        ref.stacks.hyst.z[:] = fast.stacks.hyst.z
        ref.stacks.pd.x = fast.stacks.pd.x.copy()
        ref.stacks.extension = fast.stacks.extension.copy()
        ref.stacks.voltage = fast.stacks.voltage.copy()
    assert worst <= 1e-12


def test_valves_fall_back_to_numpy_for_stack_dynamics_and_without_numba(monkeypatch):
    from agb_common import jit
    from agb_plant_sim.piezo_valve import FourValves, ValveParams
    assert not FourValves(ValveParams(dynamics="second_order")).compiled
    with pytest.raises(ValueError, match="static stacks only"):
        FourValves(ValveParams(dynamics="second_order"), compiled=True)
    monkeypatch.setitem(jit._STATE, "numba", None)
    monkeypatch.setattr(jit, "_KERNELS", {})
    v = FourValves()
    assert not v.compiled and np.all(np.isfinite(v.step(0.5, -0.5).u_eff))


def test_measure_is_measurement_as_a_tuple():
    from agb_plant_sim.plant import PlantSimulation
    s = PlantSimulation(overrides=["model=fe_linear"])
    s.set_speed(400.0)
    for _ in range(20):
        s.step((0.2, -0.1))
    m = s.measurement()
    t = s.measure()
    assert t == (m["step"], m["x"], m["y"], m["omega"], m["angle"])
    assert all(type(v) is float for v in t[1:]) and type(t[0]) is int


def test_lqr_gains_come_from_the_disk_cache_bit_identical(tmp_path, monkeypatch):
    """The second design of the same model reads dlqr's and place_poles' results from the
    cache (keyed on the exact inputs): the same arrays; an unreadable file is recomputed."""
    from agb_controller import lqr
    dm = build_controller("lqr").d.dm
    monkeypatch.setenv("AGB_CACHE_DIR", str(tmp_path))
    a = lqr.design_lqr(dm, observer_speed=0.3)
    files = list(tmp_path.glob("lqr_gains_*.npz"))
    assert len(files) == 1
    import sys
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "control", None)           # a cache hit needs no python-control
        b = lqr.design_lqr(dm, observer_speed=0.3)
    for name in ("K", "Ki", "L", "S", "reg_poles", "obs_poles"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    files[0].write_bytes(b"not an npz")
    c = lqr.design_lqr(dm, observer_speed=0.3)
    assert np.array_equal(a.K, c.K) and np.array_equal(a.L, c.L)
    assert len(list(tmp_path.glob("lqr_gains_*.npz"))) == 1


@pytest.mark.parametrize("compiled", [True, False])
def test_valve_step_bytes_are_the_state_of_step(compiled):
    """The valve node's bytes (FourValves.step_bytes, straight from the kernel's buffers
    when compiled) are the arrays of the state ``step`` gives for the same command
    sequence, bit for bit, in agb_msgs/ValveState's order."""
    from agb_plant_sim.piezo_valve import FourValves, ValveParams, state_bytes
    if compiled:
        pytest.importorskip("numba")
    a, b = FourValves(ValveParams(), compiled=compiled), FourValves(ValveParams(), compiled=compiled)
    rng = np.random.default_rng(11)
    cmds = rng.normal(0.0, 1.5, (600, 2))
    cmds[100:140] *= 6.0                                  # saturated commands
    cmds[200] = (math.nan, 0.0)                           # rejected: held
    for ux, uy in cmds.tolist():
        got, want = a.step_bytes(ux, uy), state_bytes(b.step(ux, uy))
        assert got == want
        assert len(got[0]) == 24 * 8 and len(got[1]) == 4
    assert a.rejected_commands == b.rejected_commands == 1


@pytest.mark.parametrize("model", ["fe_linear", "fe_reduced", "equivalent_2dof"])
def test_step_effective4_is_step_effective_bit_for_bit(model):
    """The plant node's per-step path on floats (PlantSimulation.step_effective4) gives
    the same trajectory as step_effective with arrays, bit for bit, through a ramp
    (the speed bracket moves every step) and a hammer force."""
    from agb_plant_sim.plant import PlantSimulation
    a, b = (PlantSimulation(overrides=[f"model={model}"]) for _ in range(2))
    for s in (a, b):
        s.set_speed(700.0, 300.0)
    rng = np.random.default_rng(5)
    u = np.clip(5.0 + rng.normal(0.0, 1.0, (400, 4)), 0.0, 10.0)
    for k, row in enumerate(u.tolist()):
        f = (3.0 * k, -2.0) if 100 <= k < 110 else (0.0, 0.0)
        a.step_effective4(*row, *f)
        b.step_effective(np.array(row), np.array(f))
        assert a.measure() == b.measure()
    assert a.touchdown == b.touchdown
    assert np.array_equal(np.asarray(a.u_eff, float), b.u_eff)
