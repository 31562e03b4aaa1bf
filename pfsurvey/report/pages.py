"""HTML of the report: self-contained pages (inline CSS and JS, relative links only)."""

from __future__ import annotations

import html
from collections.abc import Iterable
from typing import Any

from pfsurvey.report.collect import DASH

__all__ = [
    "page",
    "esc",
    "fmt",
    "cell",
    "sortable_table",
    "figure",
    "provenance_html",
    "warnings_html",
]

CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:1.2em 2em;color:#222}
h1{font-size:1.6em;margin-bottom:.2em} h2{margin-top:1.6em;border-bottom:1px solid #ddd}
nav{font-size:.9em;margin-bottom:1em} nav a{margin-right:.6em}
table{border-collapse:collapse;margin:.6em 0} caption{text-align:left;font-size:.85em;color:#555}
td,th{border:1px solid #ccc;padding:3px 7px;font-size:12.5px;vertical-align:top}
th{background:#f2f2f2;position:sticky;top:0} table.sortable th{cursor:pointer;user-select:none}
table.sortable th[data-dir=asc]::after{content:' \\25B2'} table.sortable th[data-dir=desc]::after{content:' \\25BC'}
td.num{text-align:right;font-variant-numeric:tabular-nums}
.scroll{overflow-x:auto} td.wid{font-family:ui-monospace,monospace;font-size:11px;white-space:nowrap}
td.warns{min-width:22em;max-width:34em} table#walks th{font-size:11.5px}
tr.error td{background:#fde2e2} tr.warning td{background:#fff1dc} tr.note td{background:#fbfbe6}
tr.ok td{background:#eaf6ea}
.tier{display:inline-block;padding:0 5px;border-radius:3px;font-size:11px;font-weight:600}
.tier.error{background:#c62828;color:#fff} .tier.warning{background:#ef8f00;color:#fff}
.tier.note{background:#d9d27a;color:#222} .tier.ok{background:#43a047;color:#fff}
ul.warn{margin:0;padding-left:1.1em} .prov{background:#f7f7fb;border:1px solid #dde;padding:.5em 1em;font-size:.9em}
.prov code{font-size:.95em} figure{margin:.8em 0} figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.88em;color:#444;max-width:70em} .muted{color:#777}
.thumbs img{max-width:340px;border:1px solid #ddd} .bad{color:#c62828}
.box{display:inline-block;vertical-align:top;border:1px solid #ccc;border-radius:4px;
     padding:.4em .9em;margin:.3em .6em .3em 0}
"""

JS = """
(function(){
  function key(td){
    if(!td) return null;
    var v = td.hasAttribute('data-v') ? td.getAttribute('data-v') : td.textContent.trim();
    if(v === '' || v === '\\u2014') return null;
    var n = Number(v);
    return isNaN(n) ? v.toLowerCase() : n;
  }
  document.querySelectorAll('table.sortable').forEach(function(table){
    var heads = table.tHead.rows[0].cells;
    Array.prototype.forEach.call(heads, function(th, i){
      th.addEventListener('click', function(){
        var asc = th.getAttribute('data-dir') !== 'asc';
        Array.prototype.forEach.call(heads, function(h){ h.removeAttribute('data-dir'); });
        th.setAttribute('data-dir', asc ? 'asc' : 'desc');
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function(a, b){
          var x = key(a.cells[i]), y = key(b.cells[i]);
          if(x === null || y === null) return (x === null) - (y === null);
          var c = (typeof x === 'number' && typeof y === 'number') ? x - y
                  : String(x).localeCompare(String(y));
          return asc ? c : -c;
        });
        rows.forEach(function(r){ body.appendChild(r); });
      });
    });
  });
})();
"""


def esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def fmt(v: Any, nd: int = 2, unit: str = "") -> str:
    """A number for a cell; a dash for None."""
    if v is None:
        return DASH
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return f"{v}{unit}"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if f != f:  # NaN
        return DASH
    return f"{f:.{nd}f}{unit}"


def cell(
    v: Any,
    nd: int = 2,
    title: str | None = None,
    raw_html: str | None = None,
    cls: str | None = None,
) -> str:
    """A table cell carrying its sort value in ``data-v`` (empty for missing)."""
    num = isinstance(v, (int, float)) and not isinstance(v, bool) and v == v
    dv = repr(float(v)) if num else ("" if v is None else str(v))
    t = f' title="{esc(title)}"' if title else ""
    cls = f' class="{cls}"' if cls else (' class="num"' if num or v is None else "")
    body = raw_html if raw_html is not None else esc(fmt(v, nd))
    return f'<td data-v="{esc(dv)}"{cls}{t}>{body}</td>'


def sortable_table(
    headers: Iterable[tuple[str, str]],
    rows: list[tuple[str, str]],
    caption: str = "",
    table_id: str = "walks",
) -> str:
    """``headers``: (label, tooltip); ``rows``: (tr class, cells html)."""
    th = "".join(f'<th title="{esc(tip)}">{esc(h)}</th>' for h, tip in headers)
    body = "".join(f'<tr class="{esc(c)}">{cells}</tr>' for c, cells in rows)
    cap = f"<caption>{caption}</caption>" if caption else ""
    return (
        f'<div class="scroll"><table class="sortable" id="{esc(table_id)}">{cap}<thead><tr>'
        f"{th}</tr></thead><tbody>{body}</tbody></table></div>"
    )


def figure(src: str, caption: str, ok: bool = True, alt: str | None = None) -> str:
    if not ok:
        return f'<p class="muted">Figure not drawn: {esc(caption)}</p>'
    return (
        f'<figure><img src="{esc(src)}" alt="{esc(alt or caption)}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def warnings_html(warns: list[tuple[str, str]]) -> str:
    if not warns:
        return '<span class="tier ok">ok</span>'
    return (
        '<ul class="warn">'
        + "".join(
            f'<li><span class="tier {esc(t)}">{esc(t)}</span> {esc(m)}</li>' for t, m in warns
        )
        + "</ul>"
    )


def provenance_html(
    prov: dict[str, Any], config: list[str] | None, source: str, run: dict[str, Any]
) -> str:
    """How the artefacts were made: when, with which config, how long the stages took."""
    stages = ", ".join(f"{esc(s)} {t:.1f} s ({n})" for s, (n, t) in prov["stage_s"].items())
    if source == "cache":
        cfg = (
            "not recorded: this building was not in the last invocation; its artefacts "
            "were found in the cache"
        )
    elif config is None:
        cfg = "not recorded in run.json"
    elif not config:
        cfg = "the defaults (configs/default.toml)"
    else:
        cfg = "the defaults except " + ", ".join(f"<code>{esc(c)}</code>" for c in config)
    counts = ", ".join(f"{v} {esc(k)}" for k, v in sorted(prov["counts"].items()))
    last = (
        f"Last invocation: finished {esc(run.get('finished', DASH))} in "
        f"{fmt(run.get('elapsed_s'), 2)} s ({esc(run.get('scheduler', DASH))}); "
        f"its record of these tasks: {counts}."
    )
    return (
        f'<div class="prov"><b>How these artefacts were made.</b> Created '
        f"{esc(prov['first'])} to {esc(prov['last'])} (from the artefact manifests). "
        f"Stage time when built (tasks): {stages or DASH}; total {prov['total_s']:.1f} s "
        f"of task time. Config: {cfg}"
        + (
            ""
            if source == "cache"
            else " (the config of the building's latest run, from the artefact index; every "
            "cache key includes its stage's config section, so the artefacts it found were made with it)"
        )
        + f'.<br><span class="muted">{last}</span></div>'
    )


def page(title: str, body: str, nav: str = "") -> str:
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
        f"<nav>{nav}</nav><h1>{esc(title)}</h1>{body}<script>{JS}</script></body></html>"
    )
