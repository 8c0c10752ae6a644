"""Every registered model spec against the rules of :mod:`pbm.model`, and the catalog against the specs.

1. Each spec is fit to register (:func:`pbm.model.problems` finds nothing), every spec module of ``models/``
   is registered and none is broken (a broken one is left out so the rest works: the suite must see it).
2. Each catalog scenario's truth (and its primary metric and hard-case kind, where it names them) is one
   of its model's.
3. On each catalog scenario the reference's result meets its model's output contract, its record is
   ``ok``, and every tolerance of the truth bounds one of the model's metrics (for a hard case run over
   a parameter, at every value).  Time-stepped scenarios are run for a few dozen steps: this is about
   shapes and names, not accuracy (tests/test_truths.py runs the catalog at its defaults).
4. Misses fail loudly: a spec without metrics (or doc, example, time_stepped with a trajectory) is refused by
   the rule checker, with the file and what to add, and left out at registration while the rest keeps
   working; a module that fails to import likewise, with its file and line; a truth without tolerances, a
   tolerance on a metric the model does not compute, and a result missing an output are errors or failed
   records, never passes.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any, ClassVar

import pytest

from comparisons.evaluate import evaluate
from comparisons.run import run_job
from pbm import registry
from pbm import scenario as catalog
from pbm.contract import ContractError, check_result
from pbm.errors import ModelError
from pbm.model import DocExample, Metric, ModelSpec, Shape, Tolerance, Truth, problems
from pbm.protocol import Implementation, Request, Result

SPECS = registry.models()
SCENARIOS = catalog.catalog()
ROOT = Path(__file__).resolve().parents[1]
STEPS = 40  # steps of a time-stepped scenario in these checks


# -- 1. every spec is fit to register -----------------------------------------------------------------

def test_every_spec_module_is_registered_and_none_is_broken():
    """What models/ holds, by rule: each module that defines SPEC (models/common.py and its like define
    none) is a registered model; nothing is left out as broken."""
    import importlib

    declared = set()
    for f in sorted((ROOT / "models").glob("*.py")):
        module = importlib.import_module(f"models.{f.stem}")
        if isinstance(getattr(module, "SPEC", None), ModelSpec):
            declared.add(module.SPEC.name)
    assert declared and declared <= set(SPECS), declared - set(SPECS)
    assert registry.broken_models() == {}


@pytest.mark.parametrize("name", sorted(SPECS))
def test_spec_has_no_problems(name):
    spec = SPECS[name]
    assert problems(spec) == []
    assert spec.name == name
    for m in spec.metrics:
        assert m.unit and m.doc, (name, m.name)
    if spec.primary is not None:
        assert spec.time_stepped and spec.metric(spec.primary[0]) is not None and spec.primary[1] > 0


# -- 2. the catalog names what its models have ----------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_truth_is_one_of_its_models(name):
    sc = SCENARIOS[name]
    assert sc.model in SPECS
    spec = SPECS[sc.model]
    assert sc.truth in spec.truths, (sc.truth, list(spec.truths))
    if sc.primary_metric is not None:
        assert spec.metric(sc.primary_metric) is not None
    if sc.hard_case is not None:
        assert sc.hard_case.get("kind") in spec.hard_cases, (sc.hard_case.get("kind"), list(spec.hard_cases))
        if sc.hard_case.get("over"):
            assert sc.hard_case["over"] in sc.params and sc.hard_case.get("values")


# -- 3. the reference meets the contract; every tolerance bounds a metric --------------------------------

def _runs(sc: catalog.Scenario) -> list[dict[str, Any]]:
    """(dt, overrides, duration) of the checks on ``sc``: its defaults, and each value of an ``over``
    parameter.  A hard case with a ``dt_range`` is run at its smallest step, where the lecture's scheme
    is stable (at its own dt the reference may blow up: that is what the case shows)."""
    hc = sc.hard_case or {}
    dt = float(hc["dt_range"][0]) if "dt_range" in hc else None
    duration = None if sc.time is None else min(sc.time.duration, STEPS * (dt or sc.time.dt))
    overrides: list[dict[str, Any] | None] = [None]
    if hc.get("over"):
        overrides += [{hc["over"]: x} for x in hc.get("values", [])]
    return [{"dt": dt, "overrides": ov, "duration": duration} for ov in overrides]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_reference_meets_the_contract_and_every_tolerance_names_a_metric(name):
    sc = SCENARIOS[name]
    spec = sc.spec
    reference = registry.get("reference")
    assert reference.supports(sc.model, sc.name) is None
    metric_names = [m.name for m in spec.metrics]
    for run in _runs(sc):
        req = sc.request(dt=run["dt"], overrides=run["overrides"], duration=run["duration"])
        check_result(spec, req, reference.run(req))  # raises ContractError naming the first miss
        truth = spec.truth(sc.truth, req)
        assert truth.tolerances, f"{name}: truth {sc.truth} has no tolerance"
        for metric, tol in truth.tolerances.items():
            assert metric in metric_names, (name, metric, metric_names)
            assert math.isfinite(tol.bound) and tol.bound >= 0 and tol.why.strip(), (name, metric)
        rec = run_job({"scenario": name, "engine": "reference", **run})
        assert rec["status"] == "ok", rec.get("reason")
        assert [c["metric"] for c in rec["checks"]] == list(truth.tolerances)
        assert list(rec["metrics"]) == metric_names


# -- 4. misses fail loudly ------------------------------------------------------------------------------

def _truth(req: Request) -> Truth:
    return Truth(values={"x": 1.0}, tolerances={"x_error": Tolerance(1e-12, "exact")})


class Throwaway(ModelSpec):
    """A model that declares everything but metrics."""

    name = "throwaway_without_metrics"
    title = "a throwaway model"
    lecture = "0"
    doc = "### `throwaway_without_metrics` — a throwaway model\n"
    example = DocExample("free_fall")
    values: ClassVar = {"x": Shape((), "m", "the answer")}
    truths: ClassVar = {"exact": _truth}


HERE = "tests/test_model_specs.py: model throwaway_without_metrics: "


def test_a_spec_without_metrics_is_rejected_by_the_rule_checker():
    found = problems(Throwaway())
    assert found == [HERE + "declares no metrics, so nothing could be checked: add metrics = (Metric(...),)"]
    with_metrics = type("WithMetrics", (Throwaway,), {
        "metrics": (Metric("x_error", "m", "|x − x_true|", lambda i: abs(i.values["x"] - i.truth.values["x"])),)})
    assert problems(with_metrics()) == []  # the metric was the only thing missing
    bad_primary = type("BadPrimary", (with_metrics,), {"primary": ("warp_error", 1e-3)})
    assert any("primary metric" in p for p in problems(bad_primary()))


@pytest.mark.parametrize("change, message", [
    ({"doc": ""}, "doc is missing or does not begin with its heading: add doc = \"\"\"### `throwaway_without_metrics`"),
    ({"example": None}, "example is missing: add example = DocExample(\"<one of its scenarios>\", dt, duration)"),
    ({"trajectory": {"t": Shape(("k",), "s", "sample times")}},
     "declares a trajectory or a primary metric but not time_stepped: add time_stepped = True"),
    ({"truth_checks": {"oracle": None}}, "truth_checks names 'oracle', which is not one of its truths (exact)"),
])
def test_each_rule_names_the_file_and_what_to_add(change, message):
    metric = Metric("x_error", "m", "|x − x_true|", lambda i: 0.0)
    spec = type("Fine", (Throwaway,), {"metrics": (metric,), **change})()
    found = problems(spec)
    assert len(found) == 1 and found[0].startswith(HERE + message), found


def with_entries(monkeypatch, *extra: SimpleNamespace) -> None:
    real = registry.entry_points

    def entry_points(group: str):
        found = list(real(group=group))
        return [*found, *extra] if group == registry.MODEL_GROUP else found

    monkeypatch.setattr(registry, "entry_points", entry_points)
    registry.models.cache_clear()


def test_a_broken_spec_is_left_out_and_the_rest_keeps_working(monkeypatch):
    with_entries(monkeypatch, SimpleNamespace(name="throwaway", value="tests:Throwaway", load=lambda: Throwaway))
    try:
        assert set(registry.models()) == set(SPECS)  # the lecture's models all there
        assert registry.broken_models() == {"throwaway_without_metrics": HERE + "declares no metrics, so nothing"
                                            " could be checked: add metrics = (Metric(...),)"}
        with pytest.raises(ModelError, match="model throwaway_without_metrics is broken, so it is left out"):
            registry.model("throwaway_without_metrics")
        assert run_job({"scenario": "free_fall", "engine": "reference", "duration": 0.01})["passed"]
    finally:
        monkeypatch.undo()
        registry.models.cache_clear()
    assert set(registry.models()) == set(SPECS) and registry.broken_models() == {}


def test_a_model_module_that_fails_to_import_is_named_with_its_line(monkeypatch, tmp_path):
    (tmp_path / "broken_model_plugin.py").write_text("SPEC = {}['oops']  # a KeyError at import\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))

    def load():
        import broken_model_plugin  # noqa: F401 - raises

    with_entries(monkeypatch, SimpleNamespace(name="broken_plugin", value="broken_model_plugin:SPEC", load=load))
    try:
        (why,) = registry.broken_models().values()
        assert why.startswith("pbm.models entry broken_plugin (broken_model_plugin:SPEC) cannot be loaded: KeyError:")
        assert why.endswith(f"(at {tmp_path / 'broken_model_plugin.py'}:1)"), why
        assert set(registry.models()) == set(SPECS)
    finally:
        monkeypatch.undo()
        registry.models.cache_clear()


def _free_fall() -> tuple[Request, Result]:
    req = catalog.get("free_fall").request(duration=STEPS * catalog.get("free_fall").time.dt)
    return req, registry.get("reference").run(req)


def test_a_truth_without_tolerances_or_bounding_an_unknown_metric_is_an_error():
    req, result = _free_fall()
    truth = SPECS["particle"].truth("parabola", req)
    with pytest.raises(ModelError, match="gives no tolerance"):
        evaluate("parabola", req, result, Truth(values=truth.values, series=truth.series))
    warped = Truth(values=truth.values, series=truth.series, tolerances={"warp_error": Tolerance(1.0, "none")})
    with pytest.raises(ModelError, match="bounds 'warp_error', which is not one of its metrics"):
        evaluate("parabola", req, result, warped)


class MissingOutput(Implementation):
    """The reference's particle, less one output or its trajectory."""

    name = "missing-output-test"

    def __init__(self, drop: str) -> None:
        super().__init__()
        self.drop = drop

    def version(self) -> str:
        return "test"

    def run_particle(self, request: Request) -> Result:
        res = registry.get("reference").run(request)
        values = {k: v for k, v in res.values.items() if k != self.drop}
        traj = None if self.drop == "trajectory" else res.trajectory
        return self.result(request, values, trajectory=traj, wall_s=res.wall_s, steps=request.steps)


@pytest.mark.parametrize("drop, message", [
    ("final_velocity", "values.final_velocity is missing"),
    ("trajectory", 'has no "trajectory"'),
])
def test_a_result_missing_an_output_is_a_failed_record(drop, message):
    req, _ = _free_fall()
    impl = MissingOutput(drop)
    with pytest.raises(ContractError, match=message):
        check_result(SPECS["particle"], req, impl.run(req))
    rec = run_job({"scenario": "free_fall", "engine": impl, "duration": req.duration})
    assert rec["status"] == "failed" and message in rec["reason"] and "passed" not in rec
