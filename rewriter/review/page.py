"""The review page: one self-contained HTML file per program, and an index for a batch.

Nothing on the page is fetched: the styles and the script are inline, the
plots are inline SVG, and the per-target numbers are a JSON island that the
script reads to fill the detail panel when a marked number is hovered or
clicked. The script sets ``data-ok`` on ``<body>`` when it has run (and
``data-error`` if it failed), which the browser tests read from the DOM.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import asdict, dataclass

from rewriter import __version__
from rewriter.review import plots
from rewriter.review.diff import DiffView, Marked, Row, Side, build_view
from rewriter.review.lexers import Mark, highlight, style_css
from rewriter.review.model import Counts, Problem, Review, counts, geometry, largest_corrections, largest_remaining


@dataclass(frozen=True)
class PageOptions:
    """How the page is drawn: the exaggeration (None: chosen per program) and the diff's row budget."""

    exaggerate: float | None = None
    diff_rows: int = 2000
    settings: str = ""  # the rewrite options, stated in the header


def render_page(review: Review, options: PageOptions = PageOptions()) -> str:
    """The whole HTML page of one program's review."""
    priority = _priority_lines(review)
    edits = review.result.edits if review.result is not None else ()
    view = build_view(review.source, edits, priority, budget=options.diff_rows)
    body = [_header(review, options), _problems(review)]
    if not review.failed:
        body.append(f"<div class=overview><div>{_summary(review, counts(review))}{_look_first(review)}</div>"
                    f"{_plots(review, options)}</div>")
    body.append(_diff(review, view))
    data = _data(review, view)
    title = f"review: {review.path}"
    return _document(title, "\n".join(body), data, panel=not review.failed)


def _priority_lines(review: Review) -> list[int]:
    """Lines the diff must show: errors, warnings, then the largest corrections and what is left."""
    lines = [p.line for p in review.errors if p.line] + [p.line for p in review.warnings if p.line]
    if review.report:
        targets = review.report.targets
        lines += [targets[i].line for i in largest_corrections(review) + largest_remaining(review)]
    return list(dict.fromkeys(lines))


def _header(review: Review, options: PageOptions) -> str:
    signature = review.signature
    status = {"failed": "failed: nothing would be written", "unchanged": "unchanged",
              "rewritten": "rewritten"}[review.status]
    facts = [
        ("program", review.path), ("dialect", review.dialect.value),
        ("robot", f"{signature.serial} ({signature.model})" + (
            f" — {signature.description}" if getattr(signature, "description", "") else "")),
        ("signature", f"{html.escape(signature.path)} · hash <code>{signature.hash[:16]}</code>"),
        ("program hash", f"sha256 <code>{review.program_hash[:16]}</code>"),
    ]
    if review.output_hash is not None:
        facts.append(("rewritten hash", f"sha256 <code>{review.output_hash[:16]}</code>"))
    facts.append(("tool", f"rewriter {__version__}" + (f" · {html.escape(options.settings)}" if options.settings else "")))
    rows = "".join(f"<tr><th>{k}</th><td>{v if k in ('signature', 'program hash', 'rewritten hash') else html.escape(v)}"
                   "</td></tr>" for k, v in facts)
    return (f'<header><h1>Review of {html.escape(review.path)} <span class="status s-{review.status}">'
            f"{status}</span></h1><table class=facts>{rows}</table></header>")


def _problems(review: Review) -> str:
    if not review.problems:
        return ""
    items = "".join(_problem_item(p) for p in review.errors + review.warnings)
    title = _plural(len(review.errors), "error") if review.failed else _plural(len(review.warnings), "warning")
    return f'<section id=problems class="{"errors" if review.failed else "warnings"}"><h2>{title}</h2><ul>{items}</ul></section>'


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}" + ("" if count == 1 else "s")


def _problem_item(problem: Problem) -> str:
    where = (f'<a href="#L{problem.line}">{problem.line}:{problem.column}</a>' if problem.line else "program")
    hint = f'<div class=hint>hint: {html.escape(problem.hint)}</div>' if problem.hint else ""
    return (f'<li class="p-{problem.severity}">{where} <b>{html.escape(problem.kind)}</b>: '
            f"{html.escape(problem.message)}{hint}</li>")


def _summary(review: Review, count: Counts) -> str:
    report = review.report
    unit = report.error_unit
    before, after = report.error_before, report.error_after
    reasons = "".join(f"<li>{n} × {html.escape(r)}</li>" for r, n in count.reasons.items())
    left = (f"{count.left_as_written} left as written (--unresolved warn)<ul>{reasons}</ul>"
            if count.left_as_written else "none left as written")
    marker = f" (+{count.marker_lines} provenance marker line)" if count.marker_lines else ""
    has_path = any(t.interior != "none" for t in report.targets)
    path_before = report.path_deviation_before if has_path else None
    path_after = report.path_deviation_after if has_path else None
    path_note = "" if has_path else "<p class=hint>No move has a defined path (rapids, independent axes): end points only.</p>"
    return f"""<section id=summary><h2>Summary</h2>
<table class=counts>
<tr><th>targets</th><td id=count-targets>{count.targets}</td></tr>
<tr><th>compensated</th><td id=count-compensated>{count.compensated}</td></tr>
<tr><th>rounded to the same number</th><td>{count.unchanged_targets}</td></tr>
<tr><th>other motions</th><td>{left}</td></tr>
<tr><th>lines added</th><td id=count-lines-added>{count.lines_added}{marker}</td></tr>
</table>
<table class=errors-table><tr><th>[{unit}]</th><th>worst</th><th>mean</th><th>RMS</th><th>path (worst)</th></tr>
<tr><th>as written</th><td id=worst-before>{_num(before.max)}</td><td>{_num(before.mean)}</td><td id=rms-before>{_num(before.rms)}</td><td id=path-before>{_num(path_before)}</td></tr>
<tr><th>rewritten</th><td id=worst-after>{_num(after.max)}</td><td>{_num(after.mean)}</td><td id=rms-after>{_num(after.rms)}</td><td id=path-after>{_num(path_after)}</td></tr>
</table>{path_note}</section>"""


def _look_first(review: Review) -> str:
    items = []
    unresolved = [p for p in review.warnings if p.kind in ("unresolved target", "not compensated")]
    if review.warnings:
        items.append(f"<li>{_plural(len(review.warnings), 'warning')} ({len(unresolved)} left as written): "
                     f'<a href="#problems">see above</a></li>')
    targets = review.report.targets
    unit = review.report.error_unit
    largest = [i for i in largest_corrections(review) if targets[i].error_before > 0]
    if largest:
        links = ", ".join(_target_link(targets[i], i, f"{_num(targets[i].error_before)} {unit}") for i in largest)
        items.append(f"<li>largest corrections (landing error as written): {links}</li>")
    remaining = largest_remaining(review)
    if remaining:
        def left(t: dict) -> float:
            return max(t.error_after, t.path_deviation_after or 0.0)
        links = ", ".join(_target_link(targets[i], i, f"{_num(left(targets[i]))} {unit}") for i in remaining)
        items.append(f"<li>largest remaining after rewriting (landing or path): {links}</li>")
    if not items:
        items.append("<li>nothing: the program has no robot targets</li>")
    return f"<section id=look-first><h2>Look at first</h2><ul>{''.join(items)}</ul></section>"


def _target_link(target: dict, index: int, label: str) -> str:
    return (f'<a href="#L{target.line}" class=tlink data-t="{index}">{target.line}:{target.column}'
            f"</a> ({label})")


def _plots(review: Review, options: PageOptions) -> str:
    shape = geometry(review)
    exaggerate = options.exaggerate if options.exaggerate is not None else plots.auto_exaggeration(shape)
    path_svg = plots.svg(plots.draw_path, shape, exaggerate, size=(5.0, 4.2))
    error_svg = plots.svg(plots.draw_errors, shape, review.report.error_unit, size=(5.0, 4.2))
    return (f'<section id=plots><div class=plots><figure id=plot-path>{path_svg}</figure>'
            f"<figure id=plot-errors>{error_svg}</figure></div></section>")


def _diff(review: Review, view: DiffView) -> str:
    two = not review.failed
    notes = []
    if view.hidden_changed:
        notes.append(f"{view.hidden_changed} of {view.changed_lines} changed lines are not shown (the page shows "
                     f"at most about {view.budget} rows, --diff-rows; the lines to look at first come first). "
                     "<code>rewriter rewrite PROGRAM -s SIG --diff</code> prints the whole diff.")
    if view.hidden_unchanged:
        notes.append(f"{view.hidden_unchanged} unchanged lines are collapsed.")
    if any(r.hidden_rows for r in view.rows):
        notes.append("The middle of a line split into many is elided.")
    problems: dict[int, list[Problem]] = {}
    for problem in review.problems:
        problems.setdefault(problem.line, []).append(problem)
    head = ("<tr><th>line</th><th>as written</th><th>line</th><th>rewritten</th></tr>" if two
            else "<tr><th>line</th><th>as written (the rewrite failed: errors at their lines)</th></tr>")
    body = "\n".join(_row(review, row, two, problems) for row in view.rows)
    note = "".join(f"<p class=note>{n}</p>" for n in notes)
    return (f"<section id=diff><h2>{'Diff' if two else 'Program'}</h2>{note}"
            f'<table class="diff code">{head}{body}</table></section>')


def _row(review: Review, row: Row, two: bool, problems: dict[int, list[Problem]]) -> str:
    columns = 4 if two else 2
    if row.kind == "gap":
        if row.hidden_rows:
            text = f"… {row.hidden_rows} rewritten lines not shown …"
        else:
            what = (f", {row.hidden_changed} of them changed: not shown" if row.hidden_changed
                    else " unchanged")
            text = f"… lines {row.first}–{row.last}: {row.hidden} lines{what} …"
        return f'<tr class=gap><td colspan={columns}>{text}</td></tr>'
    old = _cell(review, row.old, "old")
    anchor = f' id="L{row.old.number}"' if row.old is not None else ""
    cells = old + (_cell(review, row.new, "new") if two else "")
    out = f'<tr class="k-{row.kind}"{anchor}>{cells}</tr>'
    if row.old is not None and row.old.number in problems:
        for problem in problems[row.old.number]:
            out += (f'<tr class="ann a-{problem.severity}"><td></td><td colspan={columns - 1}>'
                    f"{' ' * (problem.column - 1)}^ {html.escape(problem.kind)}: {html.escape(problem.message)}"
                    f"{' — ' + html.escape(problem.hint) if problem.hint else ''}</td></tr>")
    return out


def _cell(review: Review, side: Side | None, which: str) -> str:
    if side is None:
        return '<td class=n></td><td class=c></td>'
    marks = [Mark(m.start, m.end, _mark_attributes(review, m, which)) for m in side.marks]
    return f'<td class=n>{side.number}</td><td class=c>{highlight(side.text, review.dialect, marks)}</td>'


def _mark_attributes(review: Review, mark: Marked, which: str) -> str:
    if mark.edit in review.marker_edits:
        return f'class="chg {which} marker" title="provenance marker: serial, signature hash, tool version"'
    target = review.edit_targets[mark.edit] if mark.edit < len(review.edit_targets) else None
    return f'class="chg {which}"' + (f' data-t="{target}"' if target is not None else "")


def _data(review: Review, view: DiffView) -> dict:
    """The numbers the panel shows: the --report rows of the targets the page refers to."""
    if review.report is None:
        return {"targets": {}, "status": review.status}
    used = {review.edit_targets[m.edit] for row in view.rows for side in (row.old, row.new) if side
            for m in side.marks if m.edit < len(review.edit_targets)}
    used |= set(largest_corrections(review) + largest_remaining(review))
    targets = review.report.targets
    letters = list(review.result.binding.letters) if review.result.binding is not None else []
    return {
        "status": review.status, "units": review.report.units, "error_unit": review.report.error_unit,
        "axes": letters, "targets": {str(i): asdict(targets[i]) for i in sorted(u for u in used if u is not None)},
    }


def _num(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.6f}" if value == 0 or abs(value) >= 1e-3 else f"{value:.3e}"


def _json_island(data: dict) -> str:
    """JSON safe inside a <script> element (no '</' can close it)."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def _document(title: str, body: str, data: dict, panel: bool = True) -> str:
    aside = ('<aside id=panel aria-live=polite><p class=hint>Hover or click a marked number to see its target.'
             '</p></aside>') if panel else ""
    return f"""<!DOCTYPE html>
<html lang=en><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">
<title>{html.escape(title)}</title><style>{_CSS}{style_css(".code")}</style></head>
<body class="{'with-panel' if panel else 'no-panel'}">
{aside}
<main>
{body}
</main>
<script type="application/json" id=review-data>{_json_island(data)}</script>
<script>{_SCRIPT}</script>
</body></html>
"""


def render_index(entries: list[tuple[Review, str]]) -> str:
    """The batch's index page: failures first, then every program, each linking to its page."""
    ordered = sorted(entries, key=lambda e: (not e[0].failed, e[0].path))
    failed = sum(1 for review, _ in entries if review.failed)
    rows = []
    for review, link in ordered:
        report = review.report
        if report is None:
            first = review.errors[0] if review.errors else None
            what = (f"{first.line}:{first.column} {html.escape(first.kind)}: {html.escape(first.message)}"
                    if first else "")
            rows.append(f'<tr class=s-failed><td><a href="{html.escape(link)}">{html.escape(review.path)}</a></td>'
                        f"<td>failed</td><td colspan=4>{_plural(len(review.errors), 'error')}; {what}</td></tr>")
            continue
        unit = report.error_unit
        rows.append(
            f'<tr class=s-{review.status}><td><a href="{html.escape(link)}">{html.escape(review.path)}</a></td>'
            f"<td>{review.status}</td><td>{len(report.targets)}</td>"
            f"<td>{_num(report.error_before.max)} → {_num(report.error_after.max)} {unit}</td>"
            f"<td>{report.lines_added}</td><td>{len(review.warnings)}</td></tr>")
    body = f"""<header><h1>Review of {len(entries)} programs</h1>
<p>{failed} failed, {len(entries) - failed} rewritten or unchanged; failures are listed first.</p></header>
<section><table class=index><tr><th>program</th><th>status</th><th>targets</th><th>worst landing error,
as written → rewritten</th><th>lines added</th><th>warnings</th></tr>{''.join(rows)}</table></section>"""
    return _document("review of a batch", body, {"status": "index", "targets": {}}, panel=False)


_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:0;color:#222;background:#fafafa}
main{padding:0 16px 40px}.with-panel main{margin-right:300px}
h1{font-size:20px;margin:12px 0 6px}h2{font-size:16px;margin:18px 0 6px}
table{border-collapse:collapse}th,td{padding:2px 8px;text-align:left;vertical-align:top}
.facts th,.counts th,.errors-table th{color:#555;font-weight:600}
.errors-table td,.index td{font-variant-numeric:tabular-nums}
.status{font-size:13px;padding:2px 8px;border-radius:10px;background:#ddd;vertical-align:middle}
.s-rewritten{background:#d5ecd9}.s-failed{background:#f6d2cf}.s-unchanged{background:#e4e4e4}
section.errors{border-left:4px solid #c0392b;padding-left:10px}
section.warnings{border-left:4px solid #d68910;padding-left:10px}
.hint{color:#666;font-size:12px}
.overview{display:grid;grid-template-columns:minmax(0,1fr) auto;gap:16px;align-items:start}.errors-table{white-space:nowrap;font-size:13px}
.plots{display:flex;flex-wrap:wrap;gap:8px}.plots figure{margin:0;background:#fff;border:1px solid #ddd}
.plots svg{width:290px;height:auto;display:block}
.facts{font-size:13px}.facts th,.facts td{padding:0 8px}
table.diff{font:12px/1.35 ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;background:#fff;width:100%;
 border:1px solid #ddd;table-layout:fixed}
table.diff td.n{width:4.5em;color:#999;text-align:right;user-select:none;border-right:1px solid #eee}
table.diff td.c{white-space:pre-wrap;overflow-wrap:anywhere}
table.diff th:nth-child(odd){width:4.5em}
tr.k-changed td.c{background:#fffbe6}tr.k-added td.c:last-child{background:#e6f6ea}
tr.k-removed td.c{background:#fdecea}
tr.gap td{background:#eef2f7;color:#567;text-align:center;font-style:italic}
tr.ann td{color:#a93226;white-space:pre-wrap;font-weight:600}tr.a-warning td{color:#9a6a00}
.chg{border-radius:2px;cursor:pointer}.chg.old{background:#f7c6c0}.chg.new{background:#bfe3c6}
.chg.marker{background:#dde3f0}.chg.sel{outline:2px solid #1f6fb4}
#panel{position:fixed;right:0;top:0;bottom:0;width:290px;overflow:auto;background:#fff;border-left:1px solid #ccc;
 padding:10px 12px;box-sizing:border-box;font-size:13px}
#panel table td,#panel table th{padding:1px 6px}#panel h3{margin:4px 0 8px;font-size:15px}
.note{background:#eef2f7;padding:4px 8px;border-radius:4px}
"""

_SCRIPT = r"""
window.addEventListener('error', function (e) { document.body.setAttribute('data-error', String(e.message)); });
(function () {
  try {
    var data = JSON.parse(document.getElementById('review-data').textContent);
    var panel = document.getElementById('panel') || document.createElement('aside');
    var pinned = null;
    function esc(s) { return String(s).replace(/[&<>"]/g, function (c) {
      return {'&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;'}[c]; }); }
    function num(v) {
      if (v === null || v === undefined) return '\u2013';
      if (v === 0 || Math.abs(v) >= 1e-3) return v.toFixed(6);
      return v.toExponential(3);
    }
    function show(mark) {
      var key = mark.getAttribute('data-t');
      var t = key === null ? null : data.targets[key];
      if (!t) {
        panel.innerHTML = '<h3>' + esc(mark.title || 'not a target') + '</h3>';
        return;
      }
      var unit = data.error_unit, h = [];
      h.push('<h3 id=panel-title>target ' + t.line + ':' + t.column + ' ' + esc(t.command) + '</h3>');
      h.push('<p>this number: <code>' + esc(mark.textContent) + '</code> (' +
             (mark.classList.contains('old') ? 'as written' : 'rewritten') + ')</p>');
      h.push('<table><tr><th>intended</th><th></th></tr>');
      Object.keys(t.intended_pose).forEach(function (k) {
        h.push('<tr><td>' + esc(k) + '</td><td class=v data-k="pose-' + esc(k) + '">' +
               num(t.intended_pose[k]) + ' ' + esc(data.units[k]) + '</td></tr>');
      });
      h.push('</table><table><tr><th>axis</th><th>as written</th><th>rewritten</th></tr>');
      t.original.forEach(function (v, i) {
        h.push('<tr><td>' + esc(data.axes[i] || '\u2013') + '</td><td class=v data-k="original-' + i + '">' + v +
               '</td><td class=v data-k="emitted-' + i + '">' + t.emitted[i] + '</td></tr>');
      });
      h.push('</table><table><tr><th></th><th>as written</th><th>rewritten</th></tr>');
      h.push('<tr><td>landing error [' + esc(unit) + ']</td><td class=v data-k=error_before>' + num(t.error_before) +
             '</td><td class=v data-k=error_after>' + num(t.error_after) + '</td></tr>');
      h.push('<tr><td>path deviation [' + esc(unit) + ']</td><td class=v data-k=path_deviation_before>' +
             num(t.path_deviation_before) + '</td><td class=v data-k=path_deviation_after>' +
             num(t.path_deviation_after) + '</td></tr></table>');
      h.push('<p>path: ' + esc(t.interior === 'none' ? 'none (a rapid or independent-axis move: end point only)' :
             t.interior) + '; lines added: ' + t.lines_added + '</p>');
      panel.innerHTML = h.join('');
    }
    function select(mark) {
      document.querySelectorAll('.chg.sel').forEach(function (m) { m.classList.remove('sel'); });
      if (mark) mark.classList.add('sel');
    }
    document.addEventListener('mouseover', function (e) {
      var mark = e.target.closest && e.target.closest('.chg');
      if (mark && !pinned) show(mark);
    });
    document.addEventListener('click', function (e) {
      var mark = e.target.closest && e.target.closest('.chg');
      if (!mark) return;
      pinned = pinned === mark ? null : mark;
      select(pinned);
      show(mark);
    });
    document.querySelectorAll('a.tlink').forEach(function (a) {
      a.addEventListener('click', function () {
        var row = document.getElementById('L' + a.textContent.split(':')[0]);
        var mark = row && row.querySelector('.chg.new[data-t="' + a.getAttribute('data-t') + '"]');
        if (mark) { pinned = mark; select(mark); show(mark); }
      });
    });
    var first = document.querySelector('.chg[data-t]');
    first = document.querySelector('.chg.new[data-t]') || first;
    if (first && location.hash === '#select-first') { pinned = first; select(first); show(first); }
    document.body.setAttribute('data-marks', String(document.querySelectorAll('.chg').length));
    document.body.setAttribute('data-ok', '1');
  } catch (err) {
    document.body.setAttribute('data-error', String(err));
  }
})();
"""
