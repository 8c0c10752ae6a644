"""The look shared by every page the harness writes (the report, per-student feedback pages).

:data:`CSS` is the page style; :func:`page` wraps a body in a complete, self-contained HTML document:
no network, no external scripts, fonts or images (system font stacks only), readable in a browser
and printable (print CSS drops the navigation and keeps tables and plots whole).

Classes the body may use:

- ``badge pass`` / ``badge fail`` / ``badge skip`` / ``badge warn`` — a small coloured label;
- ``table.sortable`` — a click on a header sorts by that column (numbers numerically, a
  ``data-sort`` attribute on a cell overrides its text);
- ``figure.plot`` — an inline SVG plot with a ``figcaption``;
- ``div.summary`` / ``div.card`` — boxed blocks; ``p.note`` — small grey text; ``nav.toc`` — contents.

The API (``CSS``, ``SORT_JS``, ``page(title, body_html)``) is stable: the grader imports it.
"""

from __future__ import annotations

import html

CSS = """
:root { --fg: #1d2330; --muted: #5b6475; --line: #d8dde6; --bg: #ffffff; --panel: #f6f8fb;
        --pass: #1a7f37; --pass-bg: #dafbe1; --fail: #b42318; --fail-bg: #fee4e2;
        --warn: #8a5a00; --warn-bg: #fff3c4; --skip: #4b5563; --skip-bg: #eceff3; --accent: #2451b3; }
* { box-sizing: border-box; }
html { font-size: 15px; }
body { margin: 0 auto; max-width: 1180px; padding: 1.5rem 2rem 4rem; color: var(--fg); background: var(--bg);
       font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Noto Sans", "DejaVu Sans", Arial, sans-serif;
       line-height: 1.45; }
h1 { font-size: 1.9rem; margin: 0.2rem 0 0.6rem; }
h2 { font-size: 1.45rem; margin: 2.4rem 0 0.6rem; padding-bottom: 0.25rem; border-bottom: 2px solid var(--line); }
h3 { font-size: 1.12rem; margin: 1.6rem 0 0.4rem; }
a { color: var(--accent); }
code, pre, .mono { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 0.88em; }
pre { background: var(--panel); border: 1px solid var(--line); padding: 0.6rem 0.8rem; overflow-x: auto;
      white-space: pre-wrap; word-break: break-all; }
p.note, .note { color: var(--muted); font-size: 0.88rem; }
nav.toc { background: var(--panel); border: 1px solid var(--line); padding: 0.5rem 1rem; margin: 1rem 0; }
nav.toc ol { margin: 0.2rem 0; padding-left: 2rem; columns: 2; column-gap: 3rem; }
div.summary, div.card { background: var(--panel); border: 1px solid var(--line); border-radius: 6px;
                        padding: 0.8rem 1.1rem; margin: 0.8rem 0; }
div.summary ul, div.card ul { margin: 0.3rem 0; padding-left: 1.2rem; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.9rem; width: auto; max-width: 100%; }
th, td { border: 1px solid var(--line); padding: 0.28rem 0.55rem; text-align: left; vertical-align: top; }
th { background: var(--panel); font-weight: 600; white-space: nowrap; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr:nth-child(even) td { background: #fbfcfe; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th::after { content: " \\2195"; color: #9aa3b2; font-size: 0.8em; }
table.sortable th.asc::after { content: " \\2191"; color: var(--fg); }
table.sortable th.desc::after { content: " \\2193"; color: var(--fg); }
.scroll { overflow-x: auto; }
.badge { display: inline-block; padding: 0.02rem 0.45rem; border-radius: 0.7rem; font-size: 0.78rem;
         font-weight: 600; white-space: nowrap; border: 1px solid transparent; }
.badge.pass { color: var(--pass); background: var(--pass-bg); border-color: #aee9bd; }
.badge.fail { color: var(--fail); background: var(--fail-bg); border-color: #f9c2bd; }
.badge.warn { color: var(--warn); background: var(--warn-bg); border-color: #f0d98a; }
.badge.skip { color: var(--skip); background: var(--skip-bg); border-color: #d5dae1; }
figure.plot { margin: 0.8rem 0 1.2rem; display: inline-block; vertical-align: top; max-width: 100%; }
.plots figure.plot { flex: 1 1 440px; max-width: 560px; margin: 0.4rem 0 0.8rem; }
figure.plot svg { width: 100%; max-width: 100%; height: auto; display: block; }
figure.plot figcaption { color: var(--muted); font-size: 0.85rem; max-width: 560px; }
.plots { display: flex; flex-wrap: wrap; gap: 0.8rem 1.4rem; align-items: flex-start; }
details { margin: 0.4rem 0; }
summary { cursor: pointer; }
header h1 { font-size: 1.5rem; margin-bottom: 0.2rem; }
header p.note { margin: 0.2rem 0; }
details.quick { margin: 0.4rem 0; padding: 0.4rem 0.8rem; font-size: 0.88rem; }
nav.toc.line { font-size: 0.8rem; padding: 0.3rem 0.7rem; margin: 0.5rem 0; line-height: 1.6; }
h2.first { margin-top: 0.8rem; }
div.summary > h3:first-child { margin-top: 0.2rem; }
table.matrix { width: 100%; table-layout: fixed; }
table.matrix th.model { width: 27%; }
table.matrix td { overflow-wrap: anywhere; }
table.matrix td, table.matrix th { padding: 0.22rem 0.4rem; }
details.variants { margin: 0.1rem 0 0; }
details.variants > summary { display: block; font-size: 0.74rem; color: var(--muted); line-height: 1.3; }
details.variants > summary::before { content: "▸ "; }
details.variants[open] > summary::before { content: "▾ "; }
details.variants ul { list-style: none; margin: 0.1rem 0 0; padding: 0; font-size: 0.8rem; }
details.variants li { margin: 0.08rem 0; }
details.variants .vname { color: var(--muted); margin-right: 0.25rem; }
p.reference-only { font-size: 0.88rem; margin: 0.3rem 0 0.6rem; }
ul.findings { padding-left: 1.1rem; }
ul.findings > li { margin: 0.25rem 0; }
ul.findings details { display: inline; margin: 0; }
ul.findings details > summary { display: inline; }
ul.findings details[open] > summary { display: block; }
@media print {
  html { font-size: 11px; }
  body { max-width: none; padding: 0; }
  nav.toc, .noprint { display: none; }
  h2 { break-before: page; }
  h2.first, .summary + h2 { break-before: auto; }
  table, figure.plot, div.card { break-inside: avoid; }
  details > *:not(summary) { display: block; }
  a { color: inherit; text-decoration: none; }
  table.sortable th::after { content: ""; }
}
"""

#: Sorts ``table.sortable`` by the clicked column; numbers (or ``data-sort``) numerically.
SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      var dir = th.classList.contains('asc') ? -1 : 1;
      table.querySelectorAll('th').forEach(function (h) { h.classList.remove('asc', 'desc'); });
      th.classList.add(dir === 1 ? 'asc' : 'desc');
      function key(row) {
        var cell = row.cells[col]; if (!cell) return '';
        var s = cell.hasAttribute('data-sort') ? cell.getAttribute('data-sort') : cell.textContent.trim();
        var x = parseFloat(s); return (s !== '' && !isNaN(x) && isFinite(s)) ? x : s.toLowerCase();
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x === typeof y) return (x < y ? -1 : x > y ? 1 : 0) * dir;
        return (typeof x === 'number' ? -1 : 1) * dir;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def page(title: str, body_html: str) -> str:
    """A complete self-contained HTML5 document: ``title`` (escaped) and ``body_html`` (trusted HTML)."""
    return (
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
        f"{body_html}\n<script>{SORT_JS}</script>\n</body>\n</html>\n"
    )
