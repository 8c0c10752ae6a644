"""``pbm report``: run the whole comparison and write ``index.html`` and ``results.json``.

The run, in one pass over :func:`pbm.executor.run_all` (serial, local processes or Dask):

1. for every lecture scenario × engine that can run it, one task: the work-precision ladder
   (:func:`comparisons.ladder.ladder_task`; for an error-controlled engine variant the ladder of target
   accuracies, :func:`comparisons.accuracy_ladder.accuracy_ladder_task`) plus the run at the scenario's own dt (static scenarios: that
   run only); every point runs in a persistent child process per engine, so a crash costs one point;
2. for every hard case × engine, one task (:func:`comparisons.stability.hard_case_task`): the run at the
   case's dt, and the bisection for the largest stable dt where the case has a ``dt_range``;
3. ``results.json`` (every record, failures included) and the page (:func:`render_report`).

A tqdm bar on stderr shows progress.  Whatever happens — a task that raises, Ctrl-C, a rendering error —
what was computed is written: results.json first, then as much of the page as can be made.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
import time
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from comparisons.ladder import LadderConfig, primary_metric
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.protocol import to_jsonable

from . import environment

SCHEMA = "pbm-report/1"

#: bisection settings for the hard cases: stop at hi/lo ≤ ratio or after max_probes runs
BISECT_FULL = {"ratio": 1.05, "max_probes": 12, "max_steps": 200_000}
BISECT_QUICK = {"ratio": 1.6, "max_probes": 4, "max_steps": 20_000}
#: a hard case's run predicted to cost more CPU seconds than this is skipped for cost
HARD_RUN_BUDGET_S = 8.0


def _bodies(sc: catalog.Scenario) -> int:
    """How many bodies a scene has, as far as its request shows: the most rows of a numeric table among its
    parameters (a particle system's initial velocities, one row per particle), else 1."""
    rows = [len(v) for v in sc.request().params.values()
            if isinstance(v, list) and v and all(isinstance(r, list) and r and
                                                 all(isinstance(x, (int, float)) for x in r) for r in v)]
    return max(rows, default=1)


def _estimate_cost(sc: catalog.Scenario, config: LadderConfig) -> float:
    """Steps a task will take, times its model's cost per step and its bodies (for ordering: longest first,
    so the workers finish together instead of one running a thousand-body ladder alone at the end)."""
    if sc.time is None:
        return 1.0
    steps = [min(round(sc.time.duration / dt), config.max_steps + 1) for dt in config.dts()]
    return sc.spec.cost_weight * _bodies(sc) * (sum(s for s in steps if s <= config.max_steps)
                                                + sc.time.duration / sc.time.dt)


def plan(scenarios: list[catalog.Scenario], engines: list[str], support: dict[str, dict[str, str | None]],
         config: LadderConfig, bisect: dict[str, Any] | None, truth_cache: str | None,
         quick: bool = False) -> list[tuple]:
    """The tasks for :func:`pbm.executor.run_all`, longest first."""
    from comparisons.accuracy_ladder import (
        DEFAULT_TARGETS,
        QUICK_TARGETS,
        accuracy_ladder_task,
        is_error_controlled,
    )
    from comparisons.ladder import ladder_task
    from comparisons.stability import hard_case_task

    tasks = []
    for sc in scenarios:
        for eng in engines:
            if support[sc.name][eng] is not None:
                continue
            cost = _estimate_cost(sc, config)
            if sc.hard_case is not None:
                tasks.append((cost * 2, ("hard", sc.name, eng),
                              hard_case_task, (sc.name, eng, bisect, config.isolate, truth_cache,
                                               config.point_timeout_s, HARD_RUN_BUDGET_S)))
            elif is_error_controlled(eng) and sc.time is not None:
                # an error-controlled integrator chooses its steps: a ladder of target accuracies instead of
                # dt, at the dt ladder's coarsest step (the output spacing and the largest step allowed)
                targets = list(QUICK_TARGETS if quick else DEFAULT_TARGETS)
                options = {"repeats": config.repeats, "repeat_budget_s": config.repeat_budget_s,
                           "point_budget_s": config.point_budget_s, "dt": min(config.dt_max, sc.time.duration),
                           "warmup": config.warmup}
                tasks.append((cost, ("ladder", sc.name, eng), accuracy_ladder_task,
                              (sc.name, eng, targets, truth_cache, config.isolate, config.point_timeout_s,
                               options)))
            else:
                tasks.append((cost, ("ladder", sc.name, eng), ladder_task,
                              (sc.name, eng, asdict(config), truth_cache)))
    tasks.sort(key=lambda t: -t[0])
    return [t[1:] for t in tasks]


def scenario_entry(sc: catalog.Scenario) -> dict[str, Any]:
    """What the page needs to know of a scenario, so results.json renders without the catalog."""
    prim = primary_metric(sc)
    plot = sc.plot or (asdict(sc.spec.plot) if sc.spec.plot else None)
    return {"title": sc.title, "model": sc.model, "lecture": sc.lecture, "checks": sc.checks, "truth": sc.truth,
            "time": sc.time.model_dump() if sc.time else None, "hard_case": sc.hard_case,
            "primary": {"metric": prim[0], "unit": prim[1], "target": prim[2]} if prim else None, "plot": plot,
            "metrics": {m.name: {"unit": m.unit, "doc": m.doc} for m in sc.spec.metrics}}


def resolve_engines(engines: list[str] | None) -> list[str]:
    """All registered engines and variants, or the named ones: an unknown name is an error; an engine that
    is registered but fails to load is kept (every cell of its column then says why)."""
    from pbm.matrix import engine_labels

    if not engines:
        return engine_labels()
    out = []
    for e in engines:
        e = e.strip()
        if not e:
            raise PbmError("--engines has an empty name (use e.g. --engines reference,mujoco:rk4)")
        try:
            registry.get(e)
        except PbmError:  # unknown engine or variant, a student path that is not there
            raise
        except Exception:  # noqa: BLE001 - registered but broken: reported in the matrix, not fatal
            pass
        if e not in out:
            out.append(e)
    return out


def resolve_scenarios(names: list[str] | None) -> list[catalog.Scenario]:
    if not names:
        return list(catalog.catalog().values())
    return [catalog.get(n.strip()) for n in names]


def build_report(out_dir: str = "reports/out", quick: bool = False, engines: list[str] | None = None,
                 executor: str = "process", workers: int | None = None, argv: list[str] | None = None,
                 scenarios: list[str] | None = None, config: LadderConfig | None = None,
                 progress: bool = True, ladder: dict[str, Any] | None = None) -> Path:
    """Run everything and write ``out_dir/results.json`` and ``out_dir/index.html``; returns the page's path.

    ``scenarios`` restricts the catalog; ``config`` replaces the ladder (default: full, or quick) and
    ``ladder`` changes some of its fields (dt_max, dt_min, max_steps, repeats, …; None values ignored).
    """
    from pbm.executor import parse_executor, run_all
    from pbm.matrix import support_matrix

    t_start = time.perf_counter()
    parse_executor(executor)
    if workers is not None and workers < 1:
        raise PbmError(f"--workers must be at least 1, got {workers}")
    config = config or (LadderConfig.quick() if quick else LadderConfig())
    changes = {k: v for k, v in (ladder or {}).items() if v is not None}
    if changes:
        from dataclasses import fields, replace

        known = {f.name for f in fields(LadderConfig)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise PbmError(f"unknown ladder setting {unknown[0]!r} (settings: {', '.join(sorted(known))})")
        config = replace(config, **changes)
    if config.max_steps < 1 or config.repeats < 1:
        raise PbmError(f"--max-steps and --repeats must be at least 1, got {config.max_steps} and {config.repeats}")
    config.dts()  # validates the ladder
    bisect = BISECT_QUICK if quick else BISECT_FULL
    engine_list = resolve_engines(engines)
    quick_subset = None
    if quick:
        from comparisons.accuracy_ladder import DEFAULT_TARGETS, QUICK_TARGETS

        from .quick import quick_engines, subset

        left_out: list[str] = []
        if not engines:  # named engines run as named
            engine_list, left_out = quick_engines(engine_list)
        quick_subset = subset(left_out, config, LadderConfig(), QUICK_TARGETS, DEFAULT_TARGETS, BISECT_QUICK,
                              BISECT_FULL)
    scenario_list = resolve_scenarios(scenarios)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PbmError(f"cannot create the output folder {out_dir}: {exc.strerror}") from None
    support = support_matrix(scenario_list, engine_list)
    results: dict[str, Any] = {
        "schema": SCHEMA, "complete": False, "quick": quick, "quick_subset": quick_subset,
        "command": environment.command_line(argv), "argv": list(argv or []),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "git_revision": environment.git_revision(), "machine": environment.machine(),
        "packages": environment.package_versions(),
        "config": {"ladder": asdict(config), "dts": config.dts(), "bisect": bisect, "engines": engine_list,
                   "executor": executor, "workers": workers},
        "seeds": {sc.name: {k: p.value for k, p in sc.params.items() if "seed" in k} for sc in scenario_list
                  if any("seed" in k for k in sc.params)},
        "scenarios": {sc.name: scenario_entry(sc) for sc in scenario_list},
        "models": {m: {"title": spec.title, "lecture": spec.lecture, "order": spec.order}
                   for m, spec in registry.models().items() if any(sc.model == m for sc in scenario_list)},
        "hard_extras": {sc.name: to_jsonable(sc.spec.hard_case_extras(sc.hard_case)) for sc in scenario_list
                        if sc.hard_case is not None},
        "support": support, "ladders": [], "hard_cases": [], "errors": [], "timing": {},
    }
    cache = tempfile.mkdtemp(prefix="pbm-truths-")
    tasks = plan(scenario_list, engine_list, support, config, bisect, cache, quick=quick)
    t_run = time.perf_counter()
    interrupted: BaseException | None = None
    try:
        from tqdm import tqdm

        with tqdm(total=len(tasks), desc="pbm report", unit="task", file=sys.stderr, disable=not progress,
                  dynamic_ncols=True) as bar:
            for key, value, error in run_all(tasks, executor=executor, workers=workers):
                kind, name, eng = key
                bar.set_postfix_str(f"{name} · {eng}", refresh=False)
                bar.update(1)
                if error is not None:
                    if isinstance(error, PbmError):
                        raise error
                    results["errors"].append({"scenario": name, "engine": eng, "task": kind,
                                              "reason": f"{type(error).__name__}: {error}"})
                    continue
                results["ladders" if kind == "ladder" else "hard_cases"].append(value)
        results["complete"] = True
    except KeyboardInterrupt as exc:
        interrupted = exc
    finally:
        from comparisons.worker import close_runners

        close_runners()  # children of this process (serial executor); pool workers' children exit with them
        shutil.rmtree(cache, ignore_errors=True)
        results["timing"].update(run_s=time.perf_counter() - t_run, **phase_totals(results))
        results["timing"]["wall_s"] = time.perf_counter() - t_start
        write_results(results, out / "results.json")
    t_render = time.perf_counter()
    try:
        path = render_report(results, out)
    finally:
        results["timing"]["render_s"] = time.perf_counter() - t_render
        results["timing"]["wall_s"] = time.perf_counter() - t_start
        write_results(results, out / "results.json")
    if interrupted is not None:
        raise interrupted
    return path


def phase_totals(results: dict[str, Any]) -> dict[str, float]:
    """Seconds spent in the engines, in truth computation and in evaluation, and the CPU seconds of the
    workers' children over their jobs (``cpu_s``), summed over every run."""
    tot = {"engine_s": 0.0, "engine_cpu_s": 0.0, "truth_s": 0.0, "eval_s": 0.0, "cpu_s": 0.0}

    def add(ph: dict[str, Any] | None) -> None:
        for k in tot:
            v = (ph or {}).get(k)
            if isinstance(v, (int, float)) and math.isfinite(v):
                tot[k] += v

    for lad in results["ladders"]:
        for p in lad.get("points", []):
            add(p.get("phases"))
        add((lad.get("default") or {}).get("phases"))
    for hc in results["hard_cases"]:
        for r in hc.get("runs", []):
            add(r.get("phases"))
    return tot


def write_results(results: dict[str, Any], path: Path) -> None:
    """results.json, valid JSON (non-finite numbers as the strings "nan", "inf"), written atomically."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(to_jsonable(results), indent=1, allow_nan=False), encoding="utf-8")
    tmp.replace(path)


def load_results(path: str | Path) -> dict[str, Any]:
    """Read a results.json, with a one-line error naming what is wrong."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PbmError(f"{p}: no such results file") from None
    except json.JSONDecodeError as exc:
        raise PbmError(f"{p}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise PbmError(f"{p}: not a pbm report results file (schema {SCHEMA!r} expected)")
    return data


def render_report(results: dict[str, Any], out_dir: str | Path) -> Path:
    """Write ``index.html`` for ``results`` (as built above, or loaded from results.json)."""
    from .render import render_page

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    html = render_page(json.loads(json.dumps(to_jsonable(results), allow_nan=False)))
    path = out / "index.html"
    path.write_text(html, encoding="utf-8")
    return path
