"""Find implementations and models by name.  Both are plugins: any installed distribution can register
an implementation in the ``pbm.implementations`` entry-point group and a model in ``pbm.models``
(pytest-style extension without edits to the core).

An implementation's name may carry a variant after a colon: ``mujoco:rk4`` loads the ``mujoco`` entry
with variant ``rk4``.  An implementation whose ``VARIANTS`` is ``ANY`` takes any text as its variant
(``student:PATH``: a student's submission at PATH).

A ``pbm.models`` entry may point at a :class:`~pbm.model.ModelSpec` instance or subclass, or at a module
or package: every spec found in it (a module's ``SPEC``, and a package's modules' ``SPEC``) is registered.
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache
from importlib.metadata import entry_points
from types import ModuleType
from typing import Any

from .errors import ModelError, UnknownNameError, origin
from .model import ModelSpec, problems, source_of
from .protocol import Implementation

GROUP = "pbm.implementations"
MODEL_GROUP = "pbm.models"
ANY = "any"  # VARIANTS = ANY: the variant is free text (a path)


@cache
def available() -> dict[str, Any]:
    """Registered implementation names → entry points (not yet imported)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def variants(name: str) -> list[str]:
    """Variants an implementation declares in its ``VARIANTS`` attribute (imports it)."""
    cls = available()[name].load()
    declared = getattr(cls, "VARIANTS", [])
    return [] if declared == ANY else list(declared)


def get(name: str) -> Implementation:
    """Instantiate the implementation called ``name`` (``engine``, ``engine:variant``, ``student:PATH``)."""
    base, _, variant = name.partition(":")
    eps = available()
    if base not in eps:
        raise UnknownNameError(f"unknown engine {name!r} (engines: {', '.join(sorted(eps))})")
    cls = eps[base].load()
    allowed = getattr(cls, "VARIANTS", [])
    if allowed == ANY:
        if not variant:
            raise UnknownNameError(f"engine {base!r} needs a variant after a colon, e.g. {base}:PATH")
    elif variant and variant not in allowed:
        opts = ", ".join(f"{base}:{v}" for v in allowed) or "none"
        raise UnknownNameError(f"unknown variant {name!r} (variants: {opts})")
    return cls(variant or None)


# -- models ------------------------------------------------------------------------------------------

def _spec_of(obj: Any) -> ModelSpec:
    return obj() if isinstance(obj, type) and issubclass(obj, ModelSpec) else obj


def _specs_in(obj: Any, label: str, broken: dict[str, str]) -> list[ModelSpec]:
    """The specs of one entry point's object; a module of a package that fails to import, or a spec that
    cannot be made, is put in ``broken`` (label → why, with the file and line) and the rest are kept."""
    if isinstance(obj, ModelSpec) or isinstance(obj, type) and issubclass(obj, ModelSpec):
        try:
            return [_spec_of(obj)]
        except Exception as exc:  # noqa: BLE001 - a plugin's broken spec is reported, not raised
            broken[label] = f"{type(exc).__name__}: {exc} (at {origin(exc)})"
            return []
    if isinstance(obj, ModuleType):
        found = _specs_in(obj.SPEC, label, broken) if hasattr(obj, "SPEC") else []
        for info in pkgutil.iter_modules(getattr(obj, "__path__", [])):
            if info.name.startswith("_"):
                continue
            sub = f"{obj.__name__}.{info.name}"
            try:
                module = importlib.import_module(sub)
            except Exception as exc:  # noqa: BLE001 - one broken model module never takes the others down
                broken[sub] = f"cannot import {sub}: {type(exc).__name__}: {exc} (at {origin(exc)})"
                continue
            if hasattr(module, "SPEC"):
                found += _specs_in(module.SPEC, sub, broken)
        return found
    broken[label] = (f"a {MODEL_GROUP} entry must be a ModelSpec, its class or a module, got"
                     f" {type(obj).__name__}: fix the entry point {label}")
    return []


@cache
def _load_models() -> tuple[dict[str, ModelSpec], dict[str, str]]:
    found: dict[str, ModelSpec] = {}
    broken: dict[str, str] = {}
    for ep in sorted(entry_points(group=MODEL_GROUP), key=lambda e: e.name):
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001 - a plugin that fails to import is reported and left out
            broken[ep.name] = (f"{MODEL_GROUP} entry {ep.name} ({ep.value}) cannot be loaded:"
                               f" {type(exc).__name__}: {exc} (at {origin(exc)})")
            continue
        for spec in _specs_in(obj, ep.name, broken):
            bad = problems(spec)
            label = getattr(spec, "name", None) if isinstance(getattr(spec, "name", None), str) else ep.name
            if bad:
                more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
                broken[label] = bad[0] + more
            elif spec.name in found:
                broken[spec.name] = (f"{source_of(spec)}: two models are called {spec.name!r} (the other in"
                                     f" {source_of(found[spec.name])}): rename one")
                del found[spec.name]
            elif spec.name in broken:
                continue  # its twin was broken already: neither is used
            else:
                found[spec.name] = spec
    ordered = dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))
    return ordered, broken


def models() -> dict[str, ModelSpec]:
    """Every registered model spec that is fit to use, by name, in the slides' order (each spec's
    ``order``, then name).

    A spec that breaks the rules of :mod:`pbm.model`, a module that fails to import, or two specs with one
    name are left out and reported by :func:`broken_models` (and ``pbm list``): the rest keep working.
    """
    return dict(_load_models()[0])


def broken_models() -> dict[str, str]:
    """Models left out of :func:`models`: name (or entry, or module) → why, naming the file and what to do."""
    return dict(_load_models()[1])


models.cache_clear = _load_models.cache_clear  # type: ignore[attr-defined]  # as when models() was cached


def model(name: str) -> ModelSpec:
    """The spec of the model called ``name``."""
    specs, broken = _load_models()
    if name in specs:
        return specs[name]
    if name in broken:
        raise ModelError(f"model {name} is broken, so it is left out: {broken[name]}")
    raise UnknownNameError(f"unknown model {name!r} (models: {', '.join(specs)})")
