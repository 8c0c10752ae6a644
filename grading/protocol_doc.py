"""The worked examples of ``docs/protocol.md``, produced by running the reference implementation.

``python -m grading.protocol_doc --write docs/protocol.md`` replaces every block between
``<!-- BEGIN example:NAME -->`` and ``<!-- END example:NAME -->`` with the request the harness sends for
:data:`EXAMPLES` ``[NAME]`` and the reference implementation's response to it; ``--check`` exits 1 if
the document is out of date (the test suite runs the same comparison).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

from pbm import scenario as catalog
from pbm.protocol import Request, to_jsonable
from reference_impl.engine import ReferenceEngine

#: example name → (scenario, dt, duration, overrides): kept tiny so the JSON stays readable
EXAMPLES: dict[str, tuple[str, float | None, float | None, dict[str, Any]]] = {
    "particle": ("free_fall", 1e-3, 3e-3, {}),
    "particle_system": ("particle_explosion", 1e-3, 2e-3, {"n": 2}),
    "bouncing_ball": ("bouncing_ball", 0.02, 0.3, {"x0": [0.0, 0.05, 0.0], "n_apex": 2}),
    "rigid_body_2d": ("hovercraft_turn", 1e-3, 3e-3, {}),
    "rigid_body_3d": ("torque_free_stable", 1e-3, 2e-3, {}),
    "inertia": ("inertia_cylinder", None, None, {}),
    "center_of_mass": ("center_of_mass", None, None, {}),
    "newton": ("newton_second_law", None, None, {}),
    "time_dilation": ("time_dilation", None, None, {"v": 1.0}),
    "light_clock": ("light_clock", None, None, {"ticks": 1}),
    "stopwatch": ("stopwatch", None, None, {}),
}

BLOCK = re.compile(r"<!-- BEGIN example:(\w+) -->\n(.*?)<!-- END example:\1 -->", re.S)


def example_request(name: str) -> Request:
    scenario, dt, duration, overrides = EXAMPLES[name]
    sc = catalog.get(scenario)
    return sc.request(dt=dt, overrides=overrides, duration=duration)


def example(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(request JSON, response JSON) for one example, the response from the reference implementation."""
    req = example_request(name)
    res = ReferenceEngine().run(req)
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


def block(name: str) -> str:
    req, resp = example(name)
    return (f"Request (stdin):\n\n```json\n{dumps(req)}\n```\n\n"
            f"Response (stdout), as the reference implementation answers it:\n\n```json\n{dumps(resp)}\n```\n")


def render(text: str) -> str:
    """``text`` with every example block regenerated."""
    return BLOCK.sub(lambda m: f"<!-- BEGIN example:{m.group(1)} -->\n{block(m.group(1))}"
                               f"<!-- END example:{m.group(1)} -->", text)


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
