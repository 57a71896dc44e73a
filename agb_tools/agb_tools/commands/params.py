"""``agb params show NAME``: print a parameter file after overrides."""
from __future__ import annotations

import argparse

import yaml

from agb_common.params import config_path, load
from agb_tools.cli import Result, SubParsers


def register(sub: SubParsers, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("params", help="inspect parameter files")
    ss = p.add_subparsers(dest="action", required=True)
    s = ss.add_parser("show", parents=[common], help="print a parameter file with overrides applied")
    s.add_argument("name", help="file name (rotor, bearing, valve, ...) or path")
    s.set_defaults(func=show)


def show(args: argparse.Namespace) -> Result:
    params = load(args.name, args.overrides)
    data = params.to_dict()
    return Result({"file": str(config_path(args.name)), "params": data},
                  f"# {config_path(args.name)}\n" + yaml.safe_dump(data, sort_keys=False))
