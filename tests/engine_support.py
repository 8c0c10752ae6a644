"""What an engine runs, as its ``supports()`` says — the engine test files check each catalog scenario with
:func:`check_cell` (parametrized by scenario, so a plugin's scenario is checked like the lecture's).

A cell is either refused — then a run is ``unsupported`` with exactly that one-line reason, and a model whose
spec says it is not an engine model (``engine_note``) is refused with that note — or it runs: a few steps give
a record, ``ok`` or a genuine divergence, never a crash (or a one-line refusal of the request itself: Drake's
discrete plant refuses the explosion's 1000 bodies at run time, which ``supports()``, judging the scenario
and not its parameters, cannot see).  The facts an engine's docs
state about its refusals (PyBullet has no hollow sphere, pymunk is planar) are checked where a scenario's
model or shape is one they name; a scenario they do not name is held to the rule above only.
"""

from __future__ import annotations

from collections.abc import Mapping

from comparisons.run import run_case
from pbm import scenario as catalog
from pbm.protocol import Implementation

STEPS = 5  # steps of a supported cell's run: enough to build the scene and step it


def check_cell(impl: Implementation, name: str, by_model: Mapping[str, str] = {},
               by_shape: Mapping[str, str] = {}) -> None:
    """``by_model`` / ``by_shape``: words the refusal of a scenario of that model / with that ``shape``
    parameter must contain (the engine's documented refusals)."""
    sc = catalog.get(name)
    why = impl.supports(sc.model, name)
    shape = sc.params["shape"].value if "shape" in sc.params else None
    expected = by_model.get(sc.model) or by_shape.get(shape) or sc.spec.engine_note
    if expected is not None:
        assert why is not None and expected in why, (name, why, expected)
    duration = None if sc.time is None else min(sc.time.duration, STEPS * sc.time.dt)
    rec = run_case(name, impl, duration=duration, trajectories=False)
    if why is None:  # supports() judges the scenario; a run may still be refused for its request (the size)
        assert rec["status"] == "ok" or rec.get("reason") == "non-finite values in the result" or (
            rec["status"] == "unsupported" and "\n" not in rec["reason"]), (name, rec["status"], rec.get("reason"))
    else:
        assert rec["status"] == "unsupported" and rec["reason"] == why, (name, rec["status"], rec.get("reason"))
        assert "\n" not in why and len(why) > 20, why
