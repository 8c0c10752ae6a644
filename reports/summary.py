"""What the report's summary says, computed from results.json: which engines pass each lecture model,
which is most accurate and which is cheapest at equal error per scenario, hard-case survival, findings.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

from comparisons.cost import cheaper_ratio
from comparisons.criteria import num
from pbm.matrix import by_family

from .findings import findings

#: the implementation every engine is compared with, first in the summary
REFERENCE = "reference"


def model_titles(results: dict[str, Any]) -> dict[str, str]:
    """model → its section title, in the slides' order (as results.json recorded them)."""
    models = results.get("models") or {}
    return {m: v["title"] for m, v in sorted(models.items(), key=lambda kv: (kv[1].get("order", 100), kv[0]))}


def section_order(results: dict[str, Any], models: set[str]) -> list[str]:
    known = list(model_titles(results))
    return [m for m in known if m in models] + sorted(models - set(known))


def primary(results: dict[str, Any], scenario: str) -> tuple[str, str, float] | None:
    """(metric, unit, target) the sweeps of ``scenario`` used, as results.json recorded it."""
    p = (results.get("scenarios", {}).get(scenario) or {}).get("primary")
    return (p["metric"], p["unit"], p["target"]) if p else None


def main_metric(results: dict[str, Any], rec: dict[str, Any], scenario: str) -> str | None:
    """The metric that ranks engines on a scenario: the sweep's primary, else the first checked one."""
    prim = primary(results, scenario)
    if prim:
        return prim[0]
    checks = rec.get("checks") or []
    return checks[0]["metric"] if checks else None


def record_state(rec: dict[str, Any] | None) -> str:
    """pass | fail | crash | skip (left out for cost) | n/a (cannot run it) for one default-dt record."""
    if rec is None or rec.get("status") == "unsupported":
        return "n/a"
    if rec.get("status") == "skipped":
        return "skip"
    if rec.get("status") != "ok":
        return "crash"
    return "pass" if rec.get("passed") else "fail"


def index(results: dict[str, Any]) -> dict[str, Any]:
    """Lookup tables: default records and ladders by (scenario, engine); hard cases by (case, engine)."""
    default, ladders, hard = {}, {}, {}
    for lad in results.get("ladders", []):
        ladders[(lad["scenario"], lad["engine"])] = lad
        if lad.get("default"):
            default[(lad["scenario"], lad["engine"])] = lad["default"]
    for hc in results.get("hard_cases", []):
        hard[(hc["scenario"], hc["engine"])] = hc
    return {"default": default, "ladders": ladders, "hard": hard}


def columns(engines: list[str]) -> list[dict[str, Any]]:
    """The summary's columns: the reference first, then one per engine, its variants folded under its default
    (``{"family", "labels"}``, the default first)."""
    groups = by_family(engines)
    order = sorted(groups, key=lambda f: (f != REFERENCE, engines.index(groups[f][0])))
    return [{"family": f, "labels": groups[f]} for f in order]


def _aggregate(states: list[str]) -> str:
    ran = [s for s in states if s not in ("n/a", "skip")]
    if not ran:
        return "skip" if "skip" in states else "n/a"
    if all(s == "pass" for s in ran):
        return "pass"
    return "crash" if "crash" in ran and "fail" not in ran else "fail"


def _common_reason(reasons: list[str | None]) -> str | None:
    """What every engine says about a model it does not run, when they agree up to the first colon
    (``not a physics-engine model: …``), else None."""
    heads = {str(r).split(":")[0] for r in reasons if r}
    return heads.pop() if len(heads) == 1 and all(reasons) else None


def summarize(results: dict[str, Any]) -> dict[str, Any]:
    idx = index(results)
    engines = results["config"]["engines"]
    scen = results["scenarios"]
    lecture = [n for n, s in scen.items() if not s.get("hard_case")]
    hard_names = [n for n, s in scen.items() if s.get("hard_case")]
    by_model: dict[str, list[str]] = defaultdict(list)
    for n in lecture:
        by_model[scen[n]["model"]].append(n)

    # pass matrix: lecture model × engine; the models only the reference runs are one line
    passes, reference_only = [], []
    titles = model_titles(results)
    for model in section_order(results, set(by_model)):
        row = {"model": model, "title": titles.get(model, model), "cells": {}}
        for eng in engines:
            recs = [idx["default"].get((n, eng)) for n in by_model[model]]
            states = [record_state(r) for r in recs]
            ran = [s for s in states if s not in ("n/a", "skip")]
            row["cells"][eng] = {"state": _aggregate(states), "passed": sum(s == "pass" for s in ran),
                                 "ran": len(ran), "of": len(states), "skipped": states.count("skip"),
                                 "contract": any(r and r.get("contract") for r in recs)}
        others = [e for e in engines if e != REFERENCE]
        if others and all(row["cells"][e]["state"] == "n/a" for e in others):
            row["why"] = _common_reason([(results["support"].get(n) or {}).get(e) for n in by_model[model]
                                         for e in others])
            reference_only.append(row)
        else:
            passes.append(row)

    # per scenario: most accurate at its dt, cheapest at the target error
    per_scenario = []
    headlines = []
    for model in section_order(results, set(by_model)):
        for n in by_model[model]:
            recs = {e: idx["default"][(n, e)] for e in engines if (n, e) in idx["default"]}
            ok = {e: r for e, r in recs.items() if r.get("status") == "ok"}
            metric = next((main_metric(results, r, n) for r in ok.values()), None)
            acc = None
            if metric:
                vals = {e: num(r.get("metrics", {}).get(metric)) for e, r in ok.items()}
                vals = {e: v for e, v in vals.items() if math.isfinite(v)}
                if vals:
                    best = min(vals.values())
                    tied = sorted(e for e, v in vals.items() if v <= best * (1 + 1e-9) + 1e-300)
                    acc = {"metric": metric, "engines": tied, "value": best,
                           "dt": next(iter(ok.values())).get("dt"), "runner_up": _runner_up(vals, tied)}
            if len(ok) < 2:  # nothing to compare: one engine (the reference) or none ran it
                continue
            cheap = cheapest(n, engines, idx)
            if cheap and cheap.get("headline"):
                headlines.append(cheap["headline"])
            if acc or cheap:
                per_scenario.append({"scenario": n, "model": model, "accurate": acc, "cheapest": cheap})

    # hard cases: survival matrix (the cases only the reference runs: one line)
    hard_rows, hard_reference_only = [], []
    for n in hard_names:
        cells = {}
        for eng in engines:
            hc = idx["hard"].get((n, eng))
            if hc is None:
                cells[eng] = {"state": "n/a", "why": (results["support"].get(n) or {}).get(eng)}
                continue
            s = hc.get("survived")
            lsd = hc.get("largest_stable_dt") or {}
            skipped = all(r.get("status") == "skipped" for r in hc.get("runs", [])) and hc.get("runs")
            cells[eng] = {"state": "skip" if skipped else ("n/a" if s is None else ("pass" if s else "fail")),
                          "largest_stable_dt": lsd, "why": _hard_why(hc)}
        row = {"scenario": n, "title": scen[n]["title"], "survive": scen[n]["hard_case"].get("survive"), "cells": cells}
        others = [e for e in engines if e != REFERENCE]
        if others and all(cells[e]["state"] == "n/a" for e in others):
            row["why"] = _common_reason([(results["support"].get(n) or {}).get(e) for e in others])
            hard_reference_only.append(row)
        else:
            hard_rows.append(row)
    return {"columns": columns(engines), "passes": passes, "reference_only": reference_only,
            "per_scenario": per_scenario, "headlines": headlines, "hard": hard_rows,
            "hard_reference_only": hard_reference_only,
            "findings": findings(results, idx, engines)}


def _runner_up(vals: dict[str, float], tied: list[str]) -> dict[str, Any] | None:
    rest = {e: v for e, v in vals.items() if e not in tied}
    if not rest:
        return None
    e = min(rest, key=rest.get)
    return {"engine": e, "value": rest[e]}


def cheapest(scenario: str, engines: list[str], idx: dict[str, Any]) -> dict[str, Any] | None:
    """The engine cheapest at the scenario's target error, with ratios against every other engine."""
    lads = {e: idx["ladders"][(scenario, e)] for e in engines if (scenario, e) in idx["ladders"]}
    lads = {e: lad for e, lad in lads.items() if lad.get("metric")}
    if not lads:
        return None
    any_lad = next(iter(lads.values()))
    target, unit, metric = any_lad["target"], any_lad["unit"], any_lad["metric"]
    reach = {e: lad.get("cost_at_target") for e, lad in lads.items() if lad.get("cost_at_target")}
    out = {"target": target, "unit": unit, "metric": metric, "costs": reach,
           "not_reached": sorted(e for e in lads if e not in reach), "engine": None, "ratios": []}
    if not reach:
        return out
    best = min(reach, key=lambda e: reach[e]["cost"])
    out["engine"] = best
    for e in sorted(reach, key=lambda e: reach[e]["cost"]):
        if e == best:
            continue
        r = cheaper_ratio(reach[best], reach[e])
        if r is not None:
            out["ratios"].append({"engine": e, "ratio": r[0], "qualifier": r[1]})
    if out["ratios"]:
        top = out["ratios"][0]
        out["headline"] = (f"{scenario}: at {target:g} {unit} of {metric}, {best} is {top['qualifier']}"
                           f"{_times(top['ratio'])} cheaper than {top['engine']}")
        slowest = out["ratios"][-1]
        if slowest is not top:
            out["headline"] += f" and {slowest['qualifier']}{_times(slowest['ratio'])} cheaper than {slowest['engine']}"
    return out


def _times(r: float) -> str:
    return f"{r:.2g}×" if r < 10 else f"{r:.0f}×"


def _hard_why(hc: dict[str, Any]) -> str:
    runs = [r for r in hc.get("runs", []) if not r.get("probe")]
    bad = []
    for r in runs:
        if r.get("status") not in ("ok", None):
            bad.append(str(r.get("reason") or r.get("status")))
            continue
        for c in r.get("criteria", []):
            if not c["passed"]:
                where = f" at v = {r['v']:g} m/s" if "v" in r else ""
                bad.append(f"{c['name']}{where}: {num(c['value']):.3g} > {num(c['limit']):.3g}")
    return "; ".join(bad[:3]) + (" …" if len(bad) > 3 else "")
