"""The pbm command line: answers for every scenario, JSON as documented, one-line errors with exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pbm import scenario as catalog
from pbm.cli import main

REQUIRED_KEYS = {"scenario", "engine", "engine_version", "dt", "params", "values", "truth", "metrics", "timing"}


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", sorted(n for n, s in catalog.catalog().items() if s.hard_case is None))
def test_run_json_is_one_object_with_the_documented_keys(capsys, name):
    code, out, err = run_cli(capsys, "run", name, "--json")
    assert code == 0, err
    rec = json.loads(out)  # exactly one JSON object on stdout
    assert REQUIRED_KEYS <= rec.keys()
    assert {"wall_s", "steps"} <= rec["timing"].keys()
    assert set(rec["truth"]) <= set(rec["values"]) | {"kinetic_energy_drift", "angular_momentum_drift", "flip_times",
                                                      "lecture_impact_times"}


def test_run_table_and_set(capsys):
    code, out, _ = run_cli(capsys, "run", "time_dilation", "--set", "v=1.0")
    assert code == 0 and "dilation_excess" in out
    code, out, _ = run_cli(capsys, "run", "time_dilation", "--set", "v=1.0", "--json")
    rec = json.loads(out)
    assert rec["params"]["v"] == 1.0
    assert rec["values"]["dilation_excess"] == pytest.approx(1.0 / 299792458**2 / 2, rel=1e-12)


def test_run_with_dt_changes_the_error_as_theory_says(capsys):
    code, out, _ = run_cli(capsys, "run", "free_fall", "--dt", "0.01", "--json")
    rec = json.loads(out)
    assert rec["dt"] == 0.01 and rec["steps"] == 100
    assert rec["metrics"]["position_error_final"] == pytest.approx(0.5 * 9.8 * 1.0 * 0.01, rel=1e-9)


def test_list_shows_every_scenario(capsys):
    code, out, _ = run_cli(capsys, "list", "--json", "--no-matrix")
    names = {s["name"] for s in json.loads(out)}
    assert names == set(catalog.catalog())


def test_list_fits_100_columns_and_names_every_engine_and_variant(capsys):
    """Piped (no terminal), `pbm list` prints at 100 columns; every engine's name is whole in the matrix
    header (rich would cut a column it cannot fit to "dra…"), and its caption names every variant in the
    order of the marks, each cell holding one mark per variant."""
    from pbm.matrix import by_family, engine_labels, variant_name

    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    lines = out.splitlines()
    assert max(len(line) for line in lines) <= 100
    groups = by_family(engine_labels())
    header = next(line for line in lines if "scenario" in line and "reference" in line)
    assert [w for w in header.replace("┃", " ").split() if w != "scenario"] == list(groups)  # none cut
    caption = " ".join(out[out.index("one mark per variant"):].split())
    for fam, labels in groups.items():
        if len(labels) > 1:
            assert f"{fam}: {' · '.join(variant_name(v) for v in labels)}" in caption
    row = next(line for line in lines[lines.index(header):] if line.startswith("│ free_fall "))
    assert [len(c.strip()) for c in row.strip("│").split("│")[1:]] == [len(v) for v in groups.values()]


@pytest.mark.parametrize("args, message", [
    (["run", "no_such_scenario"], "unknown scenario 'no_such_scenario'"),
    (["run", "free_fall", "--engine", "warp"], "unknown engine 'warp'"),
    (["run", "free_fall", "--dt", "0"], "dt must be a positive finite number"),
    (["run", "free_fall", "--dt", "-1e-3"], "dt must be a positive finite number"),
    (["run", "free_fall", "--dt", "nan"], "dt must be a positive finite number"),
    (["run", "free_fall", "--set", "mass=-1"], "free_fall.mass must be > 0"),
    (["run", "free_fall", "--set", "nonsense"], "--set takes KEY=VALUE"),
    (["run", "free_fall", "--set", "colour=red"], "has no parameter 'colour'"),
    (["run", "time_dilation", "--set", "v=299792458"], "time_dilation.v must be < 299792458"),
    (["run", "time_dilation", "--set", "v=4e8"], "time_dilation.v must be < 299792458"),
    (["run", "inertia_box", "--dt", "0.1"], "not time-stepped"),
    (["run", "free_fall", "--bogus-flag"], "No such option"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    code, out, err = run_cli(capsys, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pbm: error:") and message in lines[0], err
    assert "Traceback" not in err


def test_malformed_scenario_file_from_the_command_line(capsys, tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text('name = "broken"\ntitle = 3\n')
    code, _, err = run_cli(capsys, "run", str(bad))
    assert code == 2 and "broken.toml" in err and "title" in err and len(err.strip().splitlines()) == 1


def test_the_installed_command_exits_2_without_a_traceback():
    proc = subprocess.run([sys.executable, "-m", "pbm.cli", "run", "free_fall", "--dt", "0"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "pbm: error: dt must be a positive finite number of s, got '0'"
