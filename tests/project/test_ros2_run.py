"""`ros2 run <pkg> <exe>` compatibility, checked the way ros2cli does it.

ros2cli (jazzy) resolves ``get_package_prefix(pkg)`` through the ament index,
walks ``<prefix>/lib/<pkg>`` (skipping dot-folders), keeps executable files
whose basename equals ``exe`` exactly (more than one is an error) and runs
``[path] + argv``.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
NODES = [(pkg, exe) for pkg, exes in PROJECT["tool"]["agb"]["nodes"].items() for exe in exes]


def ros2_run_lookup(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix
    prefix = get_package_prefix(pkg)
    base = os.path.join(prefix, "lib", pkg)
    found = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        for f in filenames:
            p = os.path.join(dirpath, f)
            if f == exe and os.access(p, os.X_OK):
                found.append(p)
    assert len(found) == 1, f"ros2 run {pkg} {exe}: found {found}"
    return found[0]


def test_every_package_is_in_the_ament_index():
    from ament_index_python.packages import get_package_share_directory
    for pkg in ["agb_msgs", *PROJECT["tool"]["agb"]["nodes"]]:
        share = Path(get_package_share_directory(pkg))
        assert (share / "package.xml").is_file(), pkg


@pytest.mark.parametrize("pkg,exe", NODES)
def test_ros2_run_finds_every_executable(pkg, exe):
    path = ros2_run_lookup(pkg, exe)
    script = PROJECT["tool"]["agb"]["nodes"][pkg][exe]
    assert script in PROJECT["project"]["scripts"], f"{exe}: console script {script} not declared"
    console = Path(sys.prefix) / "bin" / script
    assert console.is_file() and os.access(console, os.X_OK), console
    assert script in Path(path).read_text()     # the wrapper runs exactly that console script


def test_every_wrapper_is_declared_and_installed():
    data_files = PROJECT["tool"]["setuptools"]["data-files"]
    for pkg, exe in NODES:
        assert f"{pkg}/ros2run/{exe}" in data_files[f"lib/{pkg}"], (pkg, exe)
    on_disk = {(p.parent.parent.name, p.name) for p in ROOT.glob("agb_*/ros2run/*")}
    assert on_disk == set(NODES)


def test_console_scripts_resolve():
    import importlib
    for name, target in PROJECT["project"]["scripts"].items():
        mod, func = target.split(":")
        assert callable(getattr(importlib.import_module(mod), func)), name


def test_ros2_run_plant_node_with_ros_args_publishes(executor, ros_context):
    """Start the plant through the ros2-run path with --ros-args (namespace,
    parameters) and receive its displacement messages in this process."""
    from rclpy.node import Node

    from agb_msgs.msg import DiscDisplacement

    ns = f"/t{os.getpid()}"
    got = []
    probe = Node("probe", context=ros_context)
    # the project's stream reader (keep-all): a keep-last-100 reader behind a free-running
    # plant drops samples whenever this process is descheduled for 100 steps (a loaded
    # machine), which showed as "steps must be consecutive"
    from agb_common.qos import STREAM_SUB
    probe.create_subscription(DiscDisplacement, f"{ns}/displacement", got.append, STREAM_SUB)
    executor.add_node(probe)
    path = ros2_run_lookup("agb_plant_sim", "plant_node")
    proc = subprocess.Popen([path, "--ros-args", "-r", f"__ns:={ns}", "-p", "lockstep:=false",
                             "-p", "duration:=5.0", "-p", "tick:=0.002"],
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ok = executor.spin_until(lambda: len(got) >= 20, timeout=30.0)
        assert ok, f"no displacement from plant_node (exit {proc.poll()})"
        steps = [m.step for m in got]
        assert all(b - a == 1 for a, b in zip(steps, steps[1:])), "steps must be consecutive"
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err      # SIGTERM is a clean stop


def test_bad_parameter_file_is_a_clear_error():
    path = ros2_run_lookup("agb_plant_sim", "plant_node")
    proc = subprocess.run([path, "--ros-args", "-p", "params_file:=/nonexistent/plant.yaml"],
                          env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "/nonexistent/plant.yaml" in proc.stderr and "not found" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_agb_msgs_import_without_extra_environment():
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    proc = subprocess.run([sys.executable, "-c", "import agb_msgs.msg, agb_msgs.srv; print('ok')"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr
