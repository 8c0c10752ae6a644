"""Find implementations by name.  Engines are plugins: any installed distribution can register one
in the ``pbm.implementations`` entry-point group (pytest-style extension without edits to the core).

A name may carry a variant after a colon: ``mujoco:rk4`` loads the ``mujoco`` entry with variant
``rk4``.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from .errors import UnknownNameError
from .protocol import Implementation

GROUP = "pbm.implementations"


@cache
def available() -> dict[str, object]:
    """Registered implementation names → entry points (not yet imported)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def variants(name: str) -> list[str]:
    """Variants an implementation declares in its ``VARIANTS`` attribute (imports it)."""
    cls = available()[name].load()
    return list(getattr(cls, "VARIANTS", []))


def get(name: str) -> Implementation:
    """Instantiate the implementation called ``name`` (``engine``, ``engine:variant``, or
    ``student:PATH`` for a student's submission run through the grader's JSON protocol)."""
    if name.startswith("student:"):
        from grading.submission import SubmissionEngine

        return SubmissionEngine(name.removeprefix("student:"))
    base, _, variant = name.partition(":")
    eps = available()
    if base not in eps:
        raise UnknownNameError(f"unknown engine {name!r} (engines: {', '.join(sorted(eps))})")
    cls = eps[base].load()
    allowed = getattr(cls, "VARIANTS", [])
    if variant and variant not in allowed:
        opts = ", ".join(f"{base}:{v}" for v in allowed) or "none"
        raise UnknownNameError(f"unknown variant {name!r} (variants: {opts})")
    return cls(variant or None)
