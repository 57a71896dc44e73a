"""Package boundaries (issue 13), from the source: the packages import each
other one way (agb_common at the bottom, imports no other agb package), no
package imports another's private module or name, and no package reads
another's parameter file by its short name (``load("agb_plant_sim:plant")``,
not ``load("plant")``, outside agb_plant_sim). ``scripts/import_graph.py``
prints the graph. Plus the registration of the config folders and the shims
left at the old paths."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "scripts" / "import_graph.py")
assert _spec and _spec.loader
import_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(import_graph)

#: the order packages may import in (each only from those before it)
LAYERS = ("agb_common", "agb_plant_sim", "agb_controller", "agb_identification", "agb_tools")


@pytest.fixture(scope="module")
def graph() -> dict:
    return import_graph.scan(ROOT)


def test_packages_import_downwards_only(graph: dict) -> None:
    up = [f"{s} -> {t} ({k})" for s, t, k, _ in graph["edges"] if LAYERS.index(t) > LAYERS.index(s)]
    assert not up, up
    assert not graph["common_imports_up"]


def test_no_private_module_or_name_of_another_package(graph: dict) -> None:
    assert not graph["private_imports"], graph["private_imports"]


def test_no_yaml_of_another_package_by_short_name(graph: dict) -> None:
    assert not graph["short_name_yaml"], (
        "name another package's parameter file as '<package>:<name>', e.g. load(\"agb_plant_sim:plant\"):\n"
        + "\n".join(graph["short_name_yaml"]))


def test_each_package_registers_its_config_folder() -> None:
    from agb_common.params import config_packages, config_path, owner_of

    pk = config_packages()
    for pkg in ("agb_plant_sim", "agb_controller", "agb_identification"):
        assert pkg in pk, pk
        for f in sorted((ROOT / pkg / pkg / "config").glob("*.yaml")):
            assert owner_of(f.stem) == pkg
            assert config_path(f"{pkg}:{f.stem}").read_bytes() == f.read_bytes()
    assert pk["agb_plant_sim"] == "agb_plant_sim.calibration:apply_calibration"


def test_qualified_and_short_names_load_the_same_calibrated_values() -> None:
    from agb_common.params import load
    from agb_plant_sim.calibration import CALIBRATED_FILES, calibration_overrides

    touched = [f for f in CALIBRATED_FILES if calibration_overrides(f)]
    assert touched, "the calibration set in force changes none of the plant's files"
    for f in CALIBRATED_FILES:
        a, b = load(f), load(f"agb_plant_sim:{f}")
        assert a.to_dict() == b.to_dict() and a.source == b.source
        raw = load(str(a.source))                                # a path: read as it is, no calibration
        assert (raw.to_dict() != a.to_dict()) == (f in touched), f


def test_old_paths_still_work() -> None:
    """Re-export shims for branches written against the old layout."""
    from agb_common import discretize, params
    from agb_plant_sim import calibration
    from agb_plant_sim import discretize as old_d
    from agb_plant_sim import params as old_p

    assert old_p.load is params.load and old_p.Params is params.Params and old_p.ParamError is params.ParamError
    assert old_p.active_calibration is calibration.active_calibration
    assert old_p._calibration_doc is calibration.calibration_doc
    assert old_d.zoh is discretize.zoh and old_d.polynomial_hold is discretize.polynomial_hold


@pytest.mark.ros
def test_old_ros_common_path_still_works() -> None:
    from agb_common import qos, ros_common
    from agb_plant_sim import ros_common as old

    assert old.STREAM_SUB is qos.STREAM_SUB and old.run_node is ros_common.run_node
    assert old._one_line is ros_common._one_line                 # module __getattr__ forwards the rest


@pytest.mark.ros
def test_old_loop_paths_still_work() -> None:
    """loop_link, loop_auth, diagnostics moved to agb_common (issue 13): same objects at the old paths."""
    from agb_common import diagnostics, loop_auth, loop_link
    from agb_plant_sim import diagnostics as old_diag
    from agb_plant_sim import loop_auth as old_auth
    from agb_plant_sim import loop_link as old_link

    assert old_link.LoopLink is loop_link.LoopLink and old_link.CallGuard is loop_link.CallGuard
    assert old_link._fqn is loop_link._fqn                       # module __getattr__ forwards the privates
    assert old_auth.LoopAuth is loop_auth.LoopAuth and old_auth.sign_request is loop_auth.sign_request
    assert old_auth._HEAD is loop_auth._HEAD
    assert old_diag.Diagnostics is diagnostics.Diagnostics and old_diag.WARN == diagnostics.WARN
    assert old_diag._text is diagnostics._text


def test_import_graph_script_runs() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "import_graph.py")], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "another package's YAML by short name: 0" in r.stdout
