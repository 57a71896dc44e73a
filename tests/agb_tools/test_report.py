"""`agb report`: one self-contained HTML page of a run, parsed back: every
number in a table with a unit column and a source, every figure embedded as a
PNG data URI, nothing fetched from outside, and the numbers those of the
analysis they cite."""
from __future__ import annotations

import base64
import fnmatch
import json
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def run_out(tmp_path_factory):
    from agb_tools.runup import RunupConfig, run_runup
    out = tmp_path_factory.mktemp("report")
    run_runup(RunupConfig(mode="off", start_rpm=1000, end_rpm=3000, rate_rpm_s=10000, dwell=0.02, hold=0.02,
                          bag=out / "bags" / "runup_off", namespace="/rp",
                          plant_overrides=["model=equivalent_2dof"]))
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq
    (out / "sweep_demo").mkdir()
    pq.write_table(pa.table({"clearance": [2e-5, 3e-5], "kp": [-1e5, -1e5], "key": ["a", "b"],
                             "crit1_rpm": [7400.0, 7000.0], "cl_zeta1": [0.23, 0.25], "gm_up": [2.5, 2.1],
                             "cl_stable": [True, True], "error": ["", ""]}), out / "sweep_demo" / "results.parquet")
    return out


def test_report_is_one_self_contained_page_with_sourced_numbers(run_out, capsys):
    from agb_tools.cli import main
    from agb_tools.report import page_tables
    assert main(["report", "--out", str(run_out), "--json", "--set", "model=equivalent_2dof"]) == 0
    doc = json.loads(capsys.readouterr().out)
    page = (run_out / "report.html").read_text()
    p = page_tables(page)
    assert p["external"] == []                                    # self-contained: no links, scripts
    assert "Run-up bag runup_off" in p["headings"] and "Sweep sweep_demo" in p["headings"]
    assert len(p["images"]) == doc["figures"] >= 4
    for src in p["images"]:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [r for t in p["tables"] for r in t[1:]]
    assert len(rows) == doc["numbers"] and all(len(r) == 4 and r[3] for r in rows)   # each with its source
    # the peak in the page is the analysis' own
    assert main(["analyze", "--bag", str(run_out / "bags" / "runup_off"), "--json", "--no-plot",
                 "--out", str(run_out)]) == 0
    peak = json.loads(capsys.readouterr().out)["peak_radial_m"] * 1e6
    got = {r[0]: r for r in rows}
    assert got["peak radial disc displacement"][1] == f"{peak:.4g}" and got["peak radial disc displacement"][2] == "µm"
    assert got["bag complete"][1] == "yes" and got["samples lost (step gaps)"][1] == "0"
    assert got["crit1_rpm: min / median / max"][1] == "7000 / 7200 / 7400"


def test_nothing_to_report_is_a_one_line_error(tmp_path, capsys):
    from agb_tools.cli import main
    assert main(["report", "--out", str(tmp_path)]) == 2
    assert "nothing to report" in capsys.readouterr().err


def _readme_figure_table() -> list[tuple[list[str], list[str]]]:
    """(agb commands, files) of each row of the README's table "Figures of the thesis
    that the commands regenerate" (optional arguments in [...] taken as written)."""
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = text.split("Figures of the thesis that the commands regenerate", 1)[1]
    rows = []
    for line in block.splitlines()[1:]:
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) != 3 or cells[1] in ("command", "") or set(cells[1]) <= set("-: "):
            continue
        cmds = [" ".join(c.replace("[", " ").replace("]", " ").split())
                for c in re.findall(r"`([^`]*)`", cells[1]) if c.startswith("agb ")]
        files = [re.sub(r"<[^>]*>", "*", f) for f in re.findall(r"`([^`]*)`", cells[2])]
        rows.append((cmds, files))
    return rows


def test_report_run_regenerates_what_the_readme_figure_table_lists():
    """RECIPES (what `agb report --run` runs) and the README's figure table agree:
    every README command is a recipe (but `agb analyze --bag PATH`, which the report
    does per run-up bag), every README file one a recipe writes, and every file a
    recipe writes is named in the README (the figure table, or the command table for
    margins, schedule and the scoreboard)."""
    from agb_tools.report import RECIPES
    rows = _readme_figure_table()
    assert len(rows) >= 10
    commands = {r.command: r for r in RECIPES}
    readme_cmds = set()
    for cmds, files in rows:
        for c in cmds:
            if "PATH" in c:
                continue
            readme_cmds.add(c)
            assert c in commands, f"README command {c!r} is not run by agb report --run"
            for f in files:
                assert any(fnmatch.fnmatch(rf, f) or fnmatch.fnmatch(f, rf) for r in RECIPES for rf in r.files), f
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    for r in RECIPES:
        for f in r.files:
            assert any(fnmatch.fnmatch(f, pat) for _, files in rows for pat in files) or f"`{f}`" in readme, f


def test_report_run_regenerates_figures_with_progress_and_sourced_numbers(tmp_path, capsys):
    """A fast subset of `agb report --run`: the valve loop (Fig. 2.9) and Cd(e, u) (Fig. 3.3)
    regenerated, progress on stderr, their figures embedded and their numbers those of the
    commands themselves, each naming command and key."""
    from agb_tools.cli import main
    from agb_tools.report import page_tables
    assert main(["report", "--run", "--only", "valve,bearing_cd", "--out", str(tmp_path), "--json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert "[ 1/2] agb valve loop ..." in cap.err and "[ 2/2] agb bearing cd:" in cap.err
    assert (tmp_path / "valve_hysteresis.png").is_file() and (tmp_path / "bearing_cd.png").is_file()
    p = page_tables((tmp_path / "report.html").read_text())
    assert p["external"] == [] and len(p["images"]) == doc["figures"] == 2
    assert any(h.startswith("piezo hysteresis with and without PD, Fig. 2.9: agb valve loop") for h in p["headings"])
    for src in p["images"]:
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    rows = {r[3]: r for t in p["tables"] for r in t[1:]}
    assert len(rows) == doc["numbers"] and all(len(r) == 4 and r[3] for r in rows.values())
    assert main(["valve", "loop", "--json", "--out", str(tmp_path / "again")]) == 0
    direct = json.loads(capsys.readouterr().out)
    got = rows["agb valve loop --json: width_closed_loop"]
    assert got[0] == "width_closed_loop" and got[1] == f"{direct['width_closed_loop']:.4g}"
    assert main(["report", "--run", "--only", "nope", "--out", str(tmp_path)]) == 2
    assert "--only: unknown nope" in capsys.readouterr().err
