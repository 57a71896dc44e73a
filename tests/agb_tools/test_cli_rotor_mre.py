"""`agb rotor campbell --bearing mre`: the Campbell diagram with the MRE gas
bearing tabulated over speed (coefficients evaluated at each speed)."""
from __future__ import annotations

import json
import subprocess
import sys


def test_campbell_with_mre_bearing(tmp_path):
    r = subprocess.run([sys.executable, "-m", "agb_tools", "rotor", "campbell", "--bearing", "mre",
                        "--pressure", "4", "--n-speeds", "13", "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    K = doc["gas_bearing"]["table"]["K"]
    kxx = [k[0][0] for k in K]
    assert max(kxx) / min(kxx) > 1.01            # speed-dependent coefficients are really used
    crit = doc["campbell"]["critical_speeds"]
    assert [c["whirl"] for c in crit[:2]] == ["B", "F"] and crit[0]["rpm"] < crit[1]["rpm"]
    assert (tmp_path / "rotor_campbell.png").exists()


def test_bad_pressure_is_a_user_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "agb_tools", "rotor", "modal", "--bearing", "mre",
                        "--pressure", "0.5", "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--pressure" in r.stderr and "Traceback" not in r.stderr
