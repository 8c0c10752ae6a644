"""The submission protocol ``pbm/1`` (see ``docs/protocol.md``): what a submission receives and must answer.

A request is exactly :meth:`pbm.protocol.Request.to_json`.  A response is a JSON object
``{"values": {...}, "trajectory": {...}}`` with the keys of :data:`OUTPUTS` for the request's model, or
``{"error": "not implemented"}`` for a model the submission does not do (yet).  :func:`parse_response`
checks a response against the request — every key present, every shape right, every number finite —
and turns it into a :class:`pbm.protocol.Result`, or raises :class:`ResponseError` saying precisely
what is wrong.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from pbm.protocol import PROTOCOL, Request, Result, Unsupported

VERSION = PROTOCOL  # "pbm/1"


@dataclass(frozen=True)
class Shape:
    """The expected shape of one output: ``()`` scalar, ``(3,)``, ``("k", 3)`` (k = samples), …

    Symbolic sizes: ``"k"`` the number of sample steps, ``"n"`` the number of particles,
    ``"frames"`` the number of frame events, ``"apex"`` at most ``n_apex`` items (a shorter list is
    allowed: a ball that stops bouncing has fewer apexes).
    """

    dims: tuple[int | str, ...]
    unit: str
    doc: str


S = Shape
VEC3 = (3,)

#: model → (values, trajectory): key → Shape.  The names are the harness's own (docs/architecture.md).
OUTPUTS: dict[str, tuple[dict[str, Shape], dict[str, Shape]]] = {
    "particle": (
        {"final_position": S(VEC3, "m", "position after the last step"),
         "final_velocity": S(VEC3, "m/s", "velocity after the last step")},
        {"t": S(("k",), "s", "sample times"), "position": S(("k", 3), "m", "position at each sample"),
         "velocity": S(("k", 3), "m/s", "velocity at each sample")}),
    "particle_system": (
        {"final_position": S(VEC3, "m", "mean position of the particles after the last step"),
         "final_velocity": S(VEC3, "m/s", "mean velocity after the last step"),
         "final_positions": S(("n", 3), "m", "every particle's position after the last step")},
        {}),
    "bouncing_ball": (
        {"apex_heights": S(("apex",), "m", "heights of the first n_apex apexes after the drop"),
         "impact_times": S(("apex",), "s", "times of the first n_apex impacts"),
         "final_position": S(VEC3, "m", "position after the last step"),
         "final_velocity": S(VEC3, "m/s", "velocity after the last step")},
        {"t": S(("k",), "s", "sample times"), "position": S(("k", 3), "m", "position at each sample"),
         "velocity": S(("k", 3), "m/s", "velocity at each sample")}),
    "rigid_body_2d": (
        {"final_position": S(VEC3, "m", "(x, y, 0) after the last step"),
         "final_velocity": S(VEC3, "m/s", "(vx, vy, 0) after the last step"),
         "final_angle": S((), "rad", "angle Ω after the last step"),
         "final_angular_velocity": S((), "rad/s", "angular velocity ω after the last step")},
        {"t": S(("k",), "s", "sample times"), "position": S(("k", 3), "m", "(x, y, 0) at each sample"),
         "velocity": S(("k", 3), "m/s", "(vx, vy, 0) at each sample"),
         "angle": S(("k",), "rad", "Ω at each sample"),
         "angular_velocity": S(("k",), "rad/s", "ω at each sample")}),
    "rigid_body_3d": (
        {"final_angular_velocity": S(VEC3, "rad/s", "ω in the body frame after the last step"),
         "final_quaternion": S((4,), "1", "orientation (w, x, y, z), unit length")},
        {"t": S(("k",), "s", "sample times"), "omega_body": S(("k", 3), "rad/s", "ω (body frame) at each sample"),
         "quaternion": S(("k", 4), "1", "orientation (w, x, y, z) at each sample")}),
    "inertia": (
        {"inertia_diagonal": S(VEC3, "kg*m^2", "principal moments (I_xx, I_yy, I_zz); planar shapes (0, 0, I_zz)")},
        {}),
    "center_of_mass": (
        {"center_of_mass": S(VEC3, "m", "c = Σ mᵢcᵢ / Σ mᵢ"), "total_mass": S((), "kg", "Σ mᵢ")}, {}),
    "newton": (
        {"net_force": S(VEC3, "N", "f_net = Σ fᵢ"), "acceleration": S(VEC3, "m/s^2", "a = f_net / m"),
         "linear_momentum": S(VEC3, "kg*m/s", "G = m v"), "torque": S(VEC3, "N*m", "τ = Σ rᵢ × fᵢ"),
         "angular_momentum": S(VEC3, "kg*m^2/s", "H = Σ rᵢ × mᵢ vᵢ (particle_* inputs)")}, {}),
    "time_dilation": (
        {"dilated_interval": S((), "s", "Δt_e = Δt / √(1 − v²/c²)"),
         "dilation_excess": S((), "s", "Δt_e − Δt")}, {}),
    "light_clock": (
        {"dilated_interval": S((), "s", "Earth-frame period of one tick"),
         "proper_interval": S((), "s", "ship-frame period 2L/c"),
         "photon_speed_error": S((), "1", "max over the legs of | |u| − c | / c"),
         "mirror_miss": S((), "m", "max |x_photon − x_mirror| at the reflections")}, {}),
    "stopwatch": (
        {"frame_dt_us": S(("frames",), "us", "checkAndComputeDT at each frame event"),
         "total_elapsed_us": S(("frames",), "us", "running time (pauses excluded) at each frame event"),
         "elapsed_us": S((), "us", "getElapsedTime at the end: last start to last stop, pauses included")}, {}),
}

MODELS = tuple(OUTPUTS)


class ResponseError(Exception):
    """A response that breaks the protocol; the message names the offending key."""


def sizes(request: Request) -> dict[str, int]:
    """The concrete sizes behind the symbolic dimensions of :class:`Shape` for this request."""
    p = request.params
    out = {"k": len(request.sample_steps())}
    if "initial_velocities" in p:
        out["n"] = len(p["initial_velocities"])
    if "n_apex" in p:
        out["apex"] = int(p["n_apex"])
    if "events" in p:
        out["frames"] = sum(1 for ev in p["events"] if ev.get("event") == "frame")
    return out


def _shape_of(x: Any) -> tuple[int, ...] | None:
    """The rectangular shape of nested lists of numbers, or None if ragged / not numeric."""
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, float)):
        return ()
    if isinstance(x, list):
        inner = [_shape_of(v) for v in x]
        if not inner:
            return (0,)
        if any(s is None for s in inner) or len(set(inner)) != 1:
            return None
        return (len(x), *inner[0])
    return None


def _first_nonfinite(x: Any, path: str) -> str | None:
    if isinstance(x, float) and not math.isfinite(x):
        return path
    if isinstance(x, list):
        for i, v in enumerate(x):
            bad = _first_nonfinite(v, f"{path}[{i}]")
            if bad:
                return bad
    return None


def _describe_shape(dims: tuple[int | str, ...], n: dict[str, int]) -> str:
    if not dims:
        return "a number"
    concrete = [str(n.get(d, d)) if isinstance(d, str) else str(d) for d in dims]
    if dims[0] == "apex":
        return f"a list of at most {concrete[0]} numbers"
    if len(dims) == 1:
        return f"a list of {concrete[0]} numbers"
    return f"a {' × '.join(concrete)} list of lists of numbers"


def check_output(name: str, value: Any, shape: Shape, n: dict[str, int]) -> None:
    """Raise ResponseError unless ``value`` has ``shape`` with finite numbers."""
    got = _shape_of(value)
    want = tuple(n.get(d, d) if isinstance(d, str) else d for d in shape.dims)
    ok = got is not None and len(got) == len(want) and all(
        (g <= w if d == "apex" else g == w) for g, w, d in zip(got, want, shape.dims))
    if not ok:
        kind = type(value).__name__ if got is None else (f"shape {list(got)}" if got else "a number")
        if isinstance(value, list) and got is not None and got:
            kind = f"{got[0]} items" if len(got) == 1 else f"shape {' × '.join(map(str, got))}"
        raise ResponseError(f"{name} must be {_describe_shape(shape.dims, n)} ({shape.unit}), got {kind}")
    bad = _first_nonfinite(value, name)
    if bad:
        raise ResponseError(f"{bad} is not a finite number ({value if not isinstance(value, list) else 'NaN or inf'})")


def _reject_constant(token: str) -> float:
    return float(token)  # NaN / Infinity parse to floats; check_output reports them by key


def decode(text: bytes | str) -> Any:
    """Parse one JSON document (NaN and Infinity are accepted here and rejected by key later)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise ResponseError("the output is not UTF-8 text (print JSON on stdout, debugging on stderr)") from None
    stripped = text.strip()
    if not stripped:
        raise ResponseError("printed nothing on stdout (expected one JSON object)")
    try:
        return json.loads(stripped, parse_constant=_reject_constant)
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
    if request.model not in OUTPUTS:
        raise ResponseError(f"no protocol for model {request.model!r}")
    want_values, want_traj = OUTPUTS[request.model]
    n = sizes(request)
    values = response.get("values")
    if not isinstance(values, dict):
        raise ResponseError('the response has no "values" object')
    for key, shape in want_values.items():
        if key not in values:
            raise ResponseError(f"values.{key} is missing ({shape.doc}, {shape.unit})")
        check_output(f"values.{key}", values[key], shape, n)
    trajectory = None
    if want_traj:
        trajectory = response.get("trajectory")
        if not isinstance(trajectory, dict):
            raise ResponseError('the response has no "trajectory" object (the states at request.sample_steps)')
        for key, shape in want_traj.items():
            if key not in trajectory:
                raise ResponseError(f"trajectory.{key} is missing ({shape.doc}, {shape.unit})")
            check_output(f"trajectory.{key}", trajectory[key], shape, n)
        trajectory = {k: trajectory[k] for k in want_traj}
    notes = [str(x)[:200] for x in response.get("notes", [])][:10] if isinstance(response.get("notes"), list) else []
    return Result(engine=engine, engine_version=str(response.get("version", "submission"))[:80],
                  values={k: values[k] for k in want_values}, trajectory=trajectory, notes=notes,
                  steps=request.steps or 0)
