"""Tally of run-ups with every node in its own process (issue 9 must-show).

Each run starts the plant, the valve node, the controller, the run-up and the
recorder as five OS processes (the console scripts `ros2 run` executes; see
agb_tools/process_runup.py), waits for them to finish, and checks the bag with
`agb bag info --json`: complete, every step of every per-step loop topic
(displacement, speed, valve_command, valve_state) from 0 to the plant's last
step exactly once, no loss or repeat counted. Prints one line per run and the
tally; exit status 0 only if every run passed.

    .venv/bin/python scripts/runup_processes.py --runs 10 [--mode pid] [--out DIR] [--order plant,valve,...]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

from agb_tools.process_runup import expected_steps, missing_steps, run_in_processes
from agb_tools.runup import RunupConfig

ORDER = ["recorder", "runup", "controller", "valve", "plant"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--mode", default="pid")
    ap.add_argument("--from", dest="start", type=float, default=6000.0)
    ap.add_argument("--to", dest="end", type=float, default=7000.0)
    ap.add_argument("--rate", type=float, default=5000.0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--order", default="shuffle",
                    help="start order, comma-separated roles, or 'shuffle' (a new random order each run)")
    a = ap.parse_args()
    out = a.out or Path(tempfile.mkdtemp(prefix="agb_runup_processes_"))
    rng = random.Random(1)
    passed = 0
    for i in range(a.runs):
        order = rng.sample(ORDER, len(ORDER)) if a.order == "shuffle" else a.order.split(",")
        ns = f"/proc{os.getpid()}_{i}"
        cfg = RunupConfig(mode=a.mode, start_rpm=a.start, end_rpm=a.end, rate_rpm_s=a.rate, dwell=0.02, hold=0.02,
                          bag=out / f"run{i}", namespace=ns)
        run = run_in_processes(cfg, order=order)
        steps = expected_steps(cfg)
        r = subprocess.run([sys.executable, "-m", "agb_tools", "bag", "info", str(cfg.bag), "--json"],
                           capture_output=True, text=True)
        problems = [] if run.ok else [f"exit codes {run.returncodes}" + (f", hung: {run.hung}" if run.hung else "")]
        if r.returncode != 0:
            problems.append(f"agb bag info: {r.stderr.strip()[-300:]}")
        else:
            problems += missing_steps(json.loads(r.stdout), ns, steps)
        passed += not problems
        print(f"run {i + 1:2d}/{a.runs}: {'ok  ' if not problems else 'FAIL'} {steps} steps, "
              f"wall {run.wall_time:5.1f} s, started {','.join(order)}"
              + ("" if not problems else " -- " + "; ".join(problems)), flush=True)
    print(f"separate-process run-ups complete with no missing step: {passed} of {a.runs} (bags in {out})")
    return 0 if passed == a.runs else 1


if __name__ == "__main__":
    raise SystemExit(main())
