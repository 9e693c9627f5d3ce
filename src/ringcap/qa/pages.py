"""QA pages: one self-contained HTML file per bout x camera set, and the dataset index.

Pages work offline from ``file://``: no CDN, inline CSS and JS, images as relative files or data URIs.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from ringcap.qa.metrics import STAGES

CSS = """
:root{--fg:#1f2328;--muted:#6e7781;--line:#d0d7de;--head:#f6f8fa;--ok:#1a7f37;--bad:#cf222e;--accent:#0969da}
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;color:var(--fg);background:#fff}
header{background:#24292f;color:#fff;padding:.8em 1.5em}header h1{margin:0;font-size:1.35em;font-weight:600}
header a{color:#9ecbff}header p{margin:.3em 0 0;font-size:.9em;color:#c9d1d9}
main{max-width:80em;margin:0 auto;padding:.5em 1.5em 3em}
h2{font-size:1.15em;border-bottom:1px solid var(--line);padding-bottom:.25em;margin-top:1.8em}
h3{font-size:1em;margin:1.2em 0 .4em}
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
td,th{border:1px solid var(--line);padding:.3em .65em;text-align:left;vertical-align:top}
th{background:var(--head);font-weight:600}tbody tr:nth-child(even){background:#fafbfc}
table.sortable th{cursor:pointer;user-select:none;white-space:nowrap}
table.sortable th::after{content:" \\2195";color:#aab}table.sortable th[data-order=asc]::after{content:" \\25B2"}
table.sortable th[data-order=desc]::after{content:" \\25BC"}
td.num{text-align:right;font-variant-numeric:tabular-nums}
.ok{color:var(--ok);font-weight:600}.failed{color:var(--bad);font-weight:600}.muted{color:var(--muted)}
.badge{display:inline-block;padding:.05em .55em;border-radius:1em;font-size:.85em;font-weight:600}
td.ok .badge{background:#dafbe1}td.failed .badge{background:#ffebe9}
.cards{display:flex;flex-wrap:wrap;gap:.8em;margin:1em 0}
.card{border:1px solid var(--line);border-radius:6px;padding:.4em .8em}
.card h3{margin:.2em 0}.card table{margin:.2em 0}
nav ul{display:flex;flex-wrap:wrap;gap:.3em 1.2em;padding:0;list-style:none}nav a{color:var(--accent)}
.strip{display:flex;gap:.4em;margin-bottom:.6em;overflow-x:auto}.strip figure{margin:0;flex:0 0 auto}
figure figcaption{font-size:.8em;color:var(--muted)}img{max-width:100%}
svg text{font:11px system-ui,sans-serif;fill:#333}svg text.title{font-weight:600;font-size:12px}
svg .tick{stroke:#666}svg rect.frame{fill:none;stroke:#ccc}figure.plot{margin:.2em 0}
.ringcap-viewer canvas{border-radius:6px;cursor:grab;max-width:100%}
.ringcap-viewer .controls{display:flex;align-items:center;gap:.8em;margin:.4em 0}
.ringcap-viewer input[type=range]{flex:1;max-width:40em}
tr[data-frame]{cursor:pointer}tr[data-frame]:hover{background:#eef6ff}
.legend span{display:inline-block;margin-right:1.2em}
.verdict{border:1px solid var(--line);border-left:6px solid var(--ok);border-radius:6px;padding:.2em 1em;margin-top:1em}
.verdict.warn{border-left-color:#bf8700}.verdict.fail{border-left-color:var(--bad)}.verdict ul{padding-left:1em}
.verdict li{list-style:none;margin:.25em 0}.badge{background:#dafbe1}.warn .badge,li.warn .badge{background:#fff8c5}
.fail .badge,li.fail .badge{background:#ffebe9}.verdict li.warn .badge{color:#7d4e00}
.verdict li.fail .badge{color:var(--bad)}
h4{font-size:.9em;margin:.6em 0 .2em}
.plots{display:flex;flex-wrap:wrap;gap:0 1em}
.scrubber .views{display:flex;flex-wrap:wrap;gap:.4em}.scrubber figure{margin:0}
.scrubber .controls{display:flex;align-items:center;gap:.8em;margin:.4em 0}
.scrubber input[type=range]{flex:1;max-width:40em}
.swatch{display:inline-block;width:.9em;height:.9em;border-radius:50%;vertical-align:-.1em;margin-right:.3em}
"""

SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function(table){
  var heads = table.tHead.rows[0].cells;
  Array.prototype.forEach.call(heads, function(th, col){
    th.addEventListener('click', function(){
      var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      var asc = th.dataset.order !== 'asc';
      Array.prototype.forEach.call(heads, function(h){ delete h.dataset.order; });
      th.dataset.order = asc ? 'asc' : 'desc';
      function key(row){
        var c = row.cells[col]; return c.dataset.value !== undefined ? c.dataset.value : c.textContent; }
      rows.sort(function(a, b){
        var x = key(a), y = key(b);
        if (x === '' || y === '') return (x === '') - (y === '');  // blanks last either way
        var nx = Number(x), ny = Number(y);
        var c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(function(r){ body.appendChild(r); });
    });
  });
});
document.querySelectorAll('tr[data-frame]').forEach(function(tr){
  tr.addEventListener('click', function(){
    if (window.ringcapScrub) window.ringcapScrub(+tr.dataset.frame);
    if (window.ringcapSeek) { window.ringcapSeek(+tr.dataset.frame);
      var v = document.querySelector('.ringcap-viewer'); if (v) v.scrollIntoView({behavior: 'smooth'}); }
  });
});
document.querySelectorAll('a.seek[data-frame]').forEach(function(a){
  a.addEventListener('click', function(ev){
    if (!window.ringcapScrub) return;
    ev.preventDefault(); window.ringcapScrub(+a.dataset.frame);
    document.getElementById('scrubber').scrollIntoView({behavior: 'smooth'});
  });
});
"""


@dataclass(frozen=True)
class Section:
    """A titled block of a bout page; ``body_html`` is trusted HTML built by ringcap."""

    title: str
    body_html: str


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _fmt(value: Any) -> str:
    if value is None:
        return "\u2014"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _num_cell(value: Any) -> str:
    data = "" if value is None else value
    return f"<td class='num' data-value='{_esc(data)}'>{_esc(_fmt(value))}</td>"


def key_value_table(values: Mapping[str, Any]) -> str:
    """Scalars one per row; nested mappings (e.g. ``per_camera``) as their own tables below (see
    :func:`nested_table`), never printed as Python dicts."""
    scalars = {k: v for k, v in values.items() if not isinstance(v, Mapping)}
    rows = "".join(f"<tr><th>{_esc(k)}</th><td class='num'>{_esc(_fmt(v))}</td></tr>" for k, v in scalars.items())
    nested = "".join(f"<h4>{_esc(k)}</h4>{nested_table(v)}" for k, v in values.items() if isinstance(v, Mapping))
    return (f"<table>{rows}</table>" if rows else "") + nested


def nested_table(values: Mapping[str, Any]) -> str:
    """A mapping of mappings (camera -> metric -> value) as one table, a row per outer key and a column per inner
    key; a flat mapping as a key-value table."""
    if values and all(isinstance(v, Mapping) for v in values.values()):
        columns = sorted({k for v in values.values() for k, x in v.items() if not isinstance(x, Mapping)})
        rows = [[name, *(inner.get(c) for c in columns)] for name, inner in values.items()]
        return data_table(["", *columns], rows, sortable=False)
    return key_value_table(values)


def data_table(header: Sequence[str], rows: Iterable[Sequence[Any]], *, sortable: bool = True,
               row_attrs: Iterable[Mapping[str, Any]] | None = None, table_id: str | None = None) -> str:
    """A table of plain values (numbers right-aligned and sorted numerically); ``row_attrs`` adds ``data-*``
    attributes per row."""
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    attrs = list(row_attrs) if row_attrs is not None else None
    body = []
    for i, row in enumerate(rows):
        extra = "".join(f" data-{_esc(k)}='{_esc(v)}'" for k, v in (attrs[i] if attrs else {}).items())
        cells = "".join(_num_cell(v) if isinstance(v, (int, float)) or v is None else f"<td>{_esc(v)}</td>"
                        for v in row)
        body.append(f"<tr{extra}>{cells}</tr>")
    cls = " class='sortable'" if sortable else ""
    ident = f" id='{_esc(table_id)}'" if table_id else ""
    return f"<table{cls}{ident}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def manifest_section(manifest: Mapping[str, Any]) -> Section:
    """The ingest manifest: one row per camera."""
    cams = manifest.get("cameras", {})
    cols = ["width_px", "height_px", "frames", "offset_frames", "codec", "video"]
    rows = [[cam, *(e.get(c) for c in cols)] for cam, e in cams.items()]
    summary = {k: manifest.get(k) for k in ("fps", "n_frames", "first_frame", "source2d", "n_boxers",
                                            "calibration")}
    return Section("Ingest", key_value_table(summary) + data_table(["camera", *cols], rows, sortable=False))


def metrics_sections(metrics: Mapping[str, Any]) -> list[Section]:
    """The stages' metrics (against ground truth where the bout has it), one card per stage."""
    cards = [f"<div class='card'><h3>{_esc(stage)}</h3>{key_value_table(values)}</div>"
             for stage, values in metrics.get("stages", {}).items() if stage != "ingest"]
    if not cards:
        return []
    note = ("<p class='muted'>Keys carry their unit. <code>mpjpe_mm</code>, <code>coverage</code>, "
            "<code>id_accuracy</code> and the like are against ground truth; they are absent when the bout has none."
            "</p>")
    return [Section("Stage metrics", note + f"<div class='cards'>{''.join(cards)}</div>")]


def json_for_script(value: Any) -> str:
    """JSON safe inside a ``<script>`` element (``<`` escaped, so nothing can close it early)."""
    return json.dumps(value, separators=(",", ":")).replace("<", "\\u003c")


def _page(title: str, subtitle_html: str, body_html: str, scripts: Sequence[str] = ()) -> str:
    js = "".join(f"<script>{s}</script>" for s in scripts)
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'><title>{_esc(title)}</title>"
            f"<style>{CSS}</style></head><body><header><h1>{_esc(title)}</h1><p>{subtitle_html}</p></header>"
            f"<main>{body_html}</main>{js}</body></html>")


def verdict_html(verdict: Mapping[str, Any] | None, findings: Sequence[Mapping[str, Any]] = ()) -> str:
    """The verdict banner: status and its reasons; a reason with a frame range links into the frame scrubber."""
    if not verdict:
        return ""
    status = str(verdict.get("status", "ok"))
    items = []
    by_message = {f"{f.get('stage')}: {f.get('message')}": f for f in findings}
    for reason in verdict.get("reasons", []):
        f = by_message.get(reason, {})
        severity = _esc(f.get("severity", status))
        frames = ""
        if f.get("first_frame") is not None:
            frames = (f" <a href='#scrubber' class='seek' data-frame='{_esc(f['first_frame'])}'>frames "
                      f"{_esc(f['first_frame'])}-{_esc(f['last_frame'])}</a>")
        items.append(f"<li class='{severity}'><span class='badge'>{severity}</span> {_esc(reason)}{frames}</li>")
    body = f"<ul>{''.join(items)}</ul>" if items else "<p>Every check passed.</p>"
    return (f"<section id='verdict' class='verdict {_esc(status)}'><h2>Verdict: <span class='badge'>"
            f"{_esc(status)}</span></h2>{body}</section>")


def render_bout_page(metrics: Mapping[str, Any], sections: Sequence[Section], scripts: Sequence[str] = ()) -> str:
    """The QA page of one bout x camera set, its verdict (``metrics["verdict"]``, reasons from
    ``metrics["checks"]``) on top; ``scripts`` (trusted JS) run after the body, before the sort code."""
    title = f"ringcap QA: bout {metrics['bout']}, camera set {metrics['camset']}"
    seconds = {s: v.get("seconds") for s, v in metrics.get("stages", {}).items()}
    nav = "".join(f"<li><a href='#s{i}'>{_esc(s.title)}</a></li>" for i, s in enumerate(sections))
    body = "".join(f"<section><h2 id='s{i}'>{_esc(s.title)}</h2>{s.body_html}</section>"
                   for i, s in enumerate(sections))
    runtimes = f"<h2>Stage run times (s)</h2>{key_value_table(seconds)}"
    doc = f"<script type='application/json' id='metrics'>{json_for_script(metrics)}</script>"
    return _page(title, "<a href='../../../dataset/index.html'>dataset index</a>",
                 f"{verdict_html(metrics.get('verdict'), metrics.get('checks', ()))}<nav><ul>{nav}</ul></nav>"
                 f"{body}{runtimes}{doc}", [*scripts, SORT_JS])


@dataclass(frozen=True)
class IndexRow:
    """One bout x camera set in the dataset index."""

    bout: str
    camset: str
    status: str  # QA verdict "ok" | "warn" | "fail", or "failed" (a job failed)
    reason: str  # the reasons joined ("" when ok without reasons)
    page: str | None  # relative link to its QA page
    metrics: Mapping[str, Any]  # stage -> key -> value
    reasons: tuple[str, ...] = ()  # the verdict's reasons, or the failed job's error
    sheet: str | None = None  # the bout sheet of the run that last listed it


KEY_METRICS: tuple[tuple[str, str], ...] = (
    ("ingest", "n_frames"), ("triangulate", "reproj_error_median_px"), ("triangulate", "mpjpe_mm"),
    ("triangulate", "id_accuracy"), ("triangulate", "coverage"), ("fit", "mpjpe_mm"),
    ("physics", "penetration_max_mm"),
)


INDEX_CSS = ("td.warn .badge{background:#fff8c5}td.fail .badge,td.failed .badge{background:#ffebe9}"
             ".warn{color:#9a6700;font-weight:600}.fail{color:var(--bad);font-weight:600}"
             "td ul.reasons{margin:0;padding-left:1.1em}.filters label{margin-right:1.2em}")
INDEX_STATUSES = ("ok", "warn", "fail", "failed")
FILTER_JS = """
document.querySelectorAll('.filters input[data-status]').forEach(function(box){
  box.addEventListener('change', function(){
    var shown = {};
    document.querySelectorAll('.filters input[data-status]').forEach(function(b){
      shown[b.dataset.status] = b.checked; });
    document.querySelectorAll('#bouts tbody tr').forEach(function(tr){
      tr.hidden = shown[tr.dataset.status] === false; });
  });
});
"""


def render_dataset_index(rows: Iterable[IndexRow], summary: Mapping[str, Any]) -> str:
    """The dataset index: every bout x camera set with its sheet, status (QA verdict or failed), reasons and key
    metrics, sortable by any column and filtered by status (one checkbox per status)."""
    rows = list(rows)
    keys = [k for k in KEY_METRICS if any(k[1] in r.metrics.get(k[0], {}) for r in rows)]
    head = "".join(f"<th>{_esc(h)}</th>" for h in ["bout", "camera set", "sheet", "status",
                                                   *(f"{s} {k}" for s, k in keys), "total s", "reasons"])
    body = []
    for r in rows:
        link = f"<a href='{_esc(r.page)}'>{_esc(r.bout)}</a>" if r.page else _esc(r.bout)
        status = _esc(r.status)
        cells = [f"<td data-value='{_esc(r.bout)}'>{link}</td>", f"<td>{_esc(r.camset)}</td>",
                 f"<td>{_esc(r.sheet or '')}</td>",
                 f"<td class='{status}' data-value='{status}'><span class='badge'>{status}</span></td>"]
        cells += [_num_cell(r.metrics.get(stage, {}).get(key)) for stage, key in keys]
        seconds = [float(v["seconds"]) for v in r.metrics.values()
                   if isinstance(v, Mapping) and isinstance(v.get("seconds"), (int, float))]
        cells.append(_num_cell(round(sum(seconds), 3) if seconds else None))
        reasons = r.reasons or ((r.reason,) if r.reason else ())
        items = "".join(f"<li>{_esc(x)}</li>" for x in reasons)
        cells.append(f"<td class='muted' data-value='{_esc(r.reason)}'>"
                     + (f"<ul class='reasons'>{items}</ul>" if items else "") + "</td>")
        body.append(f"<tr data-status='{status}'>" + "".join(cells) + "</tr>")
    table = (f"<table class='sortable' id='bouts'><thead><tr>{head}</tr></thead>"
             f"<tbody>{''.join(body)}</tbody></table>")
    counts = {s: sum(r.status == s for r in rows) for s in INDEX_STATUSES}
    filters = "".join(f"<label><input type='checkbox' data-status='{s}' checked> {s} ({counts[s]})</label>"
                      for s in INDEX_STATUSES)
    tiles = "".join(f"<div class='card'><h3>{_esc(k)}</h3><span class='num'>{_esc(_fmt(v))}</span></div>"
                    for k, v in summary.items())
    return _page("ringcap dataset", f"{len(rows)} bout x camera set(s)",
                 f"<style>{INDEX_CSS}</style><div class='cards'>{tiles}</div>"
                 f"<p class='filters'>Show: {filters}</p>{table}"
                 f"<p class='muted'>Stages: {', '.join(STAGES)}. Click a column header to sort; "
                 f"failed rows give the first error their jobs logged.</p>", [SORT_JS, FILTER_JS])
