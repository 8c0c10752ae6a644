"""Bounds that bite and truths that are checked, for every model from its spec, on every catalog scenario.

The checks are :mod:`model_checks` (its docstring states each and its constants); tests/test_new_model.py
shows each rejecting a broken spec: a bound loosened 100×, a metric without a bound or a reason, a truth
without an independent check.  Here they run on every scenario of the catalog — the lecture's and any
plugin's — at the scenario's own step (a hard case at the stable end of its dt_range); the plain lecture
scheme (the reference) must pass its truth there too.
"""

from __future__ import annotations

import pytest
from model_checks import scenario_problems, truth_check_problems

from pbm import registry
from pbm import scenario as catalog

SCENARIOS = catalog.catalog()


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_bound_is_stated_reached_and_broken_by_a_perturbed_reference(name):
    problems = scenario_problems(SCENARIOS[name])
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("model", sorted(registry.models()))
def test_every_truth_names_its_independent_check(model):
    problems = truth_check_problems(registry.model(model))
    assert not problems, "\n".join(problems)


def test_no_model_and_no_scenario_file_is_broken():
    """A broken spec or file is left out so the rest keeps working; the suite does not let it go unseen."""
    assert registry.broken_models() == {} and catalog.broken() == {}
