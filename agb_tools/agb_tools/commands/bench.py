"""``agb bench [NAME ...]``: run the benchmark scripts ``bench/bench_NAME.py``.

Benchmarks print timings and ratios; they are not tests. Each runs in its
own process with BLAS/OpenMP pinned to one thread (timings on these 2-core
machines vary 3-15x otherwise). A script reports each figure with the floor it
is compared against, measured in the same run (``bench/benchlib.py``), and ends
with a ``BENCH_JSON {...}`` line: collected here as the ``--json`` data and left
out of the text.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from agb_tools.cli import Result, SubParsers, UserError


def register(sub: SubParsers, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("bench", parents=[common], help="run benchmarks (bench/bench_*.py)")
    p.add_argument("names", nargs="*", help="benchmarks to run (default: all); e.g. rotor bearing ros_loop")
    p.add_argument("--bench-dir", type=Path, default=None,
                   help="folder of bench_*.py scripts (default: ./bench, else the checkout's)")
    p.set_defaults(func=run)


def _bench_dir(arg: Path | None) -> Path:
    for cand in [arg, Path.cwd() / "bench", Path(__file__).resolve().parents[3] / "bench"]:
        if cand is not None and cand.is_dir():
            return cand
    raise UserError("no bench/ folder found: run from the agb checkout or pass --bench-dir")


def run(args: argparse.Namespace) -> Result:
    folder = _bench_dir(args.bench_dir)
    scripts = {p.stem[len("bench_"):]: p for p in sorted(folder.glob("bench_*.py"))}
    names = args.names or list(scripts)
    unknown = [n for n in names if n not in scripts]
    if unknown:
        raise UserError(f"unknown benchmark(s) {unknown}; available: {', '.join(scripts)}")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    outputs: dict[str, dict[str, Any]] = {}
    lines: list[str] = []
    for n in names:
        proc = subprocess.run([sys.executable, str(scripts[n])], env=env, capture_output=True, text=True)
        text, report = _split(proc.stdout)
        outputs[n] = {"returncode": proc.returncode, "output": text, "report": report}
        lines.append(f"== bench {n} ({scripts[n]}) ==\n{text.rstrip()}")
        if proc.returncode:
            lines.append(f"   FAILED ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    return Result({"benchmarks": outputs}, "\n".join(lines))


def _split(stdout: str) -> tuple[str, Any]:
    """(text without the BENCH_JSON line, the parsed report or None)."""
    keep: list[str] = []
    report = None
    for ln in stdout.splitlines():
        if ln.startswith("BENCH_JSON "):
            try:
                report = json.loads(ln[len("BENCH_JSON "):])
            except ValueError:
                keep.append(ln)
        else:
            keep.append(ln)
    return "\n".join(keep), report
