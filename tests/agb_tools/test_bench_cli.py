"""`agb bench` plumbing (issue 10): figures with their floors reach --json; nothing timed.

A stand-in bench folder holds one script built on bench/benchlib.py, so the test checks
the protocol (text without the BENCH_JSON line; the parsed report in the JSON) and
benchlib's ratio arithmetic, not any machine speed.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = '''
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchlib import Report
r = Report("demo")
r.add("fast thing", 0.002, floor=0.2, floor_label="slow reference", ratio_label="x faster than ref")
r.add("loop step", 3e-4, floor=2e-4, floor_label="budget")
r.note("a note")
r.emit()
'''


def test_bench_report_reaches_json(tmp_path, capsys):
    from agb_tools.cli import main
    shutil.copy(ROOT / "bench" / "benchlib.py", tmp_path / "benchlib.py")
    (tmp_path / "bench_demo.py").write_text(SCRIPT)
    assert main(["bench", "demo", "--bench-dir", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "BENCH_JSON" not in text and "fast thing" in text and "100.00x faster than ref" in text
    assert "1.50x the floor" in text
    assert main(["bench", "demo", "--bench-dir", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rep = doc["benchmarks"]["demo"]["report"]
    assert rep["benchmark"] == "demo" and rep["notes"] == ["a note"]
    f1, f2 = rep["figures"]
    assert abs(f1["ratio"] - 100.0) < 1e-9 and f1["floor_s"] == 0.2
    assert abs(f2["ratio"] - 1.5) < 1e-12 and f2["ratio_label"] == "x the floor"
    assert rep["host"]["threads"] == "1"                 # agb bench pins BLAS threads
