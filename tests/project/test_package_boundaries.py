"""Package boundaries (issue 13), from the source: the packages import each
other one way (agb_common at the bottom, imports no other agb package), no
package imports another's private module or name, and no package reads
another's parameter file by its short name (``load("agb_plant_sim:plant")``,
not ``load("plant")``, outside agb_plant_sim). ``scripts/import_graph.py``
prints the graph. Plus the registration of the config folders, and one home
for each module moved into agb_common."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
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


#: modules moved from agb_plant_sim into agb_common (issue 13)
MOVED = ("params", "discretize", "ros_common", "loop_link", "loop_auth", "diagnostics")


def test_moved_modules_have_one_home() -> None:
    """The re-export shims left at ``agb_plant_sim.<name>`` while other branches
    caught up are gone (nothing imports them any more): one path per module."""
    for name in MOVED:
        assert (ROOT / "agb_common" / "agb_common" / f"{name}.py").is_file(), name
        assert not (ROOT / "agb_plant_sim" / "agb_plant_sim" / f"{name}.py").exists(), name
        assert importlib.util.find_spec(f"agb_plant_sim.{name}") is None, name
        assert importlib.util.find_spec(f"agb_common.{name}") is not None, name


def test_import_graph_script_runs() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "import_graph.py")], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "another package's YAML by short name: 0" in r.stdout


def test_tests_are_arranged_like_the_source() -> None:
    """tests/<package>/ per package (agb_msgs included), tests/faults/ for the fault
    matrix across nodes, tests/project/ for repo-wide checks; none left at the top."""
    allowed = set(LAYERS) | {"agb_msgs", "faults", "project"}
    tests = ROOT / "tests"
    top = sorted(p.name for p in tests.glob("test_*.py"))
    assert not top, f"test files at the top of tests/: {top} (move them to tests/<package>/)"
    folders = {p.parent.relative_to(tests).parts[0] for p in tests.rglob("test_*.py")}
    assert folders <= allowed, folders - allowed
    assert set(LAYERS) <= folders

