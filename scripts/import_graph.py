#!/usr/bin/env python3
"""Import graph of the agb packages, from the source (AST, nothing imported).

    python scripts/import_graph.py [ROOT] [--json]

Prints which package imports which (at module level, and inside functions:
lazy), and the boundary findings that tests/project/test_package_boundaries.py keeps
at zero:

* a cross-package import of a private module or name (``_x``);
* a parameter file of another package read by its short name
  (``load("plant")`` outside agb_plant_sim; say ``load("agb_plant_sim:plant")``);
* an import of agb_common that reaches up into another agb package.
"""
from __future__ import annotations

import ast
import json
import sys
from collections import defaultdict
from pathlib import Path

PACKAGES = ("agb_common", "agb_plant_sim", "agb_controller", "agb_identification", "agb_tools")


def _modules(root: Path):
    for pkg in PACKAGES:
        base = root / pkg / pkg
        if not base.is_dir():
            continue
        for f in sorted(base.rglob("*.py")):
            rel = f.relative_to(root / pkg).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield pkg, ".".join(parts), f


def _config_owners(root: Path) -> dict[str, str]:
    return {f.stem: pkg for pkg in PACKAGES for f in sorted((root / pkg / pkg / "config").glob("*.yaml"))}


def scan(root: Path) -> dict:
    owners = _config_owners(root)
    edges: dict[tuple[str, str, str], int] = defaultdict(int)
    private, yaml_reads = [], []
    for pkg, mod, f in _modules(root):
        tree = ast.parse(f.read_text(), str(f))
        toplevel = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            targets: list[tuple[str, list[str]]] = []
            if isinstance(node, ast.Import):
                targets = [(a.name, []) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [(node.module, [a.name for a in node.names])]
            for target, names in targets:
                tpkg = target.split(".")[0]
                if tpkg not in PACKAGES or tpkg == pkg:
                    continue
                kind = "module level" if id(node) in toplevel else "lazy"
                edges[(pkg, tpkg, kind)] += 1
                priv = [p for p in target.split(".")[1:] if p.startswith("_")]
                priv += [n for n in names if n.startswith("_")]
                if priv:
                    private.append(f"{mod} imports {target}: {', '.join(priv)}")
            if (isinstance(node, ast.Call) and isinstance(node.func, (ast.Name, ast.Attribute))
                    and (node.func.id if isinstance(node.func, ast.Name) else node.func.attr) in ("load", "_load", "config_path")
                    and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                name = node.args[0].value
                short = name[:-5] if name.endswith(".yaml") else name
                if ":" not in short and "/" not in short and owners.get(short, pkg) != pkg:
                    yaml_reads.append(f"{mod}:{node.lineno} reads {owners[short]}'s {short!r} by short name")
    common_up = sorted(f"agb_common imports {t} ({k})" for (s, t, k) in edges if s == "agb_common")
    return {"edges": sorted([s, t, k, n] for (s, t, k), n in edges.items()),
            "private_imports": private, "short_name_yaml": yaml_reads, "common_imports_up": common_up}


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    root = Path(args[0]) if args else Path(__file__).resolve().parents[1]
    res = scan(root)
    if "--json" in argv:
        print(json.dumps(res, indent=1))
        return 0
    print(f"import graph of {root} (package -> package: imports at module level / lazy, inside functions)")
    table: dict[tuple[str, str], dict[str, int]] = defaultdict(dict)
    for s, t, k, n in res["edges"]:
        table[(s, t)][k] = n
    for (s, t), kinds in sorted(table.items()):
        print(f"  {s:20s} -> {t:20s} {kinds.get('module level', 0):3d} / {kinds.get('lazy', 0):3d}")
    for key, title in (("private_imports", "private modules/names of another package"),
                       ("short_name_yaml", "another package's YAML by short name"),
                       ("common_imports_up", "agb_common importing another agb package")):
        print(f"{title}: {len(res[key])}")
        for line in res[key]:
            print(f"  {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
