"""`agb report`: one self-contained HTML page of a run, parsed back: every
number in a table with a unit column and a source, every figure embedded as a
PNG data URI, nothing fetched from outside, and the numbers those of the
analysis they cite."""
from __future__ import annotations

import base64
import json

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
