"""Build the HTML report: run every scenario on every engine, write index.html and results.json.

(First version: the reference results as a plain table; the full report is issue 4.)
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from pbm import scenario as catalog
from pbm.runner import run_case


def build_report(out_dir: str = "reports/out", quick: bool = False, engines: list[str] | None = None,
                 executor: str = "process", workers: int | None = None, argv: list[str] | None = None) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = [run_case(name, "reference", trajectories=False) for name in catalog.catalog()]
    (out / "results.json").write_text(json.dumps({"records": records}, indent=1))
    rows = []
    for r in records:
        metrics = ", ".join(f"{k} = {v:.3g}" if isinstance(v, float) else f"{k} = {v}"
                            for k, v in r.get("metrics", {}).items())
        rows.append(f"<tr><td>{html.escape(r['scenario'])}</td><td>{html.escape(r['status'])}</td>"
                    f"<td>{'pass' if r.get('passed') else 'FAIL'}</td><td>{html.escape(metrics)}</td></tr>")
    page = ("<!doctype html><meta charset=utf-8><title>pbm report</title><h1>pbm-harness: reference results</h1>"
            "<table border=1><tr><th>scenario</th><th>status</th><th>checks</th><th>metrics</th></tr>"
            + "".join(rows) + "</table>")
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path
