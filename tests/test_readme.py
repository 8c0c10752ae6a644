"""The README's generated blocks are up to date: the scenario table from the scenario files, the scenario ×
engine matrix from what each engine's supports() says (pbm/readme.py).  A new scenario needs
``python -m pbm.readme --write README.md``, as a new model needs the protocol document regenerated."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbm import readme

README = Path(__file__).resolve().parents[1] / "README.md"
FIX = "run: python -m pbm.readme --write README.md"


def block(name: str) -> str:
    found = dict(readme.BLOCK.findall(README.read_text(encoding="utf-8")))
    assert name in found, f"README.md has no <!-- BEGIN {name} --> … <!-- END {name} --> block"
    return found[name]


def test_the_scenario_table_is_the_scenario_files():
    assert block("scenarios") == readme.scenario_table(), FIX


def test_the_engine_matrix_is_what_the_engines_say():
    engines, cells = readme.matrix_cells()
    missing = sorted({why for row in cells.values() for why in row.values()
                      if why and ("not installed" in why or why.startswith("cannot load"))})
    if missing:
        pytest.skip(f"an optional engine is missing here, so its cells differ from the README's: {missing[0]}")
    assert block("matrix") == readme.matrix_table(engines, cells), FIX


def test_a_stale_block_is_found_and_rewritten(tmp_path):
    """The check bites: a README whose table lacks a scenario is out of date, and --write restores it."""
    stale = tmp_path / "README.md"
    text = README.read_text(encoding="utf-8")
    first = next(line for line in block("scenarios").splitlines() if line.startswith("| `"))
    stale.write_text(text.replace(first + "\n", ""), encoding="utf-8")
    assert readme.main(["--check", str(stale)]) == 1
    assert readme.main(["--write", str(stale)]) == 0
    assert readme.BLOCK.findall(stale.read_text(encoding="utf-8"))[0][1] == readme.scenario_table()
