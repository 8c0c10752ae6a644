"""The model sections and worked examples of ``docs/protocol.md``, generated from the model specs.

``python -m grading.protocol_doc --write docs/protocol.md`` replaces the block between
``<!-- BEGIN models -->`` and ``<!-- END models -->`` with every model's section
(:attr:`pbm.model.ModelSpec.doc`), and the block between ``<!-- BEGIN examples -->`` and
``<!-- END examples -->`` with each model's worked example (:attr:`~pbm.model.ModelSpec.example`): the
request the harness sends and the answer of the model's lecture scheme (the reference implementation).
``--check`` exits 1 if the document is out of date (the test suite runs the same comparison).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

from pbm import registry
from pbm import scenario as catalog
from pbm.model import ModelSpec
from pbm.protocol import Request, to_jsonable

BLOCK = re.compile(r"<!-- BEGIN (models|examples) -->\n(.*?)<!-- END \1 -->", re.DOTALL)


def example_request(spec: ModelSpec) -> Request:
    ex = spec.example
    return catalog.get(ex.scenario).request(dt=ex.dt, overrides=dict(ex.overrides), duration=ex.duration)


def example(spec: ModelSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """(request JSON, response JSON) of a model's example, the response from its lecture scheme."""
    req = example_request(spec)
    res = registry.get(spec.schemes[0].implementation).run(req)
    response: dict[str, Any] = {"values": to_jsonable(res.values)}
    if res.trajectory:
        response["trajectory"] = to_jsonable(res.trajectory)
    return to_jsonable(req.to_json()), response


def dumps(obj: Any, indent: int = 0) -> str:
    """JSON with one key per line and short lists of scalars kept on one line."""
    pad = "  " * (indent + 1)
    if isinstance(obj, dict):
        flat = json.dumps(obj)
        if not obj or (len(flat) <= 100 and indent > 0 and not any(isinstance(v, dict) for v in obj.values())):
            return flat
        items = [f"{pad}{json.dumps(k)}: {dumps(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * indent + "}"
    if isinstance(obj, list):
        flat = json.dumps(obj)
        if len(flat) <= 100 and not any(isinstance(x, dict) for x in obj):
            return flat
        return "[\n" + ",\n".join(pad + dumps(x, indent + 1) for x in obj) + "\n" + "  " * indent + "]"
    return json.dumps(obj)


def block(spec: ModelSpec) -> str:
    req, resp = example(spec)
    return (f"### {spec.name}\n\nRequest (stdin):\n\n```json\n{dumps(req)}\n```\n\n"
            f"Response (stdout), as the reference implementation answers it:\n\n```json\n{dumps(resp)}\n```\n")


def _informational(spec: ModelSpec) -> str:
    """The outputs no check grades, each with why (:attr:`pbm.model.ModelSpec.informational`)."""
    if not spec.informational:
        return ""
    return "\nNot graded: " + "; ".join(f"`{k}` ({why})" for k, why in spec.informational.items()) + ".\n"


def section(kind: str) -> str:
    specs = list(registry.models().values())
    if kind == "models":
        return "\n".join(spec.doc.rstrip() + "\n" + _informational(spec) for spec in specs if spec.doc)
    return "\n".join(block(spec) for spec in specs if spec.example is not None)


def render(text: str) -> str:
    """``text`` with the model sections and every example regenerated."""
    return BLOCK.sub(lambda m: f"<!-- BEGIN {m.group(1)} -->\n{section(m.group(1))}<!-- END {m.group(1)} -->", text)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] not in ("--write", "--check"):
        print("usage: python -m grading.protocol_doc --write|--check docs/protocol.md", file=sys.stderr)
        return 2
    path = Path(args[1])
    text = path.read_text(encoding="utf-8")
    new = render(text)
    if args[0] == "--check":
        if new != text:
            print(f"{path} is out of date: run python -m grading.protocol_doc --write {path}", file=sys.stderr)
            return 1
        return 0
    path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
