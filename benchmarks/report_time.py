"""How long the report takes, and where the time goes: engines, truth computation, evaluation, rendering.

Builds the report (``--quick`` ladder with ``pbm bench --quick``, else the full one) into a temporary
folder and prints its wall time and the split.  Engine, truth and evaluation seconds are measured in
the worker processes around each call and summed over workers (CPU-seconds of work); rendering is
the wall time of writing the page.  Shares are of the measured total, so they compare within this run.
"""

from __future__ import annotations

import tempfile
from collections import defaultdict

from pbm.executor import default_workers


def split_by_engine(results: dict) -> dict[str, dict[str, float]]:
    """Engine, truth and evaluation seconds per engine (ladders, default runs and hard-case runs)."""
    out: dict[str, dict[str, float]] = defaultdict(lambda: {"engine_s": 0.0, "truth_s": 0.0, "eval_s": 0.0})

    def add(eng: str, ph: dict | None) -> None:
        for k in ("engine_s", "truth_s", "eval_s"):
            v = (ph or {}).get(k)
            if isinstance(v, (int, float)):
                out[eng][k] += v

    for lad in results["ladders"]:
        for p in lad["points"]:
            add(lad["engine"], p.get("phases"))
        add(lad["engine"], (lad.get("default") or {}).get("phases"))
    for hc in results["hard_cases"]:
        for r in hc["runs"]:
            add(hc["engine"], r.get("phases"))
    return dict(out)


def bench(quick: bool) -> None:
    from reports.build import build_report, load_results

    workers = default_workers()
    with tempfile.TemporaryDirectory(prefix="pbm-bench-report-") as out:
        build_report(out, quick=quick, argv=["pbm", "report"] + (["--quick"] if quick else []), progress=False)
        r = load_results(f"{out}/results.json")
    t = r["timing"]
    work = t["engine_s"] + t["truth_s"] + t["eval_s"]
    other = t["wall_s"] - t["run_s"] - t["render_s"]
    print(f"report ({'quick' if quick else 'full'} ladder, {len(r['config']['engines'])} engines, "
          f"{len(r['scenarios'])} scenarios, {workers} workers): {t['wall_s']:.1f} s wall")
    print(f"  running the tasks  {t['run_s']:7.1f} s wall")
    print(f"  rendering the page {t['render_s']:7.1f} s wall ({t['render_s'] / t['wall_s']:.0%} of the total)")
    print(f"  setup and writing  {other:7.1f} s wall")
    print(f"  work inside the workers, summed: {work:.1f} CPU-s = {work / max(t['run_s'], 1e-9):.2f} busy workers"
          f" on average over the run ({workers} available)")
    for k, name in (("engine_s", "engines (stepping, setup, repeats)"), ("truth_s", "truth computation"),
                    ("eval_s", "evaluation (metrics, hard-case criteria)")):
        print(f"    {name:40s} {t[k]:7.1f} CPU-s  {t[k] / work:5.0%}")
    print("  per engine (CPU-s: engine / truth / eval):")
    for eng, ph in sorted(split_by_engine(r).items(), key=lambda kv: -kv[1]["engine_s"]):
        print(f"    {eng:24s} {ph['engine_s']:7.1f} / {ph['truth_s']:5.1f} / {ph['eval_s']:5.1f}")
    print("  (timings are of a shared machine: compare shares within one run, not seconds across runs)")
