"""What ``pbm report --quick`` runs of the full report, by rule, and the words the page uses to say so.

The quick report is a stated subset of the full one:

- **variants**: every engine's default (its plain name) and, where it has error-controlled variants
  (:func:`comparisons.accuracy_ladder.is_error_controlled`), the first of them — one fixed-step and one
  error-controlled integrator per engine; the other variants are left out (``--engines`` names any);
- **dt ladder**: :meth:`comparisons.ladder.LadderConfig.quick` (every other rung, one timed run per point);
- **accuracy ladder**: :data:`comparisons.accuracy_ladder.QUICK_TARGETS`;
- **hard cases**: the bisection of :data:`reports.build.BISECT_QUICK`.

:func:`subset` returns the record results.json keeps of it (``quick_subset``), the full run's settings
beside the quick ones, so the page says what was left out without the code at hand.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from pbm.matrix import by_family


def quick_engines(labels: list[str]) -> tuple[list[str], list[str]]:
    """(kept, left out) of ``labels``: per engine its default variant and its first error-controlled one."""
    from comparisons.accuracy_ladder import is_error_controlled

    kept: list[str] = []
    for labels_of in by_family(labels).values():
        kept.append(labels_of[0])
        controlled = [v for v in labels_of[1:] if is_error_controlled(v)]
        kept.extend(controlled[:1])
    return [v for v in labels if v in kept], [v for v in labels if v not in kept]


def subset(left_out: list[str], quick: Any, full: Any, quick_targets: Any, full_targets: Any,
           quick_bisect: dict[str, Any], full_bisect: dict[str, Any]) -> dict[str, Any]:
    """The ``quick_subset`` record: what was left out, and the quick and full settings side by side."""
    return {"engines_left_out": list(left_out),
            "rule": "each engine's default variant and its first error-controlled variant",
            "ladder": {"quick": {**asdict(quick), "dts": quick.dts()}, "full": {**asdict(full), "dts": full.dts()}},
            "targets": {"quick": list(quick_targets), "full": list(full_targets)},
            "bisect": {"quick": dict(quick_bisect), "full": dict(full_bisect)}}


def sentences(q: dict[str, Any]) -> list[str]:
    """What the page says about a quick run's subset, one sentence per part."""

    def fmt(x: float) -> str:
        return f"{x:.3g}"

    lq, lf = q["ladder"]["quick"], q["ladder"]["full"]
    out = []
    if q["engines_left_out"]:
        out.append(f"Variants: {q['rule']}; left out: {', '.join(q['engines_left_out'])}.")
    out.append(f"dt ladder: {len(lq['dts'])} steps from {fmt(lq['dts'][0])} s to {fmt(lq['dts'][-1])} s"
               f" (÷{lq['ratio']} each; the full report has {len(lf['dts'])}, ÷{lf['ratio']} down to"
               f" {fmt(lf['dts'][-1])} s), {lq['repeats']} timed run(s) per point (full: up to {lf['repeats']}),"
               f" points over {lq['max_steps']:,} steps or predicted over {fmt(lq['point_budget_s'])} CPU-s skipped"
               f" (full: {lf['max_steps']:,} steps, {fmt(lf['point_budget_s'])} s)"
               + (f"; the run at a scenario's own dt skipped where predicted over {fmt(lq['default_budget_s'])}"
                  f" CPU-s (full: {fmt(lf['default_budget_s'] or float('inf'))}; the findings list them)"
                  if lq.get("default_budget_s") else "") + ".")
    out.append(f"Accuracy ladder of the error-controlled variants: targets "
               f"{', '.join(fmt(a) for a in q['targets']['quick'])} (full: {fmt(q['targets']['full'][0])} …"
               f" {fmt(q['targets']['full'][-1])}, {len(q['targets']['full'])} targets).")
    bq, bf = q["bisect"]["quick"], q["bisect"]["full"]
    out.append(f"Hard cases: the largest stable dt to within ×{bq['ratio']:g} in at most {bq['max_probes']} probes"
               f" (full: ×{bf['ratio']:g}, {bf['max_probes']} probes); a case over {bq['max_steps']:,} steps is left"
               " out (the findings list them).")
    return out
