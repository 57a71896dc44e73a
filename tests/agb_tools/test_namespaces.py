"""Two rigs in one ROS domain: `agb runup --namespace` keeps their nodes and
topics apart, so two run-ups at once do not hear each other (no foreign
message counted by any node, each bag holds its own rig's topics only, every
step once, from one plant session)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def test_two_runups_in_one_domain_with_different_namespaces_do_not_cross_talk(tmp_path):
    from agb_tools.bag import read_bag
    from agb_tools.runup import HEALTH
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(100 + os.getpid() % 100)))
    procs = {}
    for ns in ("rig_a", "rig_b"):
        procs[ns] = subprocess.Popen(
            [sys.executable, "-m", "agb_tools", "runup", "--modes", "off", "--from", "1000", "--to", "1500",
             "--rate", "20000", "--namespace", f"/{ns}", "--set", "model=equivalent_2dof", "--json",
             "--out", str(tmp_path / ns)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = {}
    for ns, p in procs.items():
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-2000:]
        results[ns] = json.loads(out)
    for ns, res in results.items():
        run = res["modes"]["off"]
        assert res["namespace"] == f"/{ns}"
        assert run["foreign_messages"] == 0 and run["missed_commands"] == 0
        bag = read_bag(tmp_path / ns / "bags" / "runup_off")
        # its own topics only, besides ROS's domain-wide /parameter_events and /diagnostics, whose
        # messages name their node (the other rig's may be in them too: ros2 bag record does the same)
        assert bag and all(t.startswith(f"/{ns}/") for t in bag if t not in HEALTH)
        assert {f"/{ns}/{n}" for n in ("plant", "controller", "runup", "recorder")} <= \
            {s.name.split(":")[0] for _, m in bag["/diagnostics"] for s in m.status}
        disp = bag[f"/{ns}/displacement"]
        steps = np.array([m.step for _, m in disp])
        assert np.array_equal(steps, np.arange(len(steps))) and len(steps) == run["steps"]
        assert len({m.tag.session for _, m in disp}) == 1                   # one plant: its own
    sessions = [{m.tag.session for _, m in read_bag(tmp_path / ns / "bags" / "runup_off")[f"/{ns}/speed"]}
                for ns in results]
    assert sessions[0].isdisjoint(sessions[1])
