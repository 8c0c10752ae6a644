"""The output contract's fast path (numpy) says exactly what its exact walk says, on any JSON-like value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbm import contract
from pbm.contract import ContractError, check_output
from pbm.model import Shape

LEAVES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.booleans(),
                   st.just("1.0"), st.none())
NUMBERS = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _verdict(value, shape, sizes):
    try:
        check_output("values.x", value, shape, sizes)
    except ContractError as exc:
        return str(exc)
    return None


def _both(value, shape, sizes, monkeypatch):
    fast = _verdict(value, shape, sizes)
    with monkeypatch.context() as m:
        m.setattr(contract, "_numeric_array", lambda x: None)  # the exact walk alone
        exact = _verdict(value, shape, sizes)
    return fast, exact


SHAPES = [Shape((), "m", "a number"), Shape((3,), "m", "a vector"), Shape(("k", 3), "m", "rows"),
          Shape(("<=n",), "m", "at most n")]


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_the_fast_path_agrees_with_the_walk(data):
    monkeypatch = pytest.MonkeyPatch()
    rows = data.draw(st.integers(0, 4))
    value = data.draw(st.one_of(
        LEAVES,
        st.lists(LEAVES, max_size=4),
        st.lists(st.lists(LEAVES, min_size=3, max_size=3), min_size=rows, max_size=rows),
        st.lists(st.lists(NUMBERS, min_size=0, max_size=4), max_size=4),  # ragged
        st.lists(st.lists(NUMBERS, min_size=3, max_size=3), min_size=rows, max_size=rows)))
    shape = data.draw(st.sampled_from(SHAPES))
    fast, exact = _both(value, shape, {"k": rows, "n": 3}, monkeypatch)
    assert fast == exact


def test_arrays_bools_and_non_finite_numbers(monkeypatch):
    rows = Shape(("k", 3), "m", "rows")
    good = np.zeros((5, 3))
    assert _both(good, rows, {"k": 5}, monkeypatch) == (None, None)
    bad = good.copy()
    bad[3, 1] = math.nan
    fast, exact = _both(bad, rows, {"k": 5}, monkeypatch)
    assert fast == exact == "values.x[3][1] is not a finite number (NaN or inf)"
    fast, exact = _both([[0.0, True, 0.0]] * 5, rows, {"k": 5}, monkeypatch)
    assert fast == exact and fast.startswith("values.x must be a 5 × 3 list of lists of numbers")
    assert _both(np.array([True, False, True]), Shape((3,), "m", "v"), {}, monkeypatch)[0] is not None
