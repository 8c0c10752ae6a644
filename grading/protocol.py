"""The submission protocol ``pbm/1`` (see ``docs/protocol.md``): what a submission receives and must answer.

A request is exactly :meth:`pbm.protocol.Request.to_json`.  A response is a JSON object
``{"values": {...}, "trajectory": {...}}`` with the outputs the request's model declares
(:attr:`pbm.model.ModelSpec.values`, :attr:`~pbm.model.ModelSpec.trajectory`), or
``{"error": "not implemented"}`` for a model the submission does not do (yet).  :func:`parse_response`
checks a response against the request — the model's contract (:mod:`pbm.contract`): every key present,
every shape right, every number finite —
and turns it into a :class:`pbm.protocol.Result`, or raises :class:`ResponseError` saying precisely
what is wrong.
"""

from __future__ import annotations

import json
from typing import Any

from pbm import registry
from pbm.child import TooLarge, loads
from pbm.contract import ContractError, check_values
from pbm.errors import ExternalFailure, UnknownNameError
from pbm.protocol import Request, Result, Unsupported


class ResponseError(ExternalFailure):
    """A response that breaks the protocol; the message names the offending key."""


def __getattr__(name: str) -> Any:
    """``OUTPUTS``: model → (values, trajectory) shapes, read from the registered model specs."""
    if name == "OUTPUTS":
        return {m: (spec.values, spec.trajectory) for m, spec in registry.models().items()}
    if name == "MODELS":
        return tuple(registry.models())
    raise AttributeError(name)


def decode(text: bytes | str) -> Any:
    """Parse one JSON document with limits (:func:`pbm.child.loads`: nesting, the length of a number); NaN and
    Infinity are accepted here and rejected by key later (:func:`parse_response`)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise ResponseError("the output is not UTF-8 text (print JSON on stdout, debugging on stderr)") from None
    stripped = text.strip()
    if not stripped:
        raise ResponseError("printed nothing on stdout (expected one JSON object)")
    try:
        return loads(stripped)
    except TooLarge as exc:
        raise ResponseError(f"the answer was refused: {exc}") from None
    except json.JSONDecodeError as exc:
        head = stripped[:60].replace("\n", "\\n")
        raise ResponseError(f"stdout is not one JSON object ({exc.msg} at line {exc.lineno} column {exc.colno};"
                            f" it begins {head!r}); print debugging output on stderr") from None


def parse_response(request: Request, response: Any, engine: str = "student") -> Result:
    """Validate ``response`` for ``request`` and wrap it in a Result.

    Raises :class:`pbm.protocol.Unsupported` for ``{"error": "not implemented…"}``, and
    :class:`ResponseError` for anything else that breaks the protocol (including other errors the
    submission reports about itself).
    """
    if not isinstance(response, dict):
        raise ResponseError(f"the response must be a JSON object, got {type(response).__name__}")
    if "error" in response:
        msg = " ".join(str(response["error"]).split())[:300]
        if msg.lower().startswith("not implemented"):
            raise Unsupported(f"the submission answered {msg!r} for the {request.model} model")
        raise ResponseError(f"the submission reported an error: {msg}")
    try:
        spec = registry.model(request.model)
    except UnknownNameError:
        raise ResponseError(f"no protocol for model {request.model!r}") from None
    values = response.get("values")
    if not isinstance(values, dict):
        raise ResponseError('the response has no "values" object')
    trajectory = response.get("trajectory") if spec.trajectory else None
    try:
        check_values(spec, request, values, trajectory, subject="the response")
    except ContractError as exc:
        raise ResponseError(str(exc)) from None
    if trajectory is not None:
        trajectory = {k: trajectory[k] for k in spec.trajectory}
    notes = [str(x)[:200] for x in response["notes"][:10]] if isinstance(response.get("notes"), list) else []
    return Result(engine=engine, engine_version=str(response.get("version", "submission"))[:80],
                  values={k: values[k] for k in spec.values}, trajectory=trajectory, notes=notes,
                  steps=request.steps or 0)
