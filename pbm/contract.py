"""The output contract every implementation's result must meet: each output its model declares is
present, has its shape, and holds finite numbers.

The same check holds the reference, the engines and students' submissions to the model's spec
(:attr:`pbm.model.ModelSpec.values` and :attr:`~pbm.model.ModelSpec.trajectory`); a result that breaks
it is a failed run whose reason names the key, never a pass.
"""

from __future__ import annotations

import math
from itertools import chain
from typing import Any

import numpy as np

from .model import ModelSpec, Shape
from .protocol import Request, Result


class ContractError(Exception):
    """A result that breaks its model's contract; the message names the offending key."""


def _shape_of(x: Any) -> tuple[int, ...] | None:
    """The rectangular shape of nested lists of numbers, or None if ragged / not numeric."""
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, float, np.floating, np.integer)):
        return ()
    if isinstance(x, (list, tuple)):
        inner = [_shape_of(v) for v in x]
        if not inner:
            return (0,)
        if any(s is None for s in inner) or len(set(inner)) != 1:
            return None
        return (len(x), *inner[0])
    return None


def _first_nonfinite(x: Any, path: str) -> str | None:
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, (float, np.floating)) and not math.isfinite(x):
        return path
    if isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            bad = _first_nonfinite(v, f"{path}[{i}]")
            if bad:
                return bad
    return None


def _numeric_array(x: Any) -> np.ndarray | None:
    """``x`` as an array when it is a rectangular nest of numbers (no bools), else None.

    The fast path of the check (numpy in C rather than a walk in Python: a trajectory holds thousands of
    numbers and every result is checked); None sends the caller to the exact walk, which also words the
    error.  ``np.asarray`` would read ``true`` in a list of numbers as 1, so the leaves' types are looked at.
    """
    if isinstance(x, np.ndarray):
        return x if x.dtype.kind in "fiu" else None
    if not isinstance(x, (list, tuple)):
        return None
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError, OverflowError):
        return None
    if arr.dtype.kind not in "fiu":
        return None
    flat: Any = x
    for _ in range(arr.ndim - 1):
        flat = chain.from_iterable(flat)
    return None if bool in set(map(type, flat)) else arr


def _size(d: int | str, sizes: dict[str, int]) -> tuple[int | str, bool]:
    """(concrete size, at_most) of one declared dimension."""
    if isinstance(d, int):
        return d, False
    at_most = d.startswith("<=")
    key = d.removeprefix("<=")
    return sizes.get(key, key), at_most


def describe(shape: Shape, sizes: dict[str, int]) -> str:
    """'a number', 'a list of 3 numbers', 'a 4 × 3 list of lists of numbers', …"""
    if not shape.dims:
        return "a number"
    concrete = [_size(d, sizes) for d in shape.dims]
    if concrete[0][1]:
        return f"a list of at most {concrete[0][0]} numbers"
    if len(concrete) == 1:
        return f"a list of {concrete[0][0]} numbers"
    return f"a {' × '.join(str(c) for c, _ in concrete)} list of lists of numbers"


def check_output(name: str, value: Any, shape: Shape, sizes: dict[str, int]) -> None:
    """Raise ContractError unless ``value`` has ``shape`` and holds finite numbers."""
    arr = _numeric_array(value)
    got = arr.shape if arr is not None else _shape_of(value)
    want = [_size(d, sizes) for d in shape.dims]
    ok = got is not None and len(got) == len(want) and all(
        (g <= w if at_most else g == w) for g, (w, at_most) in zip(got, want))
    if not ok:
        kind = type(value).__name__ if got is None else (f"shape {list(got)}" if got else "a number")
        if isinstance(value, (list, tuple, np.ndarray)) and got is not None and got:
            kind = f"{got[0]} items" if len(got) == 1 else f"shape {' × '.join(map(str, got))}"
        raise ContractError(f"{name} must be {describe(shape, sizes)} ({shape.unit}), got {kind}")
    if arr is not None:
        finite = np.isfinite(arr)
        bad = None if finite.all() else name + "".join(f"[{i}]" for i in np.argwhere(~finite)[0])
    else:
        bad = _first_nonfinite(value, name)
    if bad:
        shown = value if not isinstance(value, (list, tuple, np.ndarray)) else "NaN or inf"
        raise ContractError(f"{bad} is not a finite number ({shown})")


def check_values(spec: ModelSpec, request: Request, values: dict[str, Any],
                 trajectory: dict[str, Any] | None, subject: str = "the result") -> None:
    """Every declared output present with its shape and finite (ContractError names the first miss)."""
    sizes = spec.sizes(request)
    for key, shape in spec.values.items():
        if key not in values:
            raise ContractError(f"values.{key} is missing ({shape.doc}, {shape.unit})")
        check_output(f"values.{key}", values[key], shape, sizes)
    if spec.trajectory:
        if not isinstance(trajectory, dict):
            raise ContractError(f'{subject} has no "trajectory" object (the states at request.sample_steps)')
        for key, shape in spec.trajectory.items():
            if key not in trajectory:
                raise ContractError(f"trajectory.{key} is missing ({shape.doc}, {shape.unit})")
            check_output(f"trajectory.{key}", trajectory[key], shape, sizes)


def check_result(spec: ModelSpec, request: Request, result: Result) -> None:
    """:func:`check_values` on a :class:`~pbm.protocol.Result`."""
    check_values(spec, request, result.values, result.trajectory)
