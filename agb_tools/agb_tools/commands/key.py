"""``agb key new PATH``: a loop key file for nodes started as separate processes.

The file holds 32 random bytes as hex, mode 0600 (never overwritten). Give it
to every node of the loop (``--ros-args -p loop_key_file:=PATH``, or
``AGB_LOOP_KEY_FILE=PATH`` in their environment): they then sign and check
every loop message (README "Start-up, pairing and threat model"). ``agb runup``
makes its own key per run and needs none.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from agb_tools.cli import Result, UserError


def register(sub: Any, common: Any) -> None:
    p = sub.add_parser("key", help="loop key files (message authentication of the loop)")
    ss = p.add_subparsers(dest="action", required=True)
    s = ss.add_parser("new", parents=[common], help="write a new random loop key (mode 0600)")
    s.add_argument("path", type=Path, help="key file to create (must not exist)")
    s.set_defaults(func=new)


def new(args: Any) -> Result:
    from agb_common.loop_auth import KeyError_, write_key
    try:
        write_key(args.path)
    except FileExistsError:
        raise UserError(f"{args.path} exists: a loop key is never overwritten (remove it first)") from None
    except (OSError, KeyError_) as exc:
        raise UserError(f"cannot write loop key {args.path}: {exc}") from None
    text = (f"loop key written to {args.path} (mode 0600). Start each node with\n"
            f"  --ros-args -p loop_key_file:={args.path}\n"
            f"or export AGB_LOOP_KEY_FILE={args.path}")
    return Result({"path": str(args.path), "mode": "0600"}, text)
