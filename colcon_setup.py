"""setup.py of each agb ament_python package in a colcon workspace.

``agb_<pkg>/setup.py`` is a symlink to this file: colcon (ament_python) runs it
from the package folder, so the folder name is the package name. Executables
come from ``[tool.agb.nodes.<pkg>]`` of the top-level ``pyproject.toml`` (one
source of truth for pip and colcon) and are installed as
``<prefix>/lib/<pkg>/<exe>``, where ``ros2 run`` looks.
"""
import os
import tomllib
from pathlib import Path

from setuptools import find_packages, setup

here = Path(os.path.abspath(__file__)).parent      # the symlink's folder
pkg = here.name
project = tomllib.loads((here.parent / "pyproject.toml").read_text())
nodes = project["tool"]["agb"]["nodes"].get(pkg, {})
scripts = project["project"]["scripts"]
config_ep = project["project"].get("entry-points", {}).get("agb.config", {})   # agb_common.params

os.chdir(here)
setup(
    name=pkg,
    version=project["project"]["version"],
    packages=find_packages(include=[pkg, f"{pkg}.*"]),
    package_data={pkg: ["config/*.yaml", "config/*.json", "config/*.xml", "py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{pkg}"]),
        (f"share/{pkg}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    # opt-in extras of agb_tools (pyproject's optional dependencies): sweep (Dask, Parquet), live (Foxglove)
    extras_require={"test": ["pytest"], **({k: project["project"]["optional-dependencies"][k] for k in ("sweep", "live")}
                                          if pkg == "agb_tools" else {})},
    zip_safe=False,
    entry_points={"console_scripts": [f"{exe}={scripts[cs]}" for exe, cs in nodes.items()]
                  + (["agb=agb_tools.cli:main"] if pkg == "agb_tools" else []),
                  "agb.config": [f"{pkg} = {config_ep[pkg]}"] if pkg in config_ep else []},
    options={"install": {"install_scripts": f"$base/lib/{pkg}"},
             "develop": {"script_dir": f"$base/lib/{pkg}"}},
)
