"""A new model, added as docs/architecture.md says, gets the whole harness — and what that takes is counted.

The template in ``tests/fixtures/model_template`` (a damped oscillator answered by the reference alone) is
copied into a temporary plugin under a fresh name: ``__model__`` is replaced by it in every file's name and
text.  A dist-info folder beside it registers the spec in ``pbm.models`` and the reference function's
module in ``pbm.reference`` — the plugin's packaging, which a model inside this repository gets from
``pyproject.toml`` as it stands.  Then, with the plugin on ``PYTHONPATH`` in a subprocess, found through
``importlib.metadata`` as an installed plugin:

1. ``pbm list``, ``pbm run`` and ``pbm report --quick`` (restricted to the model) answer for it (run by the
   command line's entry point, ``pbm.cli.main``, in one interpreter);
2. the suite's model-generic tests — every test of ``tests/`` parametrized by model or scenario, selected by
   the model's name — pass on it: a hand-kept list of models, scenarios or engines anywhere in them fails
   there, and the failure names the test and its file (shown on such a test, run with them);
3. the files a new reference-only model needs are counted from what the template had to write, each shown
   necessary (without it a named check fails): 4, its spec, its reference function, its scenario and its
   test;
4. the generic checks of tests/model_checks.py reject a spec built broken from the template: a bound
   loosened 100×, a metric with neither a bound nor a reason, a truth without an independent check.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import model_checks
import pytest

from pbm import registry
from pbm import scenario as catalog
from pbm.errors import ModelError

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = Path(__file__).parent / "fixtures" / "model_template"
TOKEN = "__model__"


@dataclasses.dataclass(frozen=True)
class Plugin:
    name: str
    root: Path
    written: tuple[Path, ...]  # the model's own files, from the template
    packaging: tuple[Path, ...]  # the dist-info that makes the folder a plugin

    @property
    def scenario(self) -> str:
        return f"{self.name}_case"

    def env(self) -> dict[str, str]:
        path = os.pathsep.join([str(self.root), *filter(None, [os.environ.get("PYTHONPATH")])])
        return {**os.environ, "PYTHONPATH": path}


def make_plugin(root: Path, name: str, leave_out: str | None = None) -> Plugin:
    """The template under ``name`` in ``root`` (less the file whose template path is ``leave_out``)."""
    written = []
    for src in sorted(p for p in TEMPLATE.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        rel = src.relative_to(TEMPLATE).as_posix()
        if rel == leave_out:
            continue
        dst = root / rel.replace(TOKEN, name)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text(src.read_text(encoding="utf-8").replace(TOKEN, name), encoding="utf-8")
        written.append(dst)
    info = root / f"pbm_{name}-0.0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: pbm-{name}\nVersion: 0.0.0\n", encoding="utf-8")
    (info / "entry_points.txt").write_text(f"[pbm.models]\n{name} = {name}:SPEC\n\n"
                                           f"[pbm.reference]\n{name} = {name}_reference\n", encoding="utf-8")
    return Plugin(name, root, tuple(written), (info / "METADATA", info / "entry_points.txt"))


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> Plugin:
    return make_plugin(tmp_path_factory.mktemp("plugin"), f"throwaway_{os.getpid()}")


def run(plugin: Plugin, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=plugin.env(), cwd=ROOT,
                          timeout=timeout)


# -- 1. the commands ------------------------------------------------------------------------------------------

#: runs ``pbm`` commands in one interpreter, as the console script does (pbm.cli.main), each one's exit
#: status and output kept: one start-up for all of them
COMMANDS = """
import contextlib, io, json, sys
from pbm.cli import main
done = []
for args in json.loads(sys.argv[1]):
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(args)
        except SystemExit as exc:
            code = int(exc.code or 0)
    done.append({"code": code, "stdout": out.getvalue(), "stderr": err.getvalue()})
print(json.dumps(done))
"""


def pbm(plugin: Plugin, *commands: list[str]) -> list[dict]:
    proc = run(plugin, "-c", COMMANDS, json.dumps(list(commands)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[-1])


def test_pbm_list_run_and_the_quick_report_answer_for_it(plugin, tmp_path):
    assert plugin.name not in registry.models()  # this process has no plugin on its path
    out = tmp_path / "report"
    listed, done, made = pbm(plugin, ["list", "--json"], ["run", plugin.scenario, "--json"],
                             ["report", "--quick", "--scenarios", plugin.scenario, "--engines", "reference",
                              "--out", str(out), "--executor", "serial"])
    assert listed["code"] == 0, listed["stderr"]
    entries = json.loads(listed["stdout"])
    assert [e for e in entries if e["status"] == "broken"] == []
    (mine,) = [e for e in entries if e["name"] == plugin.scenario]
    assert mine["model"] == plugin.name and mine["engines"]["reference"] is None
    refused = {e: why for e, why in mine["engines"].items() if e != "reference"}
    assert refused and all(why and f"the {plugin.name} model" in why for why in refused.values()), refused

    assert done["code"] == 0, done["stderr"]
    rec = json.loads(done["stdout"])
    assert rec["status"] == "ok" and rec["passed"] and [c["metric"] for c in rec["checks"]] == ["x_error_max",
                                                                                                  "v_error_max"]
    # semi-implicit Euler's error is its leading term to O(dt): 1/1.25 of the bound's leading part, less the
    # share of the bound's O(dt²) term (4 % on x and 11 % on v here) — 0.71 and 0.76
    assert all(0.65 < c["value"] / c["bound"] < 0.8 for c in rec["checks"]), rec["checks"]
    assert "x_error_final" in rec["metrics"]  # informational: shown, not checked

    assert made["code"] == 0, made["stderr"][-2000:]
    html = (out / "index.html").read_text(encoding="utf-8")
    assert "A damped harmonic oscillator (the model template)" in html and f'id="sc-{plugin.scenario}"' in html
    (ladder,) = json.loads((out / "results.json").read_text(encoding="utf-8"))["ladders"]
    assert ladder["metric"] == "x_error_max" and ladder["fit"]["order"] == pytest.approx(1.0, abs=0.05)


# -- 2. the suite's model-generic tests ------------------------------------------------------------------------

def generic_run(plugin: Plugin, tmp_path: Path, *paths: Path) -> dict[str, dict[str, list[str]]]:
    """Run the tests in ``paths`` whose ids name the plugin's model (or scenario) with the plugin installed:
    test file → {"passed", "skipped", "failed"} → test names (a collection error is a failure of its file)."""
    xml = tmp_path / "generic.xml"
    done = run(plugin, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(ROOT),
               "-c", str(ROOT / "pyproject.toml"), "-o", "junit_family=xunit1", "-k", plugin.name,
               f"--junitxml={xml}", *map(str, paths), timeout=600)
    assert xml.exists(), done.stdout[-3000:] + done.stderr[-3000:]
    out: dict[str, dict[str, list[str]]] = {}
    for case in ET.parse(xml).getroot().iter("testcase"):
        file = case.get("file") or (case.get("classname") or "?").replace(".", "/") + ".py"
        what = ("failed" if case.find("failure") is not None or case.find("error") is not None
                else "skipped" if case.find("skipped") is not None else "passed")
        out.setdefault(file, {}).setdefault(what, []).append(case.get("name") or "?")
    return out


#: a test that keeps the list the engine tests once kept, run with the suite's to show what it finds
HAND_KEPT = """import pytest
from pbm import scenario as catalog

KNOWN = {"free_fall", "projectile"}


@pytest.mark.parametrize("name", sorted(catalog.catalog()))
def test_every_scenario_is_a_known_one(name):
    assert name in KNOWN, name
"""


def test_the_suites_model_generic_tests_pass_on_it_and_a_hand_kept_list_fails_named(plugin, tmp_path):
    listed = tmp_path / "demo" / "test_hand_kept.py"
    listed.parent.mkdir()
    listed.write_text(HAND_KEPT, encoding="utf-8")
    results = generic_run(plugin, tmp_path, ROOT / "tests", plugin.root / "tests", listed)
    failed = {f: r["failed"] for f, r in results.items() if r.get("failed")}
    demo = {f: names for f, names in failed.items() if f.endswith("test_hand_kept.py")}
    assert list(demo.values()) == [[f"test_every_scenario_is_a_known_one[{plugin.scenario}]"]], failed
    assert failed == demo, f"a model-generic test fails on a new model (a hand-kept list?): {failed}"
    ran = {f.rpartition("/")[2] for f, r in results.items() if r.get("passed")}
    # the tests written to be model-generic ran on it: the bounds and truths, the specs, every engine's cells
    # (skipped where its engine is not installed), and the model's own test
    engines = {p.name for p in (ROOT / "tests").glob("test_engine_*.py")}
    ran_or_skipped = ran | {f.rpartition("/")[2] for f, r in results.items() if r.get("skipped")}
    assert {"test_bounds.py", "test_model_specs.py", f"test_{plugin.name}.py"} <= ran, sorted(ran)
    assert engines <= ran_or_skipped, sorted(engines - ran_or_skipped)


# -- 3. four files ----------------------------------------------------------------------------------------------

@contextlib.contextmanager
def installed(plugin: Plugin, change=None) -> Iterator[None]:
    """The plugin installed in this process (``change``: spec → the spec to register instead) and
    uninstalled after: sys.path, its modules, its reference answers, the registry's, catalog's and
    reference's caches."""
    from reference_impl import ANSWERS, engine

    def clear() -> None:
        registry.models.cache_clear()
        catalog.catalog.cache_clear()
        engine._registered.cache_clear()

    real = registry.entry_points

    def entry_points(group: str):
        eps = list(real(group=group))
        if change is None or group != registry.MODEL_GROUP:
            return eps
        return [SimpleNamespace(name=ep.name, value=ep.value, load=lambda ep=ep: change(ep.load()))
                if ep.name == plugin.name else ep for ep in eps]

    modules, answers = set(sys.modules), set(ANSWERS)
    sys.path.insert(0, str(plugin.root))
    registry.entry_points = entry_points
    clear()
    try:
        yield
    finally:
        registry.entry_points = real
        sys.path.remove(str(plugin.root))
        for name in set(sys.modules) - modules:
            if Path(getattr(sys.modules[name], "__file__", None) or "/").is_relative_to(plugin.root):
                del sys.modules[name]
        for model in set(ANSWERS) - answers:
            del ANSWERS[model]
        clear()


def what_fails(plugin: Plugin) -> list[str]:
    """The named checks that fail on the plugin, in this process: the model registered, its scenario in the
    catalog, the reference answering it, and tests/model_checks.py on the scenario and the truths."""
    with installed(plugin):
        if plugin.name not in registry.models():
            return [f"no model {plugin.name} is registered"]
        if plugin.scenario not in catalog.catalog():
            return [f"no scenario {plugin.scenario}: {catalog.broken().get(plugin.scenario, 'no file')}"]
        why = registry.get("reference").supports(plugin.name, plugin.scenario)
        if why is not None:
            return [why]
        spec = registry.model(plugin.name)
        return model_checks.scenario_problems(catalog.get(plugin.scenario)) + model_checks.truth_check_problems(spec)


def test_a_new_reference_only_model_is_four_files(plugin, tmp_path):
    assert what_fails(plugin) == []
    template = sorted(p.relative_to(plugin.root) for p in plugin.written)
    for file in template:
        rel = next(p for p in (q.relative_to(TEMPLATE).as_posix() for q in TEMPLATE.rglob("*") if q.is_file())
                   if p.replace(TOKEN, plugin.name) == file.as_posix())
        short = make_plugin(tmp_path / file.stem, plugin.name, leave_out=rel)
        assert what_fails(short), f"{file} is not needed: nothing fails without it"
    # spec, reference function, scenario, test — each needed, together sufficient (and no file of the harness)
    assert len(template) == 4, template


# -- 4. the generic checks reject a broken spec --------------------------------------------------------------

def changed(**changes):
    """spec → the spec of a subclass of its class with ``changes`` (in the spec's own module, so errors name
    its file)."""
    return lambda spec: type("Broken", (type(spec),), {**changes, "__module__": type(spec).__module__})()


def broken(plugin: Plugin, **changes) -> list[str]:
    """tests/model_checks.py on the plugin's scenario and truths, with its spec changed as ``changes`` say."""
    with installed(plugin, changed(**changes)):
        assert plugin.name in registry.models(), registry.broken_models()
        return (model_checks.scenario_problems(catalog.get(plugin.scenario))
                + model_checks.truth_check_problems(registry.model(plugin.name)))


def test_a_bound_loosened_100_times_is_found_vacuous(plugin):
    with installed(plugin):
        truth = registry.model(plugin.name).truths["underdamped"]

    def loosened(req):
        tr = truth(req)
        tr.tolerances = {k: dataclasses.replace(t, bound=100 * t.bound) for k, t in tr.tolerances.items()}
        return tr

    found = broken(plugin, truths={"underdamped": loosened})
    assert {p.split("the bound on ")[1].split(" ")[0] for p in found if "is vacuous" in p} == {"x_error_max",
                                                                                            "v_error_max"}, found
    assert all(p.startswith(f"{plugin.name}.py: ") or f"/{plugin.name}.py: " in p for p in found), found


def test_a_metric_without_a_bound_or_a_reason_is_refused(plugin):
    with installed(plugin):
        metrics = registry.model(plugin.name).metrics
    forgotten = tuple(dataclasses.replace(m, informational="") for m in metrics)
    found = broken(plugin, metrics=forgotten)
    assert len(found) == 1 and "bounds no x_error_final and the metric gives no informational reason" in found[0]
    from comparisons.run import run_job

    with installed(plugin, changed(metrics=forgotten)), pytest.raises(
            ModelError, match="bounds no x_error_final.*add a Tolerance for it to the truth, or informational="):
        run_job({"scenario": plugin.scenario, "engine": "reference"})  # pbm run: exit 2 with this line


def test_a_truth_without_an_independent_check_is_refused(plugin):
    found = broken(plugin, truth_checks={})
    assert len(found) == 1 and "truth underdamped names no independent check: add truth_checks =" in found[0]
