"""How long the report takes, and where the time goes: per engine, per scenario and per cell.

Builds the quick report and then the full one (``pbm bench --quick``: the quick one only) into a temporary
folder, each as ``pbm report`` would (local processes, all cores), and prints for each:

- wall seconds, and CPU seconds of the whole process tree (this process and every child it reaped: the
  pool's workers and their engine processes, ``getrusage``) — on a shared machine wall time swells with
  the other users' load and CPU seconds much less, so compare CPU seconds between runs and machines;
- the split: running the tasks, rendering the page, the rest;
- CPU seconds of the engine processes per engine, per scenario and for the costliest cells (each job's
  ``phases.cpu_s``, measured in the engine process around the whole job: runs, repeats, truth, evaluation).
"""

from __future__ import annotations

import resource
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterator
from typing import Any

from pbm.executor import default_workers


def _jobs(results: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any]]]:
    """(scenario, engine, phases) of every job the report ran: ladder points, default runs, hard-case runs."""
    for lad in results["ladders"]:
        for p in lad["points"]:
            yield lad["scenario"], lad["engine"], p.get("phases") or {}
        yield lad["scenario"], lad["engine"], (lad.get("default") or {}).get("phases") or {}
    for hc in results["hard_cases"]:
        for r in hc["runs"]:
            yield hc["scenario"], hc["engine"], r.get("phases") or {}


def split(results: dict[str, Any], key: str = "cpu_s") -> dict[str, dict[Any, float]]:
    """Seconds of ``key`` (a phase) summed per engine, per scenario and per (scenario, engine) cell."""
    out: dict[str, dict[Any, float]] = {"engine": defaultdict(float), "scenario": defaultdict(float),
                                        "cell": defaultdict(float)}
    for scn, eng, ph in _jobs(results):
        v = ph.get(key)
        if isinstance(v, (int, float)):
            out["engine"][eng] += v
            out["scenario"][scn] += v
            out["cell"][(scn, eng)] += v
    return out


def _cpu() -> float:
    """CPU seconds of this process and of every child it has reaped (user + system)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def measure(quick: bool) -> dict[str, Any]:
    """Build one report in a temporary folder: its results with ``wall_s`` and ``cpu_tree_s`` added."""
    from reports.build import build_report, load_results

    with tempfile.TemporaryDirectory(prefix="pbm-bench-report-") as out:
        c0, t0 = _cpu(), time.perf_counter()
        build_report(out, quick=quick, argv=["pbm", "report"] + (["--quick"] if quick else []), progress=False)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        r = load_results(f"{out}/results.json")
    r["bench"] = {"wall_s": wall, "cpu_tree_s": cpu}
    return r


def show(r: dict[str, Any], top: int = 8) -> None:
    t, b = r["timing"], r["bench"]
    workers = default_workers()
    left_out = (r.get("quick_subset") or {}).get("engines_left_out") or []
    print(f"report ({'quick' if r['quick'] else 'full'}: {len(r['config']['engines'])} engines and variants"
          f"{f' ({len(left_out)} left out)' if left_out else ''}, {len(r['scenarios'])} scenarios,"
          f" {workers} workers): {b['wall_s']:.1f} s wall, {b['cpu_tree_s']:.1f} CPU-s (the whole process tree)")
    other = t["wall_s"] - t["run_s"] - t["render_s"]
    print(f"  running the tasks  {t['run_s']:7.1f} s wall")
    print(f"  rendering the page {t['render_s']:7.1f} s wall")
    print(f"  setup and writing  {other:7.1f} s wall")
    s = split(r)
    work = sum(s["engine"].values())
    print(f"  in the engine processes: {work:.1f} CPU-s ({work / max(b['cpu_tree_s'], 1e-9):.0%} of the tree's);"
          f" the rest is the pool, the parent, imports and rendering")
    for what in ("engine", "scenario"):
        print(f"  per {what} (CPU-s):")
        for k, v in sorted(s[what].items(), key=lambda kv: -kv[1]):
            if v >= 0.05:
                print(f"    {k:26s} {v:7.1f}  {v / max(work, 1e-9):5.1%}")
    print(f"  the {top} costliest cells (CPU-s):")
    for (scn, eng), v in sorted(s["cell"].items(), key=lambda kv: -kv[1])[:top]:
        print(f"    {scn:26s} {eng:26s} {v:6.1f}")


def bench(quick: bool) -> None:
    for q in ([True] if quick else [True, False]):
        show(measure(q))
        print()
    print("(a shared machine swells wall time: compare CPU-s across runs, wall s only on a quiet machine)")
