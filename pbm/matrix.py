"""Which engine can run which scenario: ``None`` (yes) or the reason it cannot."""

from __future__ import annotations

from collections.abc import Iterable

from . import registry
from .scenario import Scenario


def engine_labels() -> list[str]:
    """Every registered engine and each of its variants, e.g. mujoco, mujoco:rk4, … (a variant that an
    engine names as its ``DEFAULT_VARIANT`` is the plain name and is not listed twice, and its
    ``HIDDEN_VARIANTS`` — other schemes of the same implementation, e.g. the reference's — are not listed;
    an engine whose variant is free text, such as ``student:PATH``, needs one and is not listed)."""
    out = []
    for name in sorted(registry.available()):
        try:
            cls = registry.available()[name].load()
        except Exception:  # an engine that fails to import is listed, and says so in each cell
            out.append(name)
            continue
        if getattr(cls, "VARIANTS", None) == registry.ANY:
            continue
        out.append(name)
        skip = {getattr(cls, "DEFAULT_VARIANT", None), *getattr(cls, "HIDDEN_VARIANTS", ())}
        out.extend(f"{name}:{v}" for v in registry.variants(name) if v not in skip)
    return out


def support_matrix(scenarios: Iterable[Scenario], engines: list[str] | None = None) -> dict[str, dict[str, str | None]]:
    cells: dict[str, dict[str, str | None]] = {}
    impls = {}
    for label in engines or engine_labels():
        try:
            impls[label] = registry.get(label)
        except Exception as exc:  # noqa: BLE001 - report the import failure in every cell
            impls[label] = f"cannot load {label}: {type(exc).__name__}: {exc}"
    for sc in scenarios:
        row = {}
        for label, impl in impls.items():
            row[label] = impl if isinstance(impl, str) else impl.supports(sc.model, sc.name)
        cells[sc.name] = row
    return cells


def family(label: str) -> str:
    """The engine a label belongs to: ``drake:rk3`` → ``drake`` (a label without a variant is its own)."""
    return label.partition(":")[0]


def by_family(labels: Iterable[str]) -> dict[str, list[str]]:
    """Labels grouped by engine, in the order given (an engine's plain label, its default, first there)."""
    out: dict[str, list[str]] = {}
    for label in labels:
        out.setdefault(family(label), []).append(label)
    return out


def variant_name(label: str) -> str:
    """What a label's variant is called: its text after the colon, else the engine's ``DEFAULT_VARIANT``
    (``drake`` → ``discrete``), else ``default``."""
    base, _, variant = label.partition(":")
    if variant:
        return variant
    try:
        return str(getattr(registry.available()[base].load(), "DEFAULT_VARIANT", None) or "default")
    except Exception:  # noqa: BLE001 - an engine that fails to import still has a name
        return "default"
