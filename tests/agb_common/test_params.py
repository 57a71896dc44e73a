"""Parameter files: clear errors naming the file and the key, overrides."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from agb_common.params import ParamError, load


def test_override_and_typed_access():
    p = load("plant", ["equivalent_2dof.mass=3.5", "limits.displacement=1e-5"])
    assert p.float("equivalent_2dof.mass") == 3.5
    assert p.float("limits.displacement") == 1e-5       # YAML 1.2 float without a dot


def test_unknown_override_key_names_file_and_key():
    with pytest.raises(ParamError, match=r"plant\.yaml: equivalent_2dof\.mas: unknown key"):
        load("plant", ["equivalent_2dof.mas=3.5"])


def test_missing_file():
    with pytest.raises(ParamError, match="not found"):
        load("no_such_params")


def test_malformed_yaml_names_file(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(ParamError, match=r"broken\.yaml: malformed YAML"):
        load(str(f))


def test_bad_value_names_key(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("geometry:\n  clearance: -25e-6\n  name: x\n")
    p = load(str(f))
    with pytest.raises(ParamError, match=r"p\.yaml: geometry\.clearance: must be > 0"):
        p.float("geometry.clearance", positive=True)
    with pytest.raises(ParamError, match=r"geometry\.name: expected a number"):
        p.float("geometry.name")
    with pytest.raises(ParamError, match=r"geometry\.length: missing key"):
        p.float("geometry.length")


def test_digest_tracks_values():
    assert load("plant").digest() == load("plant").digest()
    assert load("plant").digest() != load("plant", ["unbalance.me=1e-6"]).digest()


def _agb(*args):
    return subprocess.run([sys.executable, "-m", "agb_tools.cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_reports_bad_override_without_traceback():
    r = _agb("params", "show", "plant", "--set", "equivalent_2dof.mas=1")
    assert r.returncode == 2
    assert "equivalent_2dof.mas" in r.stderr and "plant.yaml" in r.stderr
    assert "Traceback" not in r.stderr


def test_cli_json_output():
    r = _agb("params", "show", "controller", "--json", "--set", "pid.kp=[1.0, 2.0]")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["params"]["pid"]["kp"] == [1.0, 2.0]


def test_parsed_yaml_is_memoised_by_text_and_each_call_gets_its_own_copy(tmp_path):
    """Issue 10: yaml_load keeps the parsed document of a text (a run-up's nodes load the
    same files ~25 times): a caller changing its document changes nobody else's, and a
    changed file is parsed anew."""
    from agb_common import params as P
    text = "a:\n  b: [1, 2.5e-6]\n  c: {d: x}\n"
    one, two = P.yaml_load(text), P.yaml_load(text)
    assert one == two == {"a": {"b": [1, 2.5e-6], "c": {"d": "x"}}} and one is not two
    one["a"]["b"].append(3)
    one["a"]["c"]["d"] = "changed"
    assert P.yaml_load(text) == {"a": {"b": [1, 2.5e-6], "c": {"d": "x"}}}
    f = tmp_path / "p.yaml"
    f.write_text("s:\n  v: 1.0\n")
    assert load(str(f)).float("s.v") == 1.0
    f.write_text("s:\n  v: 2.0\n")
    assert load(str(f)).float("s.v") == 2.0
    for i in range(P._PARSED_MAX + 10):                 # bounded
        P.yaml_load(f"k: {i}\n")
    assert len(P._PARSED) <= P._PARSED_MAX
