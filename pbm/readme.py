"""The README's scenario table and scenario × engine matrix, generated from the scenario files and what
each engine's ``supports()`` says.

``python -m pbm.readme --write README.md`` replaces the block between ``<!-- BEGIN scenarios -->`` and
``<!-- END scenarios -->`` (scenario, slides, what it checks: each file's ``lecture`` and ``checks``, hard
cases left to docs/report.md) and the one between ``<!-- BEGIN matrix -->`` and ``<!-- END matrix -->``;
``--check`` exits 1 if either is out of date (tests/test_readme.py runs the same comparison).  Only this
repository's own scenario files and engines are listed, whatever plugins are installed.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from . import registry
from . import scenario as catalog
from .matrix import engine_labels, support_matrix

BLOCK = re.compile(r"<!-- BEGIN (scenarios|matrix) -->\n(.*?)<!-- END \1 -->", re.DOTALL)
OWN = "pbm-harness"  # the distribution whose engines the README lists


def own_scenarios() -> list[catalog.Scenario]:
    """The catalog's scenarios whose files are in this repository's ``scenarios/``."""
    home = catalog.catalog_dir().resolve()
    return [s for s in catalog.catalog().values() if s.path and Path(s.path).resolve().parent == home]


def own_engines() -> list[str]:
    """Every engine label (variants included) of this repository's implementations."""
    eps = registry.available()
    return [label for label in engine_labels()
            if getattr(eps[label.partition(":")[0]].dist, "name", OWN) == OWN]


def scenario_table() -> str:
    rows = [f"| `{s.name}` | {s.lecture} | {s.checks} |" for s in own_scenarios() if s.hard_case is None]
    return "\n".join(["| scenario | slides | what it checks |", "|---|---|---|", *rows]) + "\n"


def matrix_cells() -> tuple[list[str], dict[str, dict[str, str | None]]]:
    engines = own_engines()
    return engines, support_matrix(own_scenarios(), engines)


def matrix_table(engines: list[str], cells: dict[str, dict[str, str | None]]) -> str:
    head = "| scenario | " + " | ".join(f"`{e}`" for e in engines) + " |"
    rows = [f"| `{name}` | " + " | ".join("✓" if row[e] is None else "·" for e in engines) + " |"
            for name, row in sorted(cells.items())]
    return "\n".join([head, "|---|" + "---|" * len(engines), *rows]) + "\n"


def render(text: str, matrix: str | None = None) -> str:
    """``text`` with both blocks regenerated (``matrix``: the matrix block's text, if already made)."""
    made = {"scenarios": scenario_table(), "matrix": matrix if matrix is not None else matrix_table(*matrix_cells())}
    return BLOCK.sub(lambda m: f"<!-- BEGIN {m.group(1)} -->\n{made[m.group(1)]}<!-- END {m.group(1)} -->", text)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] not in ("--write", "--check"):
        print("usage: python -m pbm.readme --write|--check README.md", file=sys.stderr)
        return 2
    path = Path(args[1])
    text = path.read_text(encoding="utf-8")
    new = render(text)
    if args[0] == "--write":
        path.write_text(new, encoding="utf-8")
        return 0
    if new != text:
        print(f"{path} is out of date: run python -m pbm.readme --write {path}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
