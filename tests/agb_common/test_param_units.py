"""Every declared ROS parameter of every agb node has its unit and, where the
physics bounds it, its range in its ParameterDescriptor (the parameter
files' ``[unit] {range: reason}`` tags, agb_common/param_meta.py, and the
nodes' own Specs); a value outside the range is refused with the reason: at
start-up (``-p`` / ``--params-file``: the node does not start, one line) and
at run time (ROS's range check or the node's on-set callback)."""
from __future__ import annotations

import math
import re

import pytest
from rclpy.parameter import Parameter

from agb_common.param_meta import file_meta, parse_range, parse_tag
from agb_common.params import ParamError, load

pytestmark = pytest.mark.ros

#: declared by rclpy itself, not by agb
ROS_OWN = {"use_sim_time", "start_type_description_service"}
#: the units agb's parameters are in (SI, REP-103, plus rpm); "-": a pure number
BASE_UNITS = {"m", "s", "kg", "N", "V", "Pa", "Hz", "rad", "rpm"}
DESCRIPTION = re.compile(r"^\[(?P<unit>[^\[\]]+)\] \S")
FILES = {"PlantNode": "plant", "ValveNode": "valve", "ControllerNode": "controller",
         "IdentifierNode": "identification"}


def _nodes(tmp_path):
    """(class, constructor kwargs) of every agb node; the plant as the 2-DOF
    stand-in (its declared parameters do not depend on the model)."""
    from agb_controller.controller_node import ControllerNode
    from agb_identification.identifier_node import IdentifierNode
    from agb_plant_sim.plant_node import PlantNode
    from agb_plant_sim.valve_node import ValveNode
    from agb_tools.recorder_node import RecorderNode
    from agb_tools.runup_node import RunupNode
    ns = {"namespace": "/param_units"}                  # its own: no loop of another test hears these nodes
    return [(PlantNode, {**ns, "parameter_overrides": [Parameter("overrides", value=["model=equivalent_2dof"])]}),
            (ValveNode, ns), (ControllerNode, ns), (IdentifierNode, ns), (RunupNode, ns),
            (RecorderNode, {**ns, "bag": str(tmp_path / "bag")})]


def _unit_ok(unit: str) -> bool:
    if unit == "-":
        return True
    words = re.findall(r"[A-Za-z]+", unit)
    return bool(words) and all(w in BASE_UNITS for w in words) and re.fullmatch(r"[A-Za-z0-9 /^()\-]+", unit) is not None


def _outside(lo, hi, lo_open, hi_open):
    """A value just outside [lo, hi] (the bound itself when it is exclusive)."""
    if hi is not None:
        return hi if hi_open else hi + max(abs(hi), 1.0)
    return lo if lo_open else lo - max(abs(lo), 1.0)


def test_tags_parse_units_ranges_and_reasons_and_refuse_malformed_ones(tmp_path):
    m = parse_tag(" [m] {(0, 1e-3]: below the probes' range} a distance")
    assert (m.unit, m.lo, m.hi, m.lo_open, m.hi_open, m.why, m.text) == \
        ("m", 0.0, 1e-3, True, False, "below the probes' range", "a distance")
    assert m.interval == "(0, 0.001]"
    m = parse_tag("[V/(m s)] {[-1e6, inf): a gain} J4")
    assert m.unit == "V/(m s)" and m.lo == -1e6 and m.hi is None and m.interval == "[-1e+06, inf)"
    assert parse_tag("thesis sec. 2.1") is None and parse_tag("[rad] angle").lo is None
    for bad in ("[0, 1]", "[0; 1]: x", "[a, 1]: x", "[2, 1]: upside down", "[0, nan]: x"):
        with pytest.raises(ValueError):
            parse_range(bad)
    # a malformed tag in a file names the file, key and line; comments above a key and inline
    f = tmp_path / "x.yaml"
    f.write_text("a:\n  # [s] {[0, 1] no colon} a duration\n  b: 1.0\n")
    with pytest.raises(ParamError, match=r"x\.yaml: a\.b: .*line 3"):
        file_meta(f)
    f.write_text("a:\n  # text first\n  # [s] {[0, 1]: a duration} long\n  #   explanation\n  b: 1.0\n"
                 "  c: 2   # [-] {[1, inf): a count} inline\n  d: x\n")
    tags = file_meta(f)
    assert tags["a.b"].unit == "s" and tags["a.b"].hi == 1.0 and tags["a.c"].lo == 1.0 and "a.d" not in tags


def test_every_number_in_the_nodes_parameter_files_is_tagged_with_a_unit():
    """The files the nodes declare from: every number (and number list) has a
    known unit; a range's reason is never empty; the file value lies inside."""
    from agb_common.ros_common import file_leaves
    for name in FILES.values():
        p = load(name)
        tags = file_meta(p.source)
        for path, value in file_leaves(p):
            numeric = not isinstance(value, (str, bool)) and not (
                isinstance(value, list) and all(isinstance(x, (str, bool)) for x in value))
            if numeric:
                assert path in tags, f"{name}.yaml: {path} has no [unit] tag"
            if path not in tags:
                continue
            t = tags[path]
            assert _unit_ok(t.unit), f"{name}.yaml: {path}: unit {t.unit!r}"
            if t.interval:
                assert t.why, f"{name}.yaml: {path}: range without a reason"
                for v in value if isinstance(value, list) else [value]:
                    assert (t.lo is None or (v > t.lo if t.lo_open else v >= t.lo)) and \
                           (t.hi is None or (v < t.hi if t.hi_open else v <= t.hi)), (name, path, v, t.interval)


def test_every_declared_parameter_of_every_node_has_a_unit_and_its_range_in_the_descriptor(ros_context, tmp_path):
    counts = {}
    for cls, kw in _nodes(tmp_path):
        node = cls(context=ros_context, **kw)
        try:
            names = sorted(set(node._parameters) - ROS_OWN)
            tags = file_meta(load(FILES[cls.__name__]).source) if cls.__name__ in FILES else {}
            ranged = 0
            for name in names:
                d = node.describe_parameter(name)
                m = DESCRIPTION.match(d.description)
                assert m, f"{cls.__name__}: {name}: no [unit] in {d.description!r}"
                assert _unit_ok(m["unit"]), f"{cls.__name__}: {name}: unit {m['unit']!r}"
                t = tags.get(name)
                if t is not None:                       # the file's tag is what the descriptor says
                    assert m["unit"] == t.unit, (name, m["unit"], t.unit)
                    if t.interval:
                        assert f"range {t.interval}: {t.why}" in d.additional_constraints, name
                kind = node.get_parameter(name).type_
                rng = d.floating_point_range or d.integer_range
                if "range " in d.additional_constraints and kind in (Parameter.Type.DOUBLE, Parameter.Type.INTEGER):
                    assert rng, f"{cls.__name__}: {name}: a range in the text but none for ROS"
                if rng:
                    ranged += 1
                    v = node.get_parameter(name).value
                    assert rng[0].from_value <= v <= rng[0].to_value, (name, v)
            counts[cls.__name__] = (len(names), ranged)
        finally:
            node.destroy_node()
    # every node declares parameters, the physical ones with ranges
    assert all(n > 0 for n, _ in counts.values()), counts
    assert counts["PlantNode"][1] >= 30 and counts["ControllerNode"][1] >= 8 and counts["ValveNode"][1] >= 10, counts


def _ranged_specs(node):
    """(name, value outside the range) of every ranged parameter."""
    out = []
    for name in sorted(set(node._parameters) - ROS_OWN):
        d = node.describe_parameter(name)
        m = re.search(r"range ([\[(][^\]\)]*[\])]): ", d.additional_constraints)
        if not m:
            continue
        lo, hi, lo_open, hi_open, _ = parse_range(m[1] + ": x")
        v = node.get_parameter(name).value
        bad = _outside(lo, hi, lo_open, hi_open)
        if isinstance(v, int) and not isinstance(v, bool):
            bad = int(bad) if not math.isinf(bad) else None
        if bad is None:
            continue
        value = [float(bad)] * len(v) if isinstance(v, (list, tuple)) or hasattr(v, "__len__") else bad
        out.append((name, value))
    return out


def test_a_value_outside_the_range_is_refused_at_start_up_and_at_run_time_with_the_reason(ros_context, tmp_path):
    refused_at_start = refused_live = 0
    for cls, kw in _nodes(tmp_path):
        probe = cls(context=ros_context, **kw)
        try:
            specs = _ranged_specs(probe)
            live = [(n, v) for n, v in specs if not probe.describe_parameter(n).read_only]
            for name, value in live:                     # run time: refused, nothing changes
                before = probe.get_parameter(name).value
                res = probe.set_parameters([Parameter(name, value=value)])[0]
                assert not res.successful, (cls.__name__, name, value)
                assert name in res.reason and ("out of range" in res.reason or "must be" in res.reason), res.reason
                after = probe.get_parameter(name).value
                assert list(after) == list(before) if hasattr(after, "__len__") else after == before
                refused_live += 1
        finally:
            probe.destroy_node()
        for name, value in specs:                            # start-up: -p name:=value
            kw2 = dict(kw)
            if cls.__name__ == "RecorderNode":
                kw2["bag"] = str(tmp_path / f"bag_{refused_at_start}")
            kw2["parameter_overrides"] = list(kw.get("parameter_overrides", [])) + [Parameter(name, value=value)]
            with pytest.raises(ParamError) as err:
                cls(context=ros_context, **kw2)
            text = str(err.value)
            assert f"parameter {name}:" in text and "must be" in text and "got" in text, text
            assert "(" in text.split("must be", 1)[1], f"no reason in {text!r}"   # the range's provenance
            refused_at_start += 1
    assert refused_at_start >= 60 and refused_live >= 8, (refused_at_start, refused_live)
