"""The mistake operators of ``docs/grading.md``, generated from the model specs and the default rubric.

``python -m grading.operators_doc --write docs/grading.md`` replaces the block between
``<!-- BEGIN operators -->`` and ``<!-- END operators -->`` with, for each model, every operator the default
rubric shows (:mod:`pbm.mutation`) and the sentence feedback gives for it; ``--check`` exits 1 if the
document is out of date (the test suite runs the same comparison).  The default rubric's size ("N cases,
M points") between ``<!-- BEGIN rubric-size -->`` and ``<!-- END rubric-size -->`` comes from it too.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from pbm import mutation, registry

from .mutants import published, tables
from .plan import Plan, build
from .rubric import load

BLOCK = re.compile(r"<!-- BEGIN (operators|rubric-size) -->\n(.*?)<!-- END \1 -->", re.DOTALL)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def operators_block(plan: Plan) -> str:
    """One section per model: its operators the rubric shows, each with its family and feedback sentence."""
    out = []
    for model in sorted(plan.causes, key=lambda m: registry.model(m).order):
        spec = registry.model(model)
        ops = {op.key: op for op in mutation.operators(spec, published(model), tables(model))}
        causes = plan.causes[model]
        shown = [ops[k] for c in causes for k in c.operators]
        dead = [k for k in ops if k not in {o.key for o in shown}]
        out.append(f"**{spec.title}** (`{model}`): {len(shown)} operators, {len(causes)} that the default rubric's"
                   f" cases tell apart{'; not shown by any case (so never named): ' + ', '.join(f'`{k}`' for k in dead) if dead else ''}.")
        out.append("")
        out.append("| operator | family | what the feedback says |")
        out.append("|---|---|---|")
        for c in causes:
            for key in c.operators:
                together = " (named together with " + ", ".join(f"`{k}`" for k in c.operators if k != key) + ")" \
                    if len(c.operators) > 1 else ""
                out.append(f"| `{_cell(key)}` | {ops[key].family} | {_cell(ops[key].sentence)}{together} |")
        out.append("")
    return "\n".join(out)


def rubric_size(plan: Plan) -> str:
    n, points = len(plan.cases), plan.rubric.max_score()
    hidden = sum(c.spec.hidden for c in plan.cases)
    return f"{n} cases ({hidden} of them hidden), {points:g} points\n"


def render(doc: str, plan: Plan) -> str:
    blocks = {"operators": operators_block(plan), "rubric-size": rubric_size(plan)}
    return BLOCK.sub(lambda m: f"<!-- BEGIN {m.group(1)} -->\n{blocks[m.group(1)]}<!-- END {m.group(1)} -->", doc)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("--write", "--check"):
        print("usage: python -m grading.operators_doc --write|--check docs/grading.md", file=sys.stderr)
        return 2
    path = Path(argv[1])
    doc = path.read_text(encoding="utf-8")
    new = render(doc, build(load()))
    if argv[0] == "--check":
        return 0 if new == doc else 1
    path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
