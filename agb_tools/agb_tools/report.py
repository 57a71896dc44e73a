"""One self-contained HTML page of a run (``agb report``): figures embedded as
data URIs, numbers in tables each with its source, no external resource.

With ``--run`` the page first regenerates what the README's figure table
lists (:data:`RECIPES`: each the README's own ``agb`` command, run in this
process with a progress line; its figures and the numbers of its JSON
result, each with the command and key as its source), then the sections
below, from what the output folder holds (or is given):

* per run-up bag (``bags/runup_*`` or ``--bag``): the bag's completeness and
  loop checks (``agb bag info``: ``metadata.yaml``, MCAP summary), the run-up
  analysis (``agb analyze``: envelope, 1X, waterfall, orbits; streamed over
  the bag with its own message definitions), with the thesis' limit;
* per sweep (``sweep_*/results.parquet``): the ranges of its results and its
  figure (``agb sweep``);
* the validation scoreboard (``validate.md`` of ``agb validate``) if present.

The page is built from plain strings (``html.escape`` on every value), so
the report module has no template dependency; :func:`page_tables` parses a
page back (used by the test).
"""
from __future__ import annotations

import base64
import datetime as _dt
import html
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

__all__ = ["Section", "render", "png_uri", "page_tables", "Recipe", "RECIPES", "result_rows"]

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;margin:2em auto;max-width:1100px;color:#222}
h1{border-bottom:2px solid #246;padding-bottom:.2em} h2{color:#246;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em} td,th{border:1px solid #ccc;padding:.25em .6em}
th{background:#eef2f6;text-align:left} td.num{text-align:right;font-variant-numeric:tabular-nums}
td.src{color:#555;font-size:.88em} img{max-width:100%;border:1px solid #ddd;margin:.4em 0}
.ok{color:#185} .bad{color:#a22} pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.85em}
figure{margin:.8em 0} figcaption{color:#555;font-size:.9em}
"""


@dataclass
class Section:
    title: str
    rows: list[tuple[str, object, str, str]] = field(default_factory=list)   # quantity, value, unit, source
    figures: list[tuple[str, str]] = field(default_factory=list)             # (path, caption)
    text: str = ""
    pre: str = ""

    def add(self, quantity: str, value, unit: str, source: str) -> None:
        self.rows.append((quantity, value, unit, source))


@dataclass(frozen=True)
class Recipe:
    """One figure command of the README: ``agb ARGV`` writes ``files`` (names in its
    output folder, ``*`` a pattern) for ``reference`` (the thesis' figure). ``subdir``:
    run in that subfolder of --out (a second run-up would overwrite the first's bags)."""
    name: str
    argv: tuple[str, ...]
    files: tuple[str, ...]
    reference: str
    subdir: str = ""

    @property
    def command(self) -> str:
        return "agb " + " ".join(self.argv)


#: the README's table "Figures of the thesis that the commands regenerate" (tests/test_report.py
#: checks the two agree), plus the README's other figure commands (margins, schedule) and the
#: validation scoreboard; in the order `agb report --run` runs them
RECIPES: tuple[Recipe, ...] = (
    Recipe("campbell", ("rotor", "campbell", "--bearing", "mre", "--pressure", "4"), ("rotor_campbell.png",),
           "Campbell diagram"),
    Recipe("rootlocus", ("control", "rootlocus"), ("root_locus.png",), "root locus, J4 Fig. 4"),
    Recipe("frf_kp", ("control", "frf"), ("frf_kp_sweep.png",),
           "horizontal FRF for a Kp sweep, J3 Figs. 13-14 / Fig. 4.4"),
    Recipe("frf_controllers", ("control", "frf", "--controllers", "open,pid,lqr", "--rpm", "0", "--pressure", "4"),
           ("frf_controllers.png",), "impulse FRF open/closed loop at 0 rpm, J4 Fig. 6"),
    Recipe("runup", ("runup",), ("runup_envelope.png", "waterfall_*.png"),
           "unbalance run-up with displacement limit, J4 Fig. 9; waterfalls, Figs. 4.7-4.8"),
    Recipe("runup_fe_nonlinear", ("runup", "--set", "model=fe_nonlinear"), ("runup_touchdown.png",),
           "journal orbit in the sleeve and contact force of a run-up (fe_nonlinear)", subdir="fe_nonlinear"),
    Recipe("valve", ("valve", "loop"), ("valve_hysteresis.png",), "piezo hysteresis with and without PD, Fig. 2.9"),
    Recipe("identify", ("identify",), ("identify_impacts.png",),
           "identified vs simulated impact responses, J2 Figs. 7-8"),
    Recipe("bearing_static", ("bearing", "static"), ("bearing_pressure.png",), "pressure field"),
    Recipe("bearing_cd", ("bearing", "cd"), ("bearing_cd.png",), "Cd(e, u), Fig. 3.3"),
    Recipe("bearing_equilibrium", ("bearing", "equilibrium"), ("bearing_equilibrium.png",), "equilibrium, Fig. 4.1"),
    Recipe("margins", ("control", "margins"), ("control_margins.png",),
           "closed-loop damping and disk margins per controller across speed (not in the thesis)"),
    Recipe("schedule", ("control", "schedule"), ("lqr_schedule.png",), "the scheduled LQR's gains against speed"),
    Recipe("validate", ("validate",), ("validate.md",), "validation scoreboard of the thesis' results"),
)

#: units of JSON keys by their ending (agb's results name SI units in the key)
_UNIT_SUFFIX = (("_m_per_N", "m/N"), ("_m_per_V", "m/V"), ("_um", "µm"), ("_rpm", "rpm"), ("_hz", "Hz"),
                ("_Hz", "Hz"), ("_kg", "kg"), ("_deg", "deg"), ("_bar", "bar"), ("_N", "N"), ("_n", "N"),
                ("_V", "V"), ("_v", "V"), ("_pa", "Pa"), ("_Pa", "Pa"), ("_s", "s"), ("_m", "m"))


def _unit_of(key: str) -> str:
    for suffix, unit in _UNIT_SUFFIX:
        if key.endswith(suffix):
            return unit
    return ""


def result_rows(data: dict, source: str, limit: int = 60) -> list[tuple[str, object, str, str]]:
    """(quantity, value, unit, source) of the scalars of a command's JSON result (nested
    dicts as ``a.b``; lists and arrays left to the figures), at most ``limit``, in order;
    the source names the command and the key."""
    rows: list[tuple[str, object, str, str]] = []

    def walk(d: dict, prefix: str, depth: int) -> None:
        for k, v in d.items():
            if len(rows) >= limit or k == "figures":
                continue
            key = f"{prefix}{k}"
            if isinstance(v, dict) and depth < 2:
                walk(v, key + ".", depth + 1)
            elif isinstance(v, bool) or (isinstance(v, (int, float)) and not isinstance(v, bool)):
                rows.append((key, v, _unit_of(str(k)), f"{source} --json: {key}"))
            elif isinstance(v, str) and 0 < len(v) <= 80 and "/" not in v:
                rows.append((key, v, "", f"{source} --json: {key}"))
    walk(data, "", 0)
    return rows


def png_uri(path: str | Path) -> str:
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode()


def _fmt(v) -> tuple[str, str]:
    """(text, css class) of a value."""
    if v is None:
        return "n/a", "num"
    if isinstance(v, bool):
        return ("yes", "ok") if v else ("no", "bad")
    if isinstance(v, int):
        return f"{v:,}", "num"
    if isinstance(v, float):
        return (f"{v:.4g}" if v == v else "NaN"), "num"
    return str(v), ""


def render(title: str, sections: list[Section], subtitle: str = "") -> str:
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
           f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{html.escape(title)}</h1>",
           f"<p>{html.escape(subtitle)} Generated {now} by <code>agb report</code>.</p>"]
    out.append("<h2>Contents</h2><ul>" + "".join(
        f"<li><a href='#s{i}'>{html.escape(s.title)}</a></li>" for i, s in enumerate(sections)) + "</ul>")
    for i, s in enumerate(sections):
        out.append(f"<h2 id='s{i}'>{html.escape(s.title)}</h2>")
        if s.text:
            out.append(f"<p>{html.escape(s.text)}</p>")
        if s.rows:
            out.append("<table class='numbers'><tr><th>quantity</th><th>value</th><th>unit</th><th>source</th></tr>")
            for q, v, u, src in s.rows:
                text, cls = _fmt(v)
                out.append(f"<tr><td>{html.escape(q)}</td><td class='{cls}'>{html.escape(text)}</td>"
                           f"<td>{html.escape(u)}</td><td class='src'>{html.escape(src)}</td></tr>")
            out.append("</table>")
        for path, caption in s.figures:
            out.append(f"<figure><img alt='{html.escape(caption)}' src='{png_uri(path)}'>"
                       f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        if s.pre:
            out.append(f"<pre>{html.escape(s.pre)}</pre>")
    out.append("</body></html>")
    return "\n".join(out)


class _Tables(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self.images, self.links, self.headings = [], [], [], []
        self._row = self._cell = None
        self._h = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr" and self.tables:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag in ("link", "script") or (tag == "a" and not a.get("href", "#").startswith("#")):
            self.links.append(a.get("href") or a.get("src") or tag)
        elif tag in ("h1", "h2"):
            self._h = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[-1].append(self._row)
            self._row = None
        elif tag in ("h1", "h2") and self._h is not None:
            self.headings.append(self._h.strip())
            self._h = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data
        if self._h is not None:
            self._h += data


def page_tables(text: str) -> dict:
    """Tables (lists of rows), image sources, external references and headings of a page."""
    p = _Tables()
    p.feed(text)
    return {"tables": p.tables, "images": p.images, "external": p.links, "headings": p.headings}
