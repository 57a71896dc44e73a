"""Evaluate the scoreboard for a calibration set: run the studies (cached on
disk, keyed on a hash of every parameter file, the calibration set and this
package's source), compare with the targets, and report as text, JSON-ready
dict and a Markdown file with PNG figures.

Row residual (reported): 0 inside the band, else the distance outside it in
units of the band half-width (one-sided bands: of |bound|); ``pass`` = inside.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import studies as S
from .targets import TARGETS, Target

__all__ = ["evaluate", "rows", "report_text", "report_markdown", "cache_key"]

_FILES = ("agb_plant_sim:bearing", "agb_plant_sim:rotor", "agb_plant_sim:plant", "agb_plant_sim:valve",
          "agb_controller:controller", "agb_plant_sim:calibration")


def cache_key(calibration: str, extra: dict | None = None) -> str:
    from agb_common.params import config_path
    h = hashlib.sha256()
    for f in _FILES:
        h.update(config_path(f).read_bytes())
    h.update(calibration.encode())
    h.update(json.dumps(extra or {}, sort_keys=True).encode())
    pkgs = [Path(__file__).parent] + [Path(str(__import__(m).__file__)).parent
                                      for m in ("agb_plant_sim", "agb_controller")]
    for d in pkgs:
        for src in sorted(d.rglob("*.py")):
            h.update(src.read_bytes())
    return h.hexdigest()[:20]


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        if np.iscomplexobj(o):
            return {"re": o.real.tolist(), "im": o.imag.tolist()}
        return o.tolist()
    if isinstance(o, (np.floating, float)):
        return float(o) if math.isfinite(float(o)) else None
    if isinstance(o, (np.integer, np.bool_)):
        return o.item()
    return o


def _bar(i, n, label, t0, stream=sys.stderr):
    el = time.perf_counter() - t0
    stream.write(f"\ragb validate [{'#' * int(30 * i / n):<30}] {i}/{n} {label:<22} {el:6.1f}s")
    if i == n:
        stream.write("\n")
    stream.flush()


def evaluate(calibration: str, refresh: bool = False, progress: bool = True) -> dict:
    """Quantities of every study for calibration set ``calibration`` (cached)."""
    from agb_plant_sim.bearing.table import cache_dir
    from agb_plant_sim.calibration import CALIBRATION_ENV, active_calibration
    old = os.environ.get(CALIBRATION_ENV)
    os.environ[CALIBRATION_ENV] = calibration
    try:
        active_calibration()
        key = cache_key(calibration)
        path = cache_dir() / f"validate_{key}.json"
        if path.is_file() and not refresh:
            doc = json.loads(path.read_text())
            doc["from_cache"] = True
            return doc
        q, curves, t0 = {}, {}, time.perf_counter()
        names = list(S.STUDIES)
        timing = {}
        for i, name in enumerate(names):
            if progress:
                _bar(i, len(names), name, t0)
            t1 = time.perf_counter()
            with S.using({}):
                r = S.STUDIES[name][0]()
            timing[name] = time.perf_counter() - t1
            curves[name] = r.pop("curves", {})
            q.update(r)
        if progress:
            _bar(len(names), len(names), "done", t0)
        doc = {"calibration": calibration, "key": key, "quantities": q, "curves": _jsonable(curves),
               "seconds": time.perf_counter() - t0, "study_seconds": timing}
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(_jsonable(doc)))
        os.replace(tmp, path)
        doc["from_cache"] = False
        return doc
    finally:
        if old is None:
            os.environ.pop(CALIBRATION_ENV, None)
        else:
            os.environ[CALIBRATION_ENV] = old


def value_of(t: Target, q: dict):
    v = [q.get(k) for k in t.q]
    v = [float("nan") if x is None else float(x) for x in v]
    return v[0] if len(v) == 1 else (v[0], v[1])


def residual(t: Target, v) -> float:
    lo_v, hi_v = (v, v) if not isinstance(v, tuple) else v
    if any(math.isnan(x) for x in (lo_v, hi_v)):
        return float("inf")
    w = t.halfwidth
    r = 0.0
    if t.lo is not None and lo_v < t.lo:
        r = max(r, (t.lo - lo_v) / w)
    if t.hi is not None and hi_v > t.hi:
        r = max(r, (hi_v - t.hi) / w)
    return float(r)


def fit_residuals(t: Target, v) -> list[float]:
    """Smooth residuals for least squares: (value - band centre) / half-width,
    per end of a range; one-sided bands: the hinge of :func:`residual`."""
    vals = list(v) if isinstance(v, tuple) else [v]
    if t.centre is None:
        return [residual(t, v)]
    return [(x - t.centre) / t.halfwidth for x in vals]


def rows(doc: dict) -> list[dict]:
    q = doc["quantities"]
    out = []
    for t in TARGETS:
        v = value_of(t, q)
        r = residual(t, v)
        out.append({"id": t.id, "source": t.source, "where": f"thesis lines {t.where}", "kind": t.kind,
                    "operating_point": t.op, "thesis": t.thesis, "lo": t.lo, "hi": t.hi,
                    "tolerance": t.tol, "unit": t.unit, "scale": t.scale, "split": t.split,
                    "model": list(v) if isinstance(v, tuple) else v, "residual": r, "pass": bool(r == 0.0)})
    return out


def _fmt(x, scale):
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return "..".join(_fmt(v, scale) for v in x)
    v = x * scale
    if not math.isfinite(v):
        return "nan"
    return f"{v:.4g}"


def _band(r):
    lo, hi, s = r["lo"], r["hi"], r["scale"]
    if lo is not None and hi is not None:
        return f"{_fmt(lo, s)}..{_fmt(hi, s)}"
    return f">= {_fmt(lo, s)}" if lo is not None else f"<= {_fmt(hi, s)}"


def summary(rs: list[dict]) -> dict:
    """Counts over the THESIS rows (every split but ``retuned``, whose rows use
    a controller that is not the thesis'), per split (all), worst residuals."""
    thesis = [r for r in rs if r["split"] != "retuned"]
    by = {}
    for split in dict.fromkeys(r["split"] for r in rs):
        sub = [r for r in rs if r["split"] == split]
        by[split] = {"rows": len(sub), "pass": sum(r["pass"] for r in sub)}
    worst = sorted(thesis, key=lambda r: -r["residual"])[:8]
    return {"rows": len(thesis), "pass": sum(r["pass"] for r in thesis), "by_split": by,
            "worst": [{"id": r["id"], "residual": r["residual"]} for r in worst if r["residual"] > 0]}


def report_text(cols: dict[str, list[dict]]) -> str:
    names = list(cols)
    first = cols[names[0]]
    lines = []
    head = f"{'id':<16} {'kind':<5} {'split':<8} {'band':<16} {'unit':<14}" + "".join(
        f" {n + ' model':>18} {'res':>6} {'ok':>4}" for n in names)
    lines.append(head)
    lines.append("-" * len(head))
    for i, r in enumerate(first):
        s = f"{r['id']:<16} {r['kind'][:5]:<5} {r['split']:<8} {_band(r):<16} {r['unit'][:14]:<14}"
        for n in names:
            c = cols[n][i]
            s += f" {_fmt(c['model'], c['scale']):>18} {c['residual']:6.2f} {'pass' if c['pass'] else 'FAIL':>4}"
        lines.append(s)
    for n in names:
        sm = summary(cols[n])
        b = sm["by_split"]
        lines.append(f"{n}: {sm['pass']}/{sm['rows']} thesis rows pass ("
                     + ", ".join(f"{k} {v['pass']}/{v['rows']}" for k, v in b.items()) + "); worst: "
                     + ", ".join(f"{w['id']} {w['residual']:.2f}" for w in sm["worst"][:5]))
    return "\n".join(lines)


def report_markdown(cols: dict[str, list[dict]], docs: dict[str, dict], figures: list[str], path: Path) -> str:
    names = list(cols)
    first = cols[names[0]]
    md = ["# agb validate: the rig model against the thesis", "",
          "Thesis: Pierart 2016 (DTU), papers J1-J4; line numbers refer to the seed text. "
          "Residual: 0 inside the band, else distance outside in band half-widths.", ""]
    for n in names:
        sm = summary(cols[n])
        md.append(f"* **{n}**: {sm['pass']}/{sm['rows']} rows pass; by split {sm['by_split']}")
    md += ["", "| id | source | where | kind | operating point | thesis | band | tolerance | split | "
           + " | ".join(f"{n} model | {n} res | {n}" for n in names) + " |",
           "|" + "---|" * (9 + 3 * len(names))]
    for i, r in enumerate(first):
        cells = [r["id"], r["source"], r["where"].replace("thesis lines ", ""), r["kind"], r["operating_point"],
                 r["thesis"], f"{_band(r)} {r['unit']}", r["tolerance"], r["split"]]
        for n in names:
            c = cols[n][i]
            cells += [_fmt(c["model"], c["scale"]), f"{c['residual']:.2f}", "pass" if c["pass"] else "**FAIL**"]
        md.append("| " + " | ".join(str(x).replace("|", "/") for x in cells) + " |")
    md += ["", "## Figures (thesis range shaded, model per calibration set)", ""]
    md += [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
    text = "\n".join(md) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return str(path)
