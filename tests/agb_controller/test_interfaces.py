"""Every controller and every plant model implements the shared interface
(issue 13): :class:`agb_controller.interface.Controller` for each mode that
``build_controller`` builds, :class:`agb_plant_sim.plant_model.PlantModel`
for each ``model`` of plant.yaml; and the typed results still read like the
dicts they replaced."""
from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

from agb_controller.interface import Controller
from agb_controller.pid import MODES, build_controller
from agb_plant_sim.plant_model import PlantModel


@pytest.mark.parametrize("mode", MODES)
def test_every_controller_mode_is_a_controller(mode: str) -> None:
    c = build_controller(mode)
    assert isinstance(c, Controller), type(c)
    u = c.update(np.array([1e-6, -1e-6]))
    assert u.shape == (2,) and np.all(np.abs(u) <= c.limit)
    assert c.out.shape == (2,) and c.saturated.shape == (2,)
    c.reset()


def _plant_classes() -> dict[str, type]:
    from agb_plant_sim.fe_nonlinear_plant import FENonlinearPlant
    from agb_plant_sim.fe_plant import FELinearPlant
    from agb_plant_sim.fe_reduced_plant import FEReducedPlant
    from agb_plant_sim.plant import TwoDofPlant
    return {"equivalent_2dof": TwoDofPlant, "fe_linear": FELinearPlant, "fe_reduced": FEReducedPlant,
            "fe_nonlinear": FENonlinearPlant}


def test_every_plant_model_has_the_plant_interface() -> None:
    """Structural check on the classes (building the FE models takes seconds each):
    every method of the protocol, with its positional parameters in order."""
    from agb_plant_sim.plant import build_plant
    models = inspect.getsource(build_plant)
    classes = _plant_classes()
    for name in classes:
        assert f'"{name}"' in models, name
    for name, cls in classes.items():
        for meth in ("step", "disc", "journal", "film_force"):
            want = list(inspect.signature(getattr(PlantModel, meth)).parameters)
            got = list(inspect.signature(getattr(cls, meth)).parameters)[:len(want)]
            assert got == want, (name, meth, got, want)


def test_the_two_dof_plant_is_a_plant_model_at_run_time() -> None:
    from agb_common.params import load
    from agb_plant_sim.plant import build_plant
    p = build_plant(load("agb_plant_sim:plant", ["model=equivalent_2dof"]))
    assert isinstance(p, PlantModel)
    p.step(np.zeros(4), np.array([1.0, 0.0]), 100.0)
    assert p.disc().shape == (2,) and p.journal() is None and p.film_force() is None


def test_typed_results_read_like_the_old_dicts() -> None:
    from agb_plant_sim.rotor import unbalance_response
    from agb_plant_sim.rotor.rig import build_rig
    from agb_plant_sim.rotor.unbalance import UnbalanceResponse
    from agb_tools.cli import _jsonable
    model = build_rig()
    u = unbalance_response(model, [3000.0, 6000.0], 3e-6, model.meta["disc_node"], model.meta["sensor_node"])
    assert isinstance(u, UnbalanceResponse)
    assert u["amp_x"] is u.amp_x and set(u) == {f for f in u.__dataclass_fields__}
    d = u.to_dict()
    assert d["x"][0].keys() == {"re", "im"} and len(d["amp_x"]) == 2
    json.dumps(_jsonable({"response": u}))
