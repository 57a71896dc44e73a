"""The numerical cores import without rclpy: in a fresh interpreter with
``rclpy`` blocked (``sys.modules["rclpy"] = None``) every module of the agb
packages imports, except the thin ROS layer (the ``*_node`` modules, the loop
link and the node helpers). A core that starts importing rclpy, directly or
through another package's node module, fails here."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

PACKAGES = ("agb_common", "agb_plant_sim", "agb_controller", "agb_identification", "agb_tools")

#: modules that are the ROS layer by design (besides every ``*_node`` module)
ROS_LAYER = {"agb_common.loop_link", "agb_common.ros_common", "agb_common.qos"}

PROBE = r"""
import importlib, importlib.util, json, pkgutil, sys
sys.modules["rclpy"] = None
out = {"ok": [], "failed": {}}
for pkg in PACKAGES:
    if importlib.util.find_spec(pkg) is None:
        continue
    p = importlib.import_module(pkg)
    for m in pkgutil.walk_packages(p.__path__, pkg + "."):
        if m.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(m.name)
            out["ok"].append(m.name)
        except ImportError as e:
            out["failed"][m.name] = str(e)
print(json.dumps(out))
"""


def test_every_core_module_imports_with_rclpy_blocked(tmp_path: Path) -> None:
    code = f"PACKAGES = {PACKAGES!r}\n{PROBE}"
    # from an empty folder: the checkout's colcon folders (agb_*/setup.py) must not shadow the packages
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    ros_layer = {m for m in res["failed"] if m.rsplit(".", 1)[-1].endswith("_node") or m in ROS_LAYER}
    cores_failing = {m: e for m, e in res["failed"].items() if m not in ros_layer}
    assert not cores_failing, f"core modules that need rclpy: {cores_failing}"
    assert len(res["ok"]) >= 60, res["ok"]        # the walk found the cores
