"""The report: built from a small run, rendered again from its results.json alone, self-contained
(no external references), and loaded by a real browser (headless Chromium) that shows the plots."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from html import unescape
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from comparisons.ladder import LadderConfig
from pbm.errors import PbmError
from reports.build import build_report, load_results, render_report
from reports.theme import page

SCENARIOS = ["free_fall", "inertia_sphere", "hard_stiff_drag", "hard_dilation_extremes"]
SMALL = LadderConfig(dt_max=1 / 30, dt_min=1 / 30 / 2**4, repeats=1, max_steps=5000)


@pytest.fixture(scope="module")
def small_report(tmp_path_factory) -> Path:
    """A real run on the reference engine (in child processes, as `pbm report` does), kept small."""
    out = tmp_path_factory.mktemp("report")
    build_report(str(out), quick=True, engines=["reference"], executor="serial", scenarios=SCENARIOS,
                 config=SMALL, argv=["pbm", "report", "--quick"], progress=False)
    return out


class Refs(HTMLParser):
    """Every attribute value that could make a browser fetch something, and every tag seen."""

    FETCHING = {"src", "href", "xlink:href", "action", "data", "poster", "srcset", "background", "formaction"}

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str, str]] = []
        self.tags: dict[str, int] = {}

    def handle_starttag(self, tag, attrs):
        self.tags[tag] = self.tags.get(tag, 0) + 1
        for k, v in attrs:
            if k in self.FETCHING and v is not None:
                self.refs.append((tag, k, v))


def external_references(html: str) -> list[str]:
    """Anything that would load from outside the file: attributes other than in-page anchors, CSS url()
    other than url(#id), @import, and link/iframe/img/object/embed elements."""
    p = Refs()
    p.feed(html)
    bad = [f"<{t} {k}={v!r}>" for t, k, v in p.refs if not v.startswith("#")]
    bad += [f"<{t}>" for t in ("link", "iframe", "img", "object", "embed", "base") if p.tags.get(t)]
    bad += [m for m in re.findall(r"url\(\s*['\"]?([^)'\"]*)", html) if not m.startswith("#")]
    bad += re.findall(r"@import[^;]*", html)
    bad += ["<script src>" for _ in re.finditer(r"<script[^>]*\bsrc=", html)]
    return bad


def test_results_json_keeps_everything(small_report: Path):
    data = json.loads((small_report / "results.json").read_text())  # strict JSON: NaN kept as strings
    assert data["complete"] is True and data["command"] == "pbm report --quick"
    assert data["git_revision"] and data["machine"]["cores_usable"] >= 1 and data["packages"]["numpy"]
    lad = next(x for x in data["ladders"] if x["scenario"] == "free_fall")
    assert len(lad["points"]) == len(SMALL.dts()) and lad["fit"]["order"] == pytest.approx(1.0, abs=1e-6)
    assert lad["default"]["status"] == "ok" and lad["default"]["trajectory"]["t"]
    static = next(x for x in data["ladders"] if x["scenario"] == "inertia_sphere")
    assert static["points"] == [] and static["default"]["passed"] is True
    drag = next(x for x in data["hard_cases"] if x["scenario"] == "hard_stiff_drag")
    assert drag["survived"] is False and drag["largest_stable_dt"]["kind"] == "bracket"
    assert data["timing"]["engine_s"] > 0 and data["timing"]["render_s"] > 0


def test_page_is_self_contained_and_has_its_parts(small_report: Path):
    html = (small_report / "index.html").read_text()
    assert external_references(html) == []
    assert "http://" not in html and "https://" not in html
    for anchor in ("summary", "model-particle", "sc-free_fall", "hard-cases", "hc-hard_stiff_drag", "appendix"):
        assert f'id="{anchor}"' in html
    section = html[html.index('id="sc-free_fall"'):html.index('id="model-inertia"')]
    kinds = re.findall(r'<figure class="plot ([a-z-]+)"><svg', section)
    assert kinds == ["trajectory", "convergence", "work-precision"]
    assert 'table class="sortable' in html and "<script>" in html and "@media print" in html
    assert "pbm report --quick" in html  # the command that reproduces the page
    assert "slides' formula as written" in unescape(html)  # the naive dilation row (data: HTML-escaped)


def test_page_renders_again_from_results_json_alone(small_report: Path, tmp_path: Path):
    data = load_results(small_report / "results.json")
    path = render_report(data, tmp_path)
    again = path.read_text()
    first = (small_report / "index.html").read_text()
    strip = lambda s: re.sub(r'data-plot="\d+"|pbm\d+', "", s)  # noqa: E731 - per-process id salts
    assert strip(again).count("<svg") == strip(first).count("<svg") > 0
    assert len(again) == pytest.approx(len(first), rel=0.01)


def test_incomplete_results_still_render(small_report: Path, tmp_path: Path):
    data = load_results(small_report / "results.json")
    data["complete"] = False
    data["ladders"] = [x for x in data["ladders"] if x["scenario"] != "free_fall"]
    data["errors"].append({"scenario": "free_fall", "engine": "reference", "task": "ladder",
                           "reason": "RuntimeError: worker died"})
    html = render_report(data, tmp_path).read_text()
    assert "incomplete" in html and "worker died" in html and "not run" in html


def test_bad_input_is_one_line(tmp_path: Path):
    bad = tmp_path / "results.json"
    bad.write_text("{not json")
    with pytest.raises(PbmError, match="not valid JSON"):
        load_results(bad)
    bad.write_text('{"schema": "other"}')
    with pytest.raises(PbmError, match="not a pbm report results file"):
        load_results(bad)
    with pytest.raises(PbmError, match="unknown scenario"):
        build_report(str(tmp_path), scenarios=["no_such"], engines=["reference"], progress=False)
    with pytest.raises(PbmError, match="unknown engine"):
        build_report(str(tmp_path), scenarios=["free_fall"], engines=["nope"], executor="serial", progress=False)
    with pytest.raises(PbmError, match="executor"):
        build_report(str(tmp_path), executor="threads", progress=False)


def test_a_failing_render_keeps_results_json(tmp_path: Path, monkeypatch):
    import reports.render

    def boom(results):
        raise RuntimeError("template broke")

    monkeypatch.setattr(reports.render, "render_page", boom)
    with pytest.raises(RuntimeError, match="template broke"):
        build_report(str(tmp_path), engines=["reference"], executor="serial", scenarios=["inertia_sphere"],
                     config=SMALL, progress=False)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["complete"] is True and data["ladders"][0]["default"]["passed"] is True


def test_theme_page_is_a_complete_document():
    html = page("A <title>", "<p>body</p>")
    assert html.startswith("<!doctype html>") and "<title>A &lt;title&gt;</title>" in html
    assert "<p>body</p>" in html and external_references(html) == []


# -- a real browser ----------------------------------------------------------------------------------

def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI (the Makefile's `chromium` target installs it)")
        pytest.skip("chromium not installed (Debian: apt-get install chromium, or `make chromium`)")
    return exe


def browser(exe: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_chromium_loads_the_page_and_shows_the_plots(small_report: Path, tmp_path: Path):
    exe = chromium()
    url = (small_report / "index.html").resolve().as_uri()
    dom = browser(exe, tmp_path / "p1", "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-500:]
    # the browser parsed the inline SVGs into elements (its serialised DOM has them, with their paths)
    assert dom.stdout.count("<svg") >= 4 and dom.stdout.count("<path") > 50
    assert 'id="pass-matrix"' in dom.stdout
    png = tmp_path / "shot.png"
    shot = browser(exe, tmp_path / "p2", f"--screenshot={png}", "--window-size=1280,2000", url)
    assert shot.returncode == 0 and png.exists(), shot.stderr[-500:]
    from matplotlib.image import imread

    img = imread(str(png))[..., :3]
    assert img.shape[0] == 2000 and img.shape[1] == 1280
    # not blank: a white page has zero variance; text, tables and badges give a spread of grey levels
    assert float(np.var(img)) > 1e-3
    colourful = np.mean(np.ptp(img, axis=2) > 0.15)  # the pass/fail badges and links are coloured
    assert colourful > 1e-4


#: measures the rendered page in the browser and leaves the numbers on <body data-layout="…">
LAYOUT_JS = """<script>
(function () {
  var W = window.innerWidth, H = window.innerHeight, out = {W: W, H: H};
  out.docOverflow = document.documentElement.scrollWidth - W;
  var sm = document.querySelector('div.summary');
  out.summaryOverflow = sm.scrollWidth - sm.clientWidth;
  out.tables = Array.prototype.map.call(sm.querySelectorAll('table'), function (t) {
    return [t.id, t.getBoundingClientRect().right, t.scrollWidth - t.clientWidth]; });
  out.cells = Array.prototype.filter.call(sm.querySelectorAll('td, th'), function (c) {
    return c.scrollWidth > c.clientWidth + 1; }).map(function (c) { return c.textContent.trim().slice(0, 40); });
  var th = Array.prototype.filter.call(document.querySelectorAll('#pass-matrix th'),
                                       function (h) { return h.textContent.trim() === 'reference'; })[0];
  if (th) { var r = th.getBoundingClientRect(); out.ref = [r.left, r.right, r.top, r.bottom]; }
  document.body.setAttribute('data-layout', JSON.stringify(out));
})();
</script>"""


def every_engine(results: dict) -> dict:
    """``results`` (a reference-only run) with its records copied to every registered engine and variant, so
    the summary has the columns and names of a full run (a rendering test: the numbers are the reference's)."""
    import copy

    from pbm.matrix import engine_labels

    labels = engine_labels()
    out = copy.deepcopy(results)
    out["config"]["engines"] = labels
    for key in ("ladders", "hard_cases"):
        out[key] = [{**copy.deepcopy(x), "engine": e} for x in results[key] for e in labels]
    out["support"] = {n: {e: None for e in labels} for n in results["support"]}
    return out


def every_state(results: dict) -> dict:
    """``every_engine(results)`` with the variants of each engine cycling through every state a summary cell
    can show (pass, FAIL, crashed, skipped, n/a), so the folded tallies are as long as they get."""
    out = every_engine(results)
    index = {e: i for labels in __import__("pbm.matrix").matrix.by_family(out["config"]["engines"]).values()
             for i, e in enumerate(labels)}
    for lad in out["ladders"]:
        rec, i = lad.get("default"), index[lad["engine"]] % 5
        if not rec or i == 0:
            continue
        if i == 1:
            rec["passed"] = False
            for c in rec.get("checks", []):
                c["passed"] = False
        else:
            rec["status"] = {2: "failed", 3: "skipped", 4: "unsupported"}[i]
            rec["reason"] = "made so for the layout test"
    for hc in out["hard_cases"]:
        hc["survived"] = {0: True, 1: False, 2: None}[index[hc["engine"]] % 3]
    return out


def layout(exe: str, page: Path, profile: Path, width: int = 1400, height: int = 900) -> dict:
    """The page's layout in Chromium at width × height px (LAYOUT_JS's numbers)."""
    probe = page.with_name("layout.html")
    probe.write_text(page.read_text().replace("</body>", LAYOUT_JS + "</body>"))
    dom = browser(exe, profile, f"--window-size={width},{height}", "--dump-dom", probe.resolve().as_uri())
    assert dom.returncode == 0, dom.stderr[-500:]
    found = re.search(r'data-layout="([^"]*)"', dom.stdout)
    assert found, "the layout probe did not run"
    return json.loads(unescape(found.group(1)))


def test_chromium_the_summary_fits_1400_px_with_the_reference_first_on_screen(small_report: Path, tmp_path: Path,
                                                                            monkeypatch):
    """With every registered engine and variant in every state, the summary at 1400 px has no sideways scroll (neither the
    page, the summary box nor any of its tables is wider than its box) and the pass matrix's reference column
    is inside the first screen; no cell's content spills out of it.  Control: the old layout, one column per
    variant, does overflow, so the measurement can see what it checks."""
    exe = chromium()
    data = every_state(load_results(small_report / "results.json"))
    page = render_report(data, tmp_path / "wide")
    got = layout(exe, page, tmp_path / "p3")
    assert got["W"] == 1400
    assert got["docOverflow"] <= 0 and got["summaryOverflow"] <= 0, got
    assert all(right <= got["W"] and over <= 0 for _id, right, over in got["tables"]), got["tables"]
    assert got["cells"] == [], got["cells"]  # nothing spills out of its cell either
    left, right, _top, bottom = got["ref"]
    assert 0 <= left and right <= got["W"] and bottom <= got["H"], got["ref"]
    assert re.search(r'id="pass-matrix".*?<th class="engine">([^<]+)</th>', page.read_text(),
                     re.DOTALL).group(1) == "reference"

    import reports.summary

    monkeypatch.setattr(reports.summary, "columns", lambda engines: [{"family": e, "labels": [e]} for e in engines])
    flat = layout(exe, render_report(data, tmp_path / "flat"), tmp_path / "p4")
    assert flat["summaryOverflow"] > 0 or flat["cells"] or any(over > 0 or right > flat["W"]
                                                               for _i, right, over in flat["tables"])


def _fail(results: dict, scenario: str, engine: str, metric: str, note: str) -> None:
    """Make ``engine``'s default run of ``scenario`` fail its check on ``metric`` (value 10× the bound)."""
    lad = next(x for x in results["ladders"] if x["scenario"] == scenario and x["engine"] == engine)
    rec = lad["default"]
    for c in rec["checks"]:
        if c["metric"] == metric:
            c["value"], c["passed"] = 10 * float(c["bound"]) + 1e-9, False
    rec["passed"], rec["notes"] = False, [note]


def test_findings_are_grouped_by_cause_with_the_notes_of_the_runs_they_concern(small_report: Path):
    """Two variants of one engine failing the same check are one finding (the engine named with its variants);
    a second engine failing it is another (its cause is its own); the notes of the failing runs ride with their
    finding, and no passing run's note reaches the summary.  A model no engine but the reference runs is one
    line, with the reason the engines give."""
    from reports.summary import summarize

    data = every_engine(load_results(small_report / "results.json"))
    for lad in data["ladders"]:
        if lad["default"]:
            lad["default"]["notes"] = [f"a harmless note of {lad['engine']}"]
    _fail(data, "free_fall", "mujoco", "position_error_max", "mujoco's quirk")
    _fail(data, "free_fall", "mujoco:rk4", "position_error_max", "rk4's quirk")
    _fail(data, "free_fall", "box2d", "position_error_max", "box2d's quirk")
    others = [e for e in data["config"]["engines"] if e != "reference"]
    data["ladders"] = [x for x in data["ladders"]
                       if not (x["scenario"] == "inertia_sphere" and x["engine"] in others)]
    data["support"]["inertia_sphere"] = {e: None if e == "reference" else "not a physics-engine model: a formula"
                                         for e in data["config"]["engines"]}
    s = summarize(data)
    fails = [f for f in s["findings"] if f["kind"] == "fail"]
    assert sorted(f["engines"] for f in fails) == [["box2d"], ["mujoco", "mujoco:rk4"]]
    mj = next(f for f in fails if "mujoco" in f["engines"])
    assert mj["sentence"].startswith("mujoco, mujoco:rk4 on free_fall") and "10× over" in mj["sentence"]
    assert any("mujoco's quirk" in n for n in mj["notes"]) and any("rk4's quirk" in n for n in mj["notes"])
    assert any(n.startswith("the bound: ") for n in mj["notes"])
    assert not any("harmless" in n for f in s["findings"] for n in f["notes"])
    assert [row["model"] for row in s["reference_only"]] == ["inertia"]
    assert s["reference_only"][0]["why"] == "not a physics-engine model"
    assert "inertia" not in [row["model"] for row in s["passes"]]
    assert s["columns"][0]["family"] == "reference"
    html = render_report(data, small_report.parent / "grouped").read_text()
    assert 'id="reference-only"' in html and html.count("harmless note") >= 1  # in the model's section, folded


def test_the_quick_run_is_a_stated_subset_chosen_by_a_rule(small_report: Path):
    """Each engine keeps its default variant and its first error-controlled one, whatever engines are
    registered; the others are left out, and the page's header says what the quick run leaves out."""
    from comparisons.accuracy_ladder import is_error_controlled
    from pbm.matrix import by_family, engine_labels
    from reports.quick import quick_engines, sentences

    labels = engine_labels()
    kept, left = quick_engines(labels)
    assert sorted(kept + left) == sorted(labels) and not set(kept) & set(left)
    for fam, of in by_family(labels).items():
        controlled = [v for v in of[1:] if is_error_controlled(v)]
        assert [v for v in of if v in kept] == [of[0]] + controlled[:1], fam
    assert quick_engines(["x", "x:a", "x:b", "y"]) == (["x", "y"], ["x:a", "x:b"])  # no variant controls errors
    data = load_results(small_report / "results.json")
    html = unescape((small_report / "index.html").read_text())
    assert data["quick_subset"] and "Quick run: a stated subset of the full report." in html
    for line in sentences(data["quick_subset"]):
        assert line in html
