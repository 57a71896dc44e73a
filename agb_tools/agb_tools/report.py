"""One self-contained HTML page of a run (``agb report``): figures embedded as
data URIs, numbers in tables each with its source, no external resource.

Sections, from what the output folder holds (or is given):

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

__all__ = ["Section", "render", "png_uri", "page_tables"]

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
