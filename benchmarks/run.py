"""``pbm bench``: run every benchmark module in this package.

Each module defines ``bench(quick: bool) -> None`` and prints its own figures (ratios against a
baseline measured in the same run).  Benchmarks never assert on time; the test suite never times.
"""

from __future__ import annotations

import importlib
import pkgutil

import benchmarks


def main(quick: bool = False, only: list[str] | None = None) -> None:
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda m: m.name):
        if info.name == "run" or (only and info.name not in only):
            continue
        module = importlib.import_module(f"benchmarks.{info.name}")
        if hasattr(module, "bench"):
            print(f"\n## {info.name}\n")
            module.bench(quick)
