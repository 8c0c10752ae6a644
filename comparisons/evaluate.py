"""Turn one implementation's result into errors against the truth, and check them.

:func:`evaluate` asks the result's model (:class:`pbm.model.ModelSpec`) for everything model-specific —
the truth, the quantities derived from the implementation's own trajectory, the metrics — and returns a
JSON-ready dict with ``values`` (the implementation's plus the derived ones), ``truth``, ``metrics`` (name →
number, NaN where the implementation did not give what a metric needs), ``checks`` (metric, value, bound,
passed, why) and ``passed``.  Each model's metrics, with their units, are listed in its spec
(``pbm list --models``).

Misses fail loudly: a truth without tolerances, a metric the truth leaves unbounded without the metric
saying why (:attr:`pbm.model.Metric.informational`), or a tolerance on a metric its model does not
compute, is a :class:`~pbm.errors.ModelError`, never a silent pass.
"""

from __future__ import annotations

import math
from typing import Any

from pbm import registry
from pbm.errors import ModelError
from pbm.model import Truth, source_of, unchecked
from pbm.protocol import Request, Result, to_jsonable


def compute_truth(truth_name: str, request: Request) -> Truth:
    """The model's truth ``truth_name`` for ``request`` (its general truth where the assumptions fail)."""
    return registry.model(request.model).truth(truth_name, request)


def evaluate(truth_name: str, request: Request, result: Result, truth: Truth | None = None) -> dict[str, Any]:
    """Values, truth, metrics and checks for one result (``truth`` may be passed in when cached)."""
    spec = registry.model(request.model)
    truth = truth or spec.truth(truth_name, request)
    values = {**result.values, **spec.derived_values(request, result)}
    metrics = spec.compute_metrics(request, values, result.trajectory, truth)
    if not truth.tolerances:
        raise ModelError(f"model {spec.name}: truth {truth_name} gives no tolerance, so nothing would be checked")
    checks = []
    for name, tol in truth.tolerances.items():
        if name not in metrics:
            raise ModelError(f"model {spec.name}: truth {truth_name} bounds {name!r}, which is not one of its"
                             f" metrics ({', '.join(metrics)})")
        v = metrics[name]
        checks.append({"metric": name, "value": v, "bound": tol.bound,
                       "passed": bool(math.isfinite(v) and v <= tol.bound), "why": tol.why})
    loose = unchecked(spec, truth)
    if loose:
        raise ModelError(f"{source_of(spec)}: model {spec.name}: truth {truth_name} bounds no {', '.join(loose)},"
                         f" and {'the metric does' if len(loose) == 1 else 'these metrics do'} not say why it is"
                         f" not checked: add a Tolerance for it to the truth, or informational=\"why it is shown,"
                         f" not checked\" to Metric({loose[0]!r}, …)")
    return {
        "values": to_jsonable(values),
        "truth": to_jsonable(truth.values),
        "metrics": to_jsonable(metrics),
        "checks": to_jsonable(checks),
        "passed": all(c["passed"] for c in checks),
        "truth_notes": truth.notes,
    }
