"""The summary's findings: every failed check, crash and failed ladder point, grouped by cause, one sentence
each, with the engines' notes on the runs it concerns (the quirks that change a verdict) folded beside it.

Causes, as far as the records tell them apart:

- **a check failed** — grouped by engine, the quantity measured and the reason of its bound (numbers
  aside): one engine's float32 arithmetic fails the same check on several scenarios, one soft contact fails
  the same impact times on all its variants; an error-controlled variant's verdict is the accuracy it was
  asked for (:mod:`comparisons.accuracy_contract`), so its misses are a cause of their own;
- **a run failed** (crash, timeout, non-finite values, a broken contract) and **ladder points failed** —
  grouped by the reason given, numbers aside;
- **skipped for cost** — runs the time budget left out, so their cells are empty on purpose;
- **the harness failed** on a task.

Each finding is ``{kind, sentence, engines, scenarios, notes}``; ``notes`` are the engines' own notes on the
runs concerned.  The sentence uses the model's words for each quantity (the metric's description and unit
from results.json) and names the metric only in brackets.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import Any

from comparisons.criteria import num
from pbm.matrix import by_family, family

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _shape(text: Any) -> str:
    """A reason with its numbers taken out, so reasons that differ only in numbers group together."""
    return _NUMBER.sub("#", str(text or "")).strip()


def _engines(labels: set[str], engines: list[str]) -> str:
    """Engine labels in few words: an engine all of whose variants in this run are concerned is named once
    ("mujoco and its 3 variants"), the others by label."""
    parts = []
    for fam, labels_of in by_family(engines).items():
        mine = [v for v in labels_of if v in labels]
        if not mine:
            continue
        if len(mine) == len(labels_of) > 1:
            parts.append(f"{fam} and its {len(labels_of) - 1} variant{'s' if len(labels_of) > 2 else ''}")
        else:
            parts.extend(mine)
    parts += sorted(labels - set(engines))
    return ", ".join(parts)


def _list(names: list[str], limit: int = 4) -> str:
    names = sorted(names)
    return ", ".join(names[:limit]) + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _quantity(results: dict[str, Any], scenario: str, metric: str) -> str:
    """The model's words for a metric: its description and unit, with the metric's name in brackets."""
    m = ((results.get("scenarios", {}).get(scenario) or {}).get("metrics") or {}).get(metric) or {}
    doc, unit = m.get("doc"), m.get("unit")
    if not doc:
        return metric
    return f"{doc}{f' ({unit})' if unit and unit != '1' else ''} [{metric}]"


def _check_groups(results: dict[str, Any], idx: dict[str, Any], engines: list[str]) -> list[dict[str, Any]]:
    groups: dict[tuple, dict[str, Any]] = {}
    for (scn, eng), rec in sorted(idx["default"].items()):
        if rec.get("status") != "ok":
            continue
        for c in rec.get("checks") or []:
            if c.get("passed"):
                continue
            key = (family(eng), c["metric"], c.get("contract") or "theory", _shape(c.get("why")))
            g = groups.setdefault(key, {"engines": set(), "scenarios": set(), "worst": None, "notes": {},
                                        "metric": c["metric"], "why": c.get("why"),
                                        "contract": c.get("contract")})
            g["engines"].add(eng)
            g["scenarios"].add(scn)
            ratio = num(c["value"]) / num(c["bound"]) if num(c["bound"]) > 0 else float("inf")
            if g["worst"] is None or ratio > g["worst"][0]:
                g["worst"] = (ratio, num(c["value"]), num(c["bound"]), scn, eng)
            for note in rec.get("notes") or []:
                g["notes"].setdefault(f"{eng}: {note}", None)
    # one sentence per cause: checks failing on the same runs are the same finding
    merged: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for g in groups.values():
        merged[(frozenset(g["engines"]), frozenset(g["scenarios"]), g["contract"])].append(g)
    out = []
    for (engs, scns, contract), gs in merged.items():
        worst = max((g["worst"] for g in gs), key=lambda w: w[0])
        quantities = " and ".join(_quantity(results, worst[3], g["metric"]) for g in gs)
        who = _engines(set(engs), engines)
        if contract == "accuracy":
            sentence = (f"{who} did not reach the accuracy asked for on {_list(list(scns))}: {quantities} up to"
                        f" {worst[1]:.3g} where the requested accuracy allows {worst[2]:.3g} ({_times(worst[0])});"
                        " the dynamics amplify local errors there, or the engine computes another model (its notes)")
        else:
            sentence = (f"{who} on {_list(list(scns))}: {quantities} up to {worst[1]:.3g} against a bound of"
                        f" {worst[2]:.3g} ({_times(worst[0])})")
        details = [f"the bound: {g['why']}" for g in gs] + list(dict.fromkeys(n for g in gs for n in g["notes"]))
        out.append({"kind": "fail", "sentence": sentence, "engines": sorted(engs), "scenarios": sorted(scns),
                    "notes": details, "ratio": worst[0]})
    return sorted(out, key=lambda f: -f["ratio"])


def _times(r: float) -> str:
    return "infinitely over" if r == float("inf") else f"{r:.2g}× over"


def _by_reason(items: list[tuple[str, str, str, list[str]]], kind: str, what: str,
               engines: list[str]) -> list[dict[str, Any]]:
    """Group (scenario, engine, reason, notes) by the reason's shape: one sentence per reason."""
    groups: dict[str, dict[str, Any]] = {}
    for scn, eng, reason, notes in items:
        g = groups.setdefault(_shape(reason), {"reason": reason, "cells": [], "notes": {}})
        g["cells"].append((scn, eng))
        for n in notes:
            g["notes"].setdefault(f"{eng}: {n}", None)
    out = []
    for g in groups.values():
        engs = {e for _s, e in g["cells"]}
        scns = sorted({s for s, _e in g["cells"]})
        out.append({"kind": kind, "engines": sorted(engs), "scenarios": scns, "notes": list(g["notes"]),
                    "sentence": f"{what} on {_list(scns)} with {_engines(engs, engines)}: {g['reason']}"})
    return out


def findings(results: dict[str, Any], idx: dict[str, Any], engines: list[str]) -> list[dict[str, Any]]:
    """Failed checks, failed runs, failed ladder points, cells skipped for cost and harness errors, grouped
    by cause (module docstring), in that order."""
    crashed, skipped, ladder = [], [], []
    for (scn, eng), rec in sorted(idx["default"].items()):
        if rec.get("status") in ("failed", "error"):
            crashed.append((scn, eng, str(rec.get("reason")), rec.get("notes") or []))
        elif rec.get("status") == "skipped":
            skipped.append((scn, eng, str(rec.get("reason")), []))
    for (scn, eng), lad in sorted(idx["ladders"].items()):
        for p in lad.get("points", []):
            if p.get("status") in ("failed", "error"):
                ladder.append((scn, eng, str(p.get("reason")), []))
    for (scn, eng), hc in sorted(idx["hard"].items()):
        for r in hc.get("runs", []):
            if str(r.get("reason") or "").startswith("non-finite"):
                continue  # blowing up is what a hard case tests: its verdict, in the matrix, not a crash
            if r.get("status") in ("failed", "error") and not r.get("probe"):
                crashed.append((scn, eng, str(r.get("reason")), r.get("notes") or []))
            elif r.get("status") == "skipped":
                skipped.append((scn, eng, str(r.get("reason")), []))
    harness = [(e["scenario"], e["engine"], f"harness task failed: {e['reason']}", [])
               for e in results.get("errors", [])]
    return (_check_groups(results, idx, engines) + _by_reason(crashed, "crash", "Runs failed", engines)
            + _by_reason(ladder, "ladder", "Ladder points failed", engines)
            + _by_reason(harness, "crash", "The harness failed", engines)
            + _by_reason(skipped, "skip", "Skipped", engines))
