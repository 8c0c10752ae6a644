"""The per-submission feedback page: self-contained HTML in the report's style (:mod:`reports.theme`).

It opens with the answer: for each model that lost points, what is wrong, where (the cases, with the inputs of
the visible ones) and the likely cause — the mistake whose answers are the student's on every case
(:mod:`grading.diagnosis`) — or, plainly, that the cause was not identified, with the first failing step and
the quantities that differ.  Then, for every visible case: its inputs, the checks with the student's value,
the bound and the credit; the fidelity verdict; for trajectories the error signature, the first quantity
that goes wrong, a plot of theirs against the truth, and the command that reproduces the case.  Hidden
cases show their score and what went wrong, never their parameters.  Texts from the checks are shown in
plain words: the harness's own names (a module, a function) are left out (:func:`plain`).
"""

from __future__ import annotations

import json
import re
import shlex
from collections import defaultdict
from typing import Any

import jinja2

from pbm import registry
from reports.theme import page

from . import plots
from .plan import Plan, PlannedCase

TEMPLATE = jinja2.Environment(autoescape=True, trim_blocks=True, lstrip_blocks=True).from_string("""
<h1>Feedback: {{ r.id }}</h1>
<div class="summary">
  <p><strong>Score {{ "%.2f"|format(r.score) }} / {{ "%g"|format(r.max_score) }}</strong>
  ({{ "%.0f"|format(100 * r.score / r.max_score if r.max_score else 0) }} %) on the rubric “{{ r.rubric }}”.</p>
  <ul>
    <li>submission: <code>{{ r.path }}</code> ({{ kind }}{% if r.execution_time %}, graded in {{ "%.2f"|format(r.execution_time) }} s{% endif %})</li>
    {% if r.isolation %}<li>sandbox: {{ r.isolation.note }}</li>{% endif %}
    <li>each check earns full credit within its bound, partial credit down to zero at {{ "%g"|format(multiple) }} × the bound;
        time-stepped cases also score fidelity to the lecture's semi-implicit Euler (same dt, to round-off)</li>
  </ul>
</div>
{% if r.isolation and not r.isolation.isolated %}
<div class="card"><span class="badge fail">not isolated</span> {{ r.isolation.note }}</div>
{% endif %}
{% if r.error %}
<div class="card"><span class="badge fail">cannot run</span> {{ r.error }}</div>
{% endif %}
{% if r.left_out %}
<div class="card"><span class="badge warn">left out</span> the grader follows nothing that leads out of your
submission: these entries were not in the copy it graded.<ul>
{% for e in r.left_out %}<li><code>{{ e.path }}</code>: {{ e.why }}</li>
{% endfor %}</ul></div>
{% endif %}
{% if r.build and r.build.log %}
<details{% if not r.build.ok %} open{% endif %}><summary>build log (make)</summary><pre>{{ r.build.log }}</pre></details>
{% endif %}

<h2 class="first">What is wrong</h2>
{% if not wrong %}<p><span class="badge pass">nothing</span> every case has full marks.</p>{% endif %}
{% for w in wrong %}
<div class="card">
<p><strong>{{ w.title }}</strong>: {{ "%.2f"|format(w.lost) }} of {{ "%g"|format(w.max) }} points lost, in
{% for c in w.cases %}{% if not loop.first %}, {% endif %}{% if c.hidden %}{{ c.name }} (hidden){% else %}<a href="#{{ c.name }}">{{ c.name }}</a>{% endif %}{% endfor %}.</p>
{% if w.cause %}<p><strong>Likely cause:</strong> {{ w.cause }}</p>
{% elif w.unexplained %}<p><strong>Cause not identified.</strong> {{ w.unexplained }}</p>
{% elif w.failures %}<p><strong>No answer</strong> to compare: {{ w.failures }}</p>{% endif %}
{% for c in w.cases if not c.hidden and c.inputs %}<p class="note">{{ c.name }} — inputs: {{ c.inputs }}</p>{% endfor %}
</div>
{% endfor %}

<h2>By model</h2>
<table class="sortable"><thead><tr><th>model</th><th class="num">score</th><th class="num">max</th></tr></thead><tbody>
{% for m, s in models %}<tr><td>{{ m }}</td><td class="num">{{ "%.2f"|format(s[0]) }}</td><td class="num">{{ "%g"|format(s[1]) }}</td></tr>
{% endfor %}</tbody></table>

<h2>Cases</h2>
<table class="sortable"><thead><tr><th>case</th><th>model</th><th>status</th><th class="num">accuracy</th>
<th class="num">fidelity</th><th class="num">score</th></tr></thead><tbody>
{% for c in r.cases %}<tr><td>{% if not c.hidden %}<a href="#{{ c.name }}">{{ c.name }}</a>{% else %}{{ c.name }} <span class="badge skip">hidden</span>{% endif %}</td>
<td>{{ c.model }}</td><td>{{ badge(c) }}</td>
<td class="num">{{ "%.2f"|format(c.accuracy.points) }} / {{ "%g"|format(c.accuracy.max) }}</td>
<td class="num">{% if c.fidelity %}{{ "%.2f"|format(c.fidelity.points) }} / {{ "%g"|format(c.fidelity.max) }}{% else %}–{% endif %}</td>
<td class="num" data-sort="{{ c.score }}">{{ "%.2f"|format(c.score) }} / {{ "%g"|format(c.max_score) }}</td></tr>
{% endfor %}</tbody></table>

<h2>Visible cases</h2>
{% for c in r.cases if not c.hidden %}
<h3 id="{{ c.name }}">{{ c.name }} — {{ c.title }} {{ badge(c) }}</h3>
<p class="note">{{ extra[c.name].checks }}{% if c.dt %} dt = {{ "%g"|format(c.dt) }} s, duration {{ "%g"|format(c.duration) }} s.{% endif %}</p>
<p class="note">Inputs: {{ extra[c.name].inputs }}</p>
{% if c.status != "ok" %}<p><span class="badge fail">{{ c.status }}</span> {{ c.message }}</p>{% endif %}
{% if c.accuracy.checks %}
<table><thead><tr><th>check</th><th class="num">yours</th><th class="num">bound</th><th class="num">credit</th><th>why this bound</th></tr></thead><tbody>
{% for k in c.accuracy.checks %}<tr><td>{{ extra[c.name].what[k.metric] }}</td><td class="num">{{ num(k.value) }}</td><td class="num">{{ num(k.bound) }}</td>
<td class="num">{{ "%.0f"|format(100 * k.credit) }} %</td><td class="note">{{ plain(k.why) }}</td></tr>
{% endfor %}</tbody></table>
{% endif %}
<ul>
{% if c.fidelity %}<li>fidelity: {% if c.fidelity.passed %}<span class="badge pass">matches</span>{% else %}<span class="badge fail">differs</span>{% endif %} {{ c.fidelity.message }}</li>{% endif %}
{% if c.signature %}<li>error signature: {{ c.signature.message }}</li>{% endif %}
{% if c.first_wrong %}<li>first quantity that goes wrong: {{ c.first_wrong }}</li>{% endif %}
{% if c.mistake %}<li><strong>{{ "likely cause" if c.mistake.identified else "cause" }}:</strong> {{ c.mistake.message }}</li>{% endif %}
</ul>
{% if extra[c.name].svg %}<figure class="plot">{{ extra[c.name].svg|safe }}<figcaption>{{ c.label }}: {{ extra[c.name].caption }}</figcaption></figure>{% endif %}
<p class="note">Reproduce: <code>{{ extra[c.name].command }}</code></p>
{% endfor %}

{% if hidden %}
<h2>Hidden cases</h2>
<p class="note">Variants with other steps, initial conditions and schedules; their parameters are not shown.</p>
<ul>
{% for c in hidden %}<li><strong>{{ c.name }}</strong> ({{ c.model }}): {{ "%.2f"|format(c.score) }} / {{ "%g"|format(c.max_score) }} {{ badge(c) }}
{% if c.status != "ok" %} — {{ c.message }}{% endif %}
{% if c.hints is defined %}{% for h in c.hints %} — {{ h }}{% endfor %}{% elif c.fidelity and not c.fidelity.passed and c.status == "ok" %} — not the lecture's scheme at this dt{% endif %}
{% if c.mistake %} — {{ "likely cause" if c.mistake.identified else "cause" }}: {{ c.mistake.message }}{% endif %}</li>
{% endfor %}</ul>
{% endif %}
<p class="note">pbm-harness grader {{ r.grader_version }}; the protocol is described in docs/protocol.md.</p>
""")


def _num(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, (int, float)):
        return f"{x:.4g}"
    return str(x)


def _badge(c: dict[str, Any]) -> jinja2.utils.markupsafe.Markup:
    from markupsafe import Markup, escape

    if c["status"] != "ok":
        cls, text = ("skip", "not implemented") if c["status"] == "not implemented" else ("fail", c["status"])
    elif c["score"] >= c["max_score"] - 1e-9:
        cls, text = "pass", "full marks"
    elif c["score"] > 0:
        cls, text = "warn", "partial"
    else:
        cls, text = "fail", "no credit"
    return Markup(f'<span class="badge {cls}">{escape(text)}</span>')


#: a harness-internal name in a text meant for students: a dotted module path or a snake_case identifier
_INTERNAL = re.compile(r"\b[a-z]+(?:\.[a-z_]+)+\b|\b[a-z]+(?:_[a-z0-9]+)+\b")


def plain(text: str) -> str:
    """``text`` without the harness's own names: a parenthesis that names one is left out, and so is a clause
    after a semicolon that does ("… (variational equation, comparisons.theory) …" → "… …")."""
    out = re.sub(r"\s*\([^()]*\)", lambda m: "" if _INTERNAL.search(m.group(0)) else m.group(0), text or "")
    parts = [p for p in re.split(r"(;\s*)", out)]
    kept = [p for p in parts[::2] if not _INTERNAL.search(p)]
    return "; ".join(kept).strip() or (text or "")


def inputs(case: PlannedCase) -> str:
    """The case's inputs as a student reads them: every parameter the request gives (not the ones the harness
    derives), lists of events or segments one by one."""
    spec = registry.model(case.model)
    parts = []
    for k, v in case.request.params.items():
        ps = spec.params.get(k)
        if ps is not None and ps.hidden:
            continue
        unit = f" {ps.unit}" if ps is not None and ps.unit not in ("", "1") else ""
        if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            shown = "; ".join(", ".join(f"{a}: {_short(b)}" for a, b in x.items() if a != "engines") for x in v)
            parts.append(f"{k} = [{shown}]")
        else:
            parts.append(f"{k} = {_short(v)}{unit}")
    if case.request.dt is not None:
        parts.append(f"dt = {case.request.dt:g} s, {case.request.steps} steps")
    return ", ".join(parts)


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list) and len(v) > 6:
        return f"[{len(v)} values]"
    return json.dumps(v, ensure_ascii=False) if not isinstance(v, str) else v


def wrong(report: dict[str, Any], plan: Plan) -> list[dict[str, Any]]:
    """Each model that lost points: its cases, the likely cause (or not identified), the inputs."""
    by_name = {c.spec.name: c for c in plan.cases}
    models: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for c in report["cases"]:
        models[c["model"]].append(c)
    out = []
    for model, cases in models.items():
        lost = [c for c in cases if c["score"] < c["max_score"] - 1e-9]
        if not lost:
            continue
        visible = [c for c in lost if not c["hidden"]] or lost
        named = next((c["mistake"] for c in visible if (c.get("mistake") or {}).get("identified")), None)
        if named is None:
            named = next((c["mistake"] for c in lost if (c.get("mistake") or {}).get("identified")), None)
        unexplained = next((c["mistake"]["message"] for c in visible if c.get("mistake")
                            and not c["mistake"].get("identified")), None)
        failures = "; ".join(f"{c['name']}: {c['message']}" for c in lost if c["status"] != "ok")
        out.append({"title": registry.model(model).title, "lost": sum(c["max_score"] - c["score"] for c in lost),
                    "max": sum(c["max_score"] for c in cases), "cause": named and named["message"],
                    "unexplained": unexplained and unexplained.removeprefix("the cause was not identified: "),
                    "failures": failures,
                    "cases": [{"name": c["name"], "hidden": c["hidden"],
                               "inputs": None if c["hidden"] or c["name"] not in by_name else inputs(by_name[c["name"]])}
                              for c in lost]})
    return out


def _command(case: PlannedCase, path: str) -> str:
    parts = ["pbm", "run", case.spec.scenario, "--engine", f"student:{path}"]
    if case.spec.dt is not None:
        parts += ["--dt", f"{case.spec.dt:g}"]
    if case.spec.duration is not None:
        parts += ["--duration", f"{case.spec.duration:g}"]
    for k, v in case.spec.set.items():
        parts += ["--set", f"{k}={json.dumps(v)}"]
    return " ".join(shlex.quote(p) for p in parts)


def _metric_words(model: Any, name: str) -> str:
    """A check as a student reads it: what it measures (the metric's doc), its name beside it."""
    m = model.metric(name)
    return f"{m.doc} ({name})" if m is not None and m.doc else name


def render(report: dict[str, Any], plan: Plan) -> str:
    """The complete HTML page of one submission's report."""
    by_name = {c.spec.name: c for c in plan.cases}
    models: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0])
    extra: dict[str, dict[str, Any]] = {}
    for c in report["cases"]:
        models[c["model"]][0] += c["score"]
        models[c["model"]][1] += c["max_score"]
        case = by_name.get(c["name"])
        if case is None or c["hidden"]:
            continue
        traj = c.get("_plot")
        svg = plots.trajectory_svg(case, traj) if traj else None
        caption = ("yours (dashed) against the analytic truth, and your error over time with the bound the lecture's"
                   " method meets at this dt." if case.truth.series else
                   "yours over time, with the truth's events marked (dotted).")
        model = registry.model(case.model)
        what = {k["metric"]: _metric_words(model, k["metric"]) for k in c["accuracy"]["checks"]}
        extra[c["name"]] = {"svg": svg, "caption": caption, "checks": case.checks, "inputs": inputs(case),
                            "what": what, "command": _command(case, report["path"])}
    kind = {"python": "Python module", "make": "C++ (make)", "executable": "executable", None: "unknown"}[report["kind"]]
    body = TEMPLATE.render(r=report, models=list(models.items()), extra=extra, kind=kind, wrong=wrong(report, plan),
                           hidden=[c for c in report["cases"] if c["hidden"]], num=_num, badge=_badge, plain=plain,
                           multiple=plan.rubric.scoring.partial_credit_multiple)
    return page(f"Feedback: {report['id']}", body)
