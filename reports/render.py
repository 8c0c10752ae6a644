"""Turn results.json into the page: the summary, a section per lecture model, the hard-case matrix and
the appendix (jinja2 template ``templates/report.html.j2`` inside :func:`reports.theme.page`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup

from comparisons.criteria import num

from . import plots, summary, theme
from . import quick as quick_mod


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: '—' when missing or NaN, 3–4 significant digits, scientific when tiny/huge."""
    if isinstance(x, bool) or x is None:
        return "—" if x is None else str(x)
    v = num(x)
    if isinstance(x, str) and not math.isfinite(v) and x not in ("nan", "inf", "-inf"):
        return x
    if math.isnan(v):
        return "—" if not isinstance(x, str) else "NaN"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v == 0:
        return "0"
    if abs(v) < 1e-3 or abs(v) >= 1e5:
        return f"{v:.{digits - 1}e}".replace("e-0", "e-").replace("e+0", "e+")
    return f"{v:.{digits}g}"


def sortkey(x: Any) -> str:
    """The data-sort attribute of a number cell (NaN sorts last)."""
    v = num(x)
    return "1e999" if math.isnan(v) else repr(v)


def badge(state: str, text: str | None = None, title: str | None = None) -> Markup:
    cls = {"pass": "pass", "fail": "fail", "crash": "fail", "n/a": "skip", "skip": "skip", "warn": "warn",
           "ok": "pass", "failed": "fail", "error": "fail", "unsupported": "skip", "skipped": "skip"}.get(state, "skip")
    label = text or {"pass": "pass", "fail": "FAIL", "crash": "crashed", "n/a": "n/a"}.get(state, state)
    t = f' title="{jinja2.utils.markupsafe.escape(title)}"' if title else ""
    return Markup(f'<span class="badge {cls}"{t}>{jinja2.utils.markupsafe.escape(label)}</span>')


def dt_text(lsd: dict[str, Any] | None) -> str:
    """The largest stable dt as text: '≥ 0.0333 s', '< 0.001 s', '0.0198 s (fails at 0.0204)'."""
    if not lsd or lsd.get("kind") is None:
        return ""
    kind, dt, br = lsd["kind"], lsd.get("dt"), lsd.get("bracket") or [None, None]
    if kind == "at_least":
        return f"≥ {fmt(dt)} s"
    if kind == "below":
        return f"< {fmt(dt)} s"
    if kind == "bracket":
        return f"{fmt(dt)} s (fails at {fmt(br[1])})"
    return "unknown (a probe could not run)"


def dt_short(lsd: dict[str, Any] | None) -> str:
    """The largest stable dt in a few characters: '≥ 0.0333 s', '< 1e-4 s', '0.0198 s'."""
    if not lsd or lsd.get("kind") in (None, "unknown"):
        return "?"
    prefix = {"at_least": "≥ ", "below": "< "}.get(lsd["kind"], "")
    return f"{prefix}{fmt(lsd.get('dt'), 3)} s"


def verdict_title(cell: dict[str, Any]) -> str | None:
    """The hover text of a summary cell: how the verdict was reached."""
    if cell.get("state") == "n/a":
        return "cannot run this model (its section says why)"
    how = ("judged by the accuracy it was asked for" if cell.get("contract") else
           "judged by its scheme's theoretical error at the scenario's dt")
    return f"{cell.get('passed')} of the {cell.get('ran')} scenarios it ran passed; {how}"


def verdict_label(cell: dict[str, Any]) -> str:
    """A summary cell's badge text: 'pass 2/3' (ran 2 of the model's 3 scenarios, passed them all), 'FAIL 1 of
    2' (1 of the 2 it ran failed), 'crashed 1 of 2', each with ', 1 skipped' where runs were left out for cost;
    'skipped', 'n/a'."""
    state = cell.get("state")
    if state in ("n/a", "skip") or cell.get("of") is None:
        return {"n/a": "n/a", "skip": "skipped"}.get(state, str(state))
    more = f", {cell['skipped']} skipped" if cell.get("skipped") else ""
    if state == "pass":
        return f"pass {cell['ran']}/{cell['of']}{more}"
    word = "FAIL" if state == "fail" else "crashed"
    return f"{word} {cell['ran'] - cell['passed']} of {cell['ran']}{more}"


def variant_tally(cells: dict[str, dict[str, Any]], labels: list[str], kind: str = "pass") -> str:
    """'3 pass · 1 FAIL · 1 n/a': the states of an engine's folded variants, counted ('rk3: pass' for one)."""
    names = ({"pass": "survived", "fail": "failed", "n/a": "n/a", "skip": "skipped"} if kind == "hard" else
             {"pass": "pass", "fail": "FAIL", "crash": "crashed", "n/a": "n/a", "skip": "skipped"})
    states = [cells[v]["state"] for v in labels]
    if len(labels) == 1:  # one variant: its name and its state
        return f"{labels[0].partition(':')[2] or labels[0]}: {names.get(states[0], states[0])}"
    return " · ".join(f"{states.count(k)} {name}" for k, name in names.items() if states.count(k))


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(Path(__file__).parent / "templates")),
                             autoescape=True, trim_blocks=True, lstrip_blocks=True,
                             undefined=jinja2.StrictUndefined)
    env.filters.update(fmt=fmt, sortkey=sortkey, num=num)
    env.globals.update(badge=badge, dt_text=dt_text, dt_short=dt_short, isfinite=lambda x: math.isfinite(num(x)),
                       verdict_title=verdict_title, verdict_label=verdict_label, variant_tally=variant_tally)
    return env


def metric_columns(recs: list[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    for r in recs:
        for k in (r.get("metrics") or {}):
            if k not in cols:
                cols.append(k)
    return cols


def scenario_view(name: str, results: dict[str, Any], idx: dict[str, Any], cmap: dict[str, str]) -> dict[str, Any]:
    """Everything the template shows for one lecture scenario (tables and plots)."""
    sc = results["scenarios"][name]
    engines = results["config"]["engines"]
    support = results["support"].get(name, {})
    rows = []
    recs = []
    for eng in engines:
        rec = idx["default"].get((name, eng))
        if rec is None:
            rows.append({"engine": eng, "state": "n/a", "reason": support.get(eng) or "not run (see errors)",
                         "rec": None})
            continue
        recs.append(rec)
        checks = {c["metric"]: c for c in rec.get("checks") or []}
        rows.append({"engine": eng, "state": summary.record_state(rec), "reason": rec.get("reason"), "rec": rec,
                     "checks": checks})
    view = {"name": name, "sc": sc, "rows": rows, "columns": metric_columns(recs), "plots": [], "ladders": [],
            "accuracy_ladders": [],
            "notes": [(r["engine"], r["rec"]["notes"]) for r in rows if r["rec"] and r["rec"].get("notes")]}
    lads = [idx["ladders"][(name, e)] for e in engines if (name, e) in idx["ladders"]]
    lads_with_points = [lad for lad in lads if lad.get("metric") and lad.get("points")]
    dt_lads = [lad for lad in lads_with_points if lad.get("kind") != "accuracy"]  # accuracy ladders have no dt
    spec = sc.get("plot")  # the scenario's plot, else its model's (reports.build.scenario_entry)
    if spec:
        runs = {r["engine"]: r["rec"]["trajectory"] for r in rows
                if r["rec"] and r["rec"].get("status") == "ok" and r["rec"].get("trajectory")}
        truth = next((r["rec"].get("truth_trajectory") for r in rows
                      if r["rec"] and r["rec"].get("truth_trajectory")), None)
        svg = plots.trajectory_svg(spec, runs, truth, cmap)
        if svg:
            dt = next((r["rec"]["dt"] for r in rows if r["rec"]), None)
            what = "the path in the x–y plane" if spec.get("path") else f"{spec['label']} against time"
            view["plots"].append({"svg": Markup(svg), "kind": "trajectory",
                                  "caption": f"Trajectory at the scenario's dt = {fmt(dt)} s: {what}, each engine "
                                             "against the truth (dashed); below, |engine − truth| against time"
                                             " (log scale)."})
    if lads_with_points:
        metric, unit, target = lads_with_points[0]["metric"], lads_with_points[0]["unit"], lads_with_points[0]["target"]
        svg = plots.convergence_svg(dt_lads, cmap, metric, unit) if dt_lads else None
        if svg:
            view["plots"].append({"svg": Markup(svg), "kind": "convergence",
                                  "caption": f"Convergence: {metric} against dt, log-log. The thick dashed segment is "
                                             "the least-squares fit C·dtᵖ over its range of validity (above the floor);"
                                             " ✕ on the top edge marks a failed run at that dt."})
        svg = plots.work_precision_svg(lads_with_points, cmap, metric, unit, target)
        if svg:
            view["plots"].append({"svg": Markup(svg), "kind": "work-precision",
                                  "caption": "Work-precision: the same error against cost (wall seconds of stepping per "
                                             "simulated second, minimum of repeated runs). Lower left is better; "
                                             f"dotted: the {fmt(target)} {unit} target of the cost comparison."
                                             + (" Squares on dashed lines: error-controlled variants, one point per"
                                                " target accuracy, at their achieved error and cost."
                                                if len(dt_lads) < len(lads_with_points) else "")})
    for lad in lads_with_points:
        pts = lad["points"]
        if lad.get("kind") == "accuracy":
            view["accuracy_ladders"].append({
                "engine": lad["engine"], "fit": lad.get("accuracy_fit") or {}, "cost": lad.get("cost_at_target"),
                "dt": lad.get("dt"), "ok": sum(p["status"] == "ok" for p in pts), "points": pts,
                "failed": [p for p in pts if p["status"] in ("failed", "error")],
                "skipped": [p for p in pts if p["status"] == "skipped"], "target": lad["target"], "unit": lad["unit"]})
            continue
        view["ladders"].append({
            "engine": lad["engine"], "fit": lad.get("fit") or {}, "cost": lad.get("cost_at_target"),
            "ok": sum(p["status"] == "ok" for p in pts),
            "failed": [p for p in pts if p["status"] in ("failed", "error")],
            "skipped": [p for p in pts if p["status"] == "skipped"], "points": pts,
            "target": lad["target"], "unit": lad["unit"], "metric": lad["metric"]})
    return view


def hard_view(results: dict[str, Any], idx: dict[str, Any], summ: dict[str, Any], cmap: dict[str, str]) -> dict:
    engines = results["config"]["engines"]
    cases = []
    bars = []
    for row in summ["hard"]:
        name = row["scenario"]
        sc = results["scenarios"][name]
        per_engine = []
        for eng in engines:
            hc = idx["hard"].get((name, eng))
            if hc is None:
                continue
            nominal = [r for r in hc.get("runs", []) if not r.get("probe")]
            probes = [r for r in hc.get("runs", []) if r.get("probe")]
            lsd = hc.get("largest_stable_dt")
            if lsd and lsd.get("dt"):
                bars.append((name, eng, lsd["dt"], lsd["kind"]))
            per_engine.append({"engine": eng, "hc": hc, "nominal": nominal, "probes": probes, "lsd": lsd})
        extras = (results.get("hard_extras") or {}).get(name, [])  # computed beside the engines at build time
        cases.append({"name": name, "sc": sc, "row": row, "engines": per_engine, "extras": extras})
    svg = plots.stable_dt_svg(bars, cmap)
    return {"cases": cases, "stable_dt_svg": Markup(svg) if svg else None}


def appendix_view(results: dict[str, Any], idx: dict[str, Any]) -> dict[str, Any]:
    """Every engine's version, the settings it changed (with why) and its notes."""
    engines = {}
    for rec in list(idx["default"].values()) + [r for hc in results.get("hard_cases", []) for r in hc.get("runs", [])]:
        eng = rec.get("engine") or "?"
        e = engines.setdefault(eng, {"versions": set(), "config": {}, "notes": set()})
        if rec.get("engine_version"):
            e["versions"].add(rec["engine_version"])
        for k, s in (rec.get("config") or {}).items():
            e["config"].setdefault(k, s)
        e["notes"].update(rec.get("notes") or [])
    for hc in results.get("hard_cases", []):
        for r in hc.get("runs", []):
            engines.setdefault(hc["engine"], {"versions": set(), "config": {}, "notes": set()})
            if r.get("engine_version"):
                engines[hc["engine"]]["versions"].add(r["engine_version"])
    return {"engines": {k: {"versions": sorted(v["versions"]), "config": v["config"], "notes": sorted(v["notes"])}
                        for k, v in sorted(engines.items())}}


def render_page(results: dict[str, Any]) -> str:
    """The complete, self-contained HTML page for ``results``."""
    idx = summary.index(results)
    summ = summary.summarize(results)
    engines = results["config"]["engines"]
    cmap = plots.colors(engines)
    scen = results["scenarios"]
    sections = []
    titles = summary.model_titles(results)
    for model in summary.section_order(results, {s["model"] for s in scen.values() if not s.get("hard_case")}):
        names = [n for n, s in scen.items() if s["model"] == model and not s.get("hard_case")]
        sections.append({"model": model, "title": titles.get(model, model),
                         "scenarios": [scenario_view(n, results, idx, cmap) for n in names]})
    quick = results.get("quick_subset")
    body = _env().get_template("report.html.j2").render(
        r=results, s=summ, sections=sections, hard=hard_view(results, idx, summ, cmap),
        appendix=appendix_view(results, idx), engines=engines, cmap=cmap,
        quick_sentences=quick_mod.sentences(quick) if quick else [])
    return theme.page("pbm-harness report", body)
