"""One bad item never takes the others down, and its error points at the fix.

A scenario file that does not load is left out of the catalog and shown by ``pbm list`` as broken with its
one-line error; ``pbm list`` and ``pbm run`` of every other scenario keep working, and ``pbm run`` of the
broken one gives its error (exit 2).  Each scenario-file error names the file, the line where the field is
written (where it is), the field, and what to do.  (A broken model spec or module: tests/test_model_specs.py.)
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from test_cli import run_cli as cli

from pbm import scenario as catalog
from pbm.errors import ScenarioError

GOOD = (catalog.catalog_dir() / "free_fall.toml").read_text(encoding="utf-8")


@pytest.fixture
def catalog_with_a_broken_file(monkeypatch, tmp_path):
    """A catalog of free_fall, projectile and a broken file (its model misspelt)."""
    for name in ("free_fall", "projectile"):
        shutil.copy(catalog.catalog_dir() / f"{name}.toml", tmp_path)
    (tmp_path / "drop.toml").write_text(GOOD.replace('name = "free_fall"', 'name = "drop"')
                                        .replace('model = "particle"', 'model = "particel"'), encoding="utf-8")
    monkeypatch.setattr(catalog, "catalog_dir", lambda: tmp_path)
    catalog.catalog.cache_clear()
    yield tmp_path
    monkeypatch.undo()
    catalog.catalog.cache_clear()


def test_a_broken_scenario_file_is_left_out_and_shown(capsys, catalog_with_a_broken_file):
    assert set(catalog.catalog()) == {"free_fall", "projectile"}
    (why,) = catalog.broken().values()
    line = next(i for i, t in enumerate(GOOD.splitlines(), 1) if t.startswith("model ="))
    assert why.startswith(f"drop.toml line {line}: model: 'particel' is not a registered model: name one of")
    code, out, _ = cli(capsys, "list", "--json", "--no-matrix")
    assert code == 0
    entries = {e["name"]: e for e in json.loads(out)}
    assert entries["drop"] == {"name": "drop", "status": "broken", "reason": why}
    assert entries["free_fall"]["status"] == "ok"
    code, out, _ = cli(capsys, "list", "--no-matrix")
    assert code == 0 and "broken, left out" in out and "drop" in out
    code, out, err = cli(capsys, "run", "free_fall", "--json")
    assert code == 0 and json.loads(out)["passed"], err
    code, _, err = cli(capsys, "run", "drop")
    assert code == 2 and err.strip() == f"pbm: error: {why}"


def write(tmp_path: Path, text: str, name: str = "bad") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace('name = "free_fall"', f'name = "{name}"'), encoding="utf-8")
    return path


def line_of(text: str, start: str) -> int:
    return next(i for i, t in enumerate(text.splitlines(), 1) if t.strip().startswith(start))


@pytest.mark.parametrize("old, new, field, fix", [
    ('model = "particle"', 'model = "warp_drive"', "model", "name one of"),
    ('truth = "parabola"', 'truth = "bounce"', "truth", "name one of parabola"),
    ("duration = 1.0", "duration = -1.0", "time.duration", "greater than 0"),
    ('lecture = ', 'colour = "red"\nlecture = ', "colour", "remove it or correct its name"),
    ("mass = {", "spin = { value = 1.0 }\nmass = {", "params.spin", "remove it, or name one of"),
    ('x0 = { value = [0.0, 1.0, 0.0], unit = "m"', 'x0 = { value = [0.0, 1.0, 0.0], unit = "km"', "params.x0",
     "write unit = 'm', or leave the unit out"),
])
def test_each_error_names_the_file_the_line_the_field_and_the_fix(tmp_path, old, new, field, fix):
    assert old in GOOD
    text = GOOD.replace(old, new)
    with pytest.raises(ScenarioError) as exc:
        catalog.load_file(write(tmp_path, text))
    msg = str(exc.value)
    written = field.rpartition(".")[2] + " ="  # where the field's key is written
    assert msg.startswith(f"bad.toml line {line_of(text, written)}: {field}"), msg
    assert fix in msg and "(top level)" not in msg and "\n" not in msg, msg


def test_a_missing_field_says_what_to_add(tmp_path):
    text = re.sub(r'^title = .*\n', "", GOOD, flags=re.MULTILINE)
    with pytest.raises(ScenarioError, match=r"^bad\.toml: title is missing: add title = …$"):
        catalog.load_file(write(tmp_path, text))


def test_a_time_table_on_a_static_model_names_the_spec_to_change_too(tmp_path):
    text = (catalog.catalog_dir() / "inertia_box.toml").read_text(encoding="utf-8")
    text = text.replace('name = "inertia_box"', 'name = "bad"') + "\n[time]\nduration = 1.0\ndt = 0.01\n"
    (tmp_path / "bad.toml").write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as exc:
        catalog.load_file(tmp_path / "bad.toml")
    msg = str(exc.value)
    assert msg.startswith(f"bad.toml line {line_of(text, '[time]')}: time: model inertia is not time-stepped"
                          " (models/inertia.py does not set time_stepped = True)"), msg
    assert "remove the table, or, if the model steps in time, add time_stepped = True to models/inertia.py" in msg


def test_a_wrong_name_says_both_ways_out(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD, encoding="utf-8")
    with pytest.raises(ScenarioError, match=r'^bad\.toml line 1: name \'free_fall\' does not match the file name:'
                                            r' write name = "bad", or rename the file free_fall\.toml$'):
        catalog.load_file(path)
