"""The truths' predicted cost (ModelSpec.truth_cost, what the run-size guard refuses on) against their measured
time, on cases whose cost spans three decades: the prediction should be within a factor of a few, and above
rather than below.  Prints figures; asserts nothing."""

from __future__ import annotations

import time

from comparisons import theory
from comparisons.evaluate import compute_truth
from models import rigid_body_2d_truths, rigid_body_3d_truths
from pbm import scenario as catalog

CASES = [
    ("hovercraft_turn", {}, None),
    ("hovercraft_turn", {"inertia": 0.1, "kd": 0.0}, None),
    ("hovercraft_turn", {"inertia": 0.01, "kd": 0.0}, None),
    ("hovercraft_turn", {"inertia": 0.01, "kd": 100.0}, 3.0),
    ("constant_torque_spin", {"inertia": 1e-3, "kd": 100.0}, 1.0),
    ("torque_free_stable", {}, None),
    ("torque_free_stable", {"omega0": [40.0, 1.0, 1.0]}, None),
    ("torque_free_tumbling", {"omega0": [1e-8, 4.0, 1e-8]}, None),
    ("torque_free_stable", {"size": [0.4, 0.4, 0.9], "omega0": [40.0, 10.0, 10.0]}, None),
]
QUICK = CASES[:1] + CASES[3:6]


def _clear() -> None:
    """Forget every kept solution, so each case is timed from nothing."""
    for cache in (theory._DENSE, rigid_body_2d_truths._ODE_CACHE, rigid_body_2d_truths._E2_CACHE, rigid_body_3d_truths._ALONG):
        cache.clear()


def bench(quick: bool = False) -> None:
    print(f"{'scenario':24} {'overrides':52} {'predicted s':>11} {'measured s':>10} {'ratio':>6}")
    for name, ov, duration in QUICK if quick else CASES:
        sc = catalog.get(name)
        req = sc.request(overrides=ov, duration=duration)
        predicted, _why = sc.spec.truth_cost(sc.truth, req)
        _clear()
        t0 = time.perf_counter()
        compute_truth(sc.truth, req)
        measured = time.perf_counter() - t0
        print(f"{name:24} {str(ov)[:52]:52} {predicted:11.3g} {measured:10.3g} {predicted / measured:6.2f}")


if __name__ == "__main__":
    bench()
