"""The batch's gradebook: one CSV row per submission, one column per lecture model, and the total.

The first data row, ``max_score``, holds each column's maximum; ``status`` is ``ok`` or a short reason
the submission could not run at all (a build failure, an import error); ``isolation`` is how it was sandboxed:
``namespaces`` (bubblewrap) or ``NONE`` (graded with ``--isolation=none``, the risk accepted).

Every cell goes through :func:`grading.neutral.csv_cell`: on one line, control characters escaped, and never
a formula when staff open the file in a spreadsheet (a submission called ``=HYPERLINK(…).py`` is text).
"""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from typing import Any

from .neutral import csv_cell
from .rubric import Rubric


def model_order(rubric: Rubric) -> list[str]:
    from pbm import scenario as catalog

    seen: dict[str, None] = {}
    for c in rubric.cases:
        seen.setdefault(catalog.get(c.scenario).model, None)
    return list(seen)


def csv_text(reports: list[dict[str, Any]], rubric: Rubric) -> str:
    models = model_order(rubric)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")

    def row(cells: list) -> None:
        w.writerow([csv_cell(c) for c in cells])

    row(["submission", "path", "status", "isolation", *models, "total", "max_score"])
    from pbm import scenario as catalog

    maxima: dict[str, float] = defaultdict(float)
    for c in rubric.cases:
        maxima[catalog.get(c.scenario).model] += c.points + (c.fidelity_points or 0.0)
    rows = []
    for r in reports:
        per: dict[str, float] = defaultdict(float)
        for c in r["cases"]:
            per[c["model"]] += c["score"]
        status = "ok" if not r.get("error") else " ".join(str(r["error"]).split())[:120]
        mode = r.get("isolation", {}).get("mode", "namespaces")
        isolation = "namespaces" if mode == "namespaces" else "NONE (not isolated: --isolation=none)"
        rows.append([r["id"], r["path"], status, isolation, *(f"{round(per[m], 4):g}" for m in models), f"{round(r['score'], 4):g}",
                     f"{r['max_score']:g}"])
    total = rubric.max_score()
    row(["max_score", "", "", "", *(f"{maxima[m]:g}" for m in models), f"{total:g}", f"{total:g}"])
    for r in rows:
        row(r)
    return buf.getvalue()
