"""Scenario files: engine-neutral descriptions of one lecture model's test, validated on load.

A scenario is a TOML file in ``scenarios/``.  Every parameter carries its value, its unit and a
one-line doc; the file names the lecture model it exercises, the analytic truth it is compared
against, and (for time-stepped models) its duration and default step.  Loading validates every
field with pydantic and reports the first problem as one line that names the file and the field.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import registry
from .errors import PbmError, ScenarioError, UnknownNameError
from .model import ModelSpec, ParamSpec, source_of
from .protocol import Request

ParamValue = float | int | bool | str | list[Any] | dict[str, Any]


class FieldProblem(ValueError):
    """A problem of one field of a scenario file: ``field`` (dotted, ``params.mass``) and what is wrong
    and what to do; :func:`load_file` adds the file and the line."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field, self.message = field, message


class Param(BaseModel):
    """One documented parameter: ``x0 = { value = [0, 1, 0], unit = "m", doc = "initial position" }``."""

    model_config = ConfigDict(extra="forbid")

    value: ParamValue
    unit: str | None = Field(default=None, description="SI unit, '1' for dimensionless, '' for non-numeric;"
                                                       " default: the model's")
    doc: str | None = Field(default=None, description="default: the model's")
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    choices: list[str] | None = None
    hidden: bool = False  # generated from other parameters (e.g. a seed); not settable

    @model_validator(mode="after")
    def _value_in_range(self) -> Param:
        check_param_value("value", self, self.value)
        return self


def _numbers(value: Any) -> list[float | int]:
    """All numbers inside a (nested) value, for range and finiteness checks (integers kept exact: one beyond
    2⁵³, or beyond the range of a double, is compared as itself)."""
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [value]
    if isinstance(value, list):
        return [x for item in value for x in _numbers(item)]
    return []


def shape_of(value: Any) -> tuple[int, ...] | None:
    """(n,) for a list of n numbers, (n, k) for a list of n k-vectors, () for a number; None otherwise."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return ()
    if isinstance(value, list) and value and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        return (len(value),)
    if (isinstance(value, list) and value and all(isinstance(x, list) for x in value)
            and len({shape_of(x) for x in value}) == 1 and shape_of(value[0]) not in (None, ())
            and len(shape_of(value[0])) == 1):
        return (len(value), len(value[0]))
    return None


def check_shape(name: str, shape: tuple[int | str, ...], value: Any, unit: str = "") -> None:
    """Raise ValueError unless ``value`` has ``shape`` (a symbolic size: any count ≥ 1), in one line that says
    which entry is off."""
    if not shape:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number{f' ({unit})' if unit else ''}, got {value!r}")
        return
    size, rest = shape[0], shape[1:]
    what = f"a {size}-vector" if not rest and isinstance(size, int) else (
        "a list of numbers" if not rest else f"a list of {rest[0]}-vectors")
    if not isinstance(value, list):
        raise ValueError(f"{name} must be {what}{f' ({unit})' if unit else ''}, got {value!r}")
    if isinstance(size, int) and len(value) != size:
        raise ValueError(f"{name} must have {size} components, got {len(value)}")
    if not isinstance(size, int) and not value:
        raise ValueError(f"{name} must list at least one entry")
    for i, item in enumerate(value):
        check_shape(f"{name}[{i}]", rest, item, unit)


def check_param_value(name: str, param: Param | ParamSpec, value: Any) -> None:
    """Raise ValueError if ``value`` is outside the parameter's declared shape, range or choices."""
    shape = getattr(param, "shape", None)
    if shape is not None:
        check_shape(name, shape, value, param.unit or "")
    for x in _numbers(value):
        if isinstance(x, float) and not math.isfinite(x):
            raise ValueError(f"{name} must be finite, got {x!r}")
        unit = param.unit or ""
        if param.min is not None and (x < param.min or (param.exclusive_min and x == param.min)):
            op = ">" if param.exclusive_min else ">="
            raise ValueError(f"{name} must be {op} {param.min:.12g} {unit}".rstrip() + f", got {x:.12g}")
        if param.max is not None and (x > param.max or (param.exclusive_max and x == param.max)):
            op = "<" if param.exclusive_max else "<="
            raise ValueError(f"{name} must be {op} {param.max:.12g} {unit}".rstrip() + f", got {x:.12g}")
    if param.choices is not None and value not in param.choices:
        raise ValueError(f"{name} must be one of {', '.join(param.choices)}, got {value!r}")


class TimeSpec(BaseModel):
    """Time stepping of a time-stepped scenario."""

    model_config = ConfigDict(extra="forbid")

    duration: float = Field(gt=0, description="simulated time, s")
    dt: float = Field(gt=0, description="default step, s")
    samples: int = Field(default=200, ge=2, description="states reported along the run (at most)")


class Scenario(BaseModel):
    """An engine-neutral scenario, as read from ``scenarios/NAME.toml``."""

    model_config = ConfigDict(extra="forbid")

    name: str
    title: str
    model: str = Field(description="the lecture model it exercises (a registered pbm.models spec)")
    lecture: str = Field(description="slide section, e.g. '1.3'")
    checks: str = Field(description="what the scenario checks, in one or two sentences")
    truth: str = Field(description="the model's truth it is compared against (where its assumptions hold)")
    primary_metric: str | None = Field(default=None, description="the sweeps' error, if not the model's primary")
    plot: dict[str, Any] | None = Field(default=None, description="the report's trajectory plot, if not the model's:"
                                                                   " {key, label, index}")
    time: TimeSpec | None = None
    params: dict[str, Param] = Field(default_factory=dict)
    tags: list[str] = Field(default_factory=list)
    hard_case: dict[str, Any] | None = Field(
        default=None, description="for stability cases: what surviving means, stated in the file"
    )
    path: str | None = None

    @model_validator(mode="after")
    def _fits_its_model(self) -> Scenario:
        """The model exists; the truth is one of its; every parameter is the model's, in its range.  Each
        problem names its field and what to do (:class:`FieldProblem`)."""
        specs = registry.models()
        if self.model not in specs:
            broken = registry.broken_models().get(self.model)
            if broken:
                raise FieldProblem("model", f"model {self.model} is broken, so this scenario cannot load: {broken}")
            raise FieldProblem("model", f"{self.model!r} is not a registered model: name one of"
                                        f" {', '.join(specs)} (`pbm list --json` shows each scenario's)")
        spec = specs[self.model]
        source = source_of(spec)
        if self.truth not in spec.truths:
            raise FieldProblem("truth", f"model {self.model} has no truth {self.truth!r}: name one of"
                                        f" {', '.join(spec.truths)}")
        if self.primary_metric is not None and spec.metric(self.primary_metric) is None:
            raise FieldProblem("primary_metric", f"model {self.model} has no metric {self.primary_metric!r}: name"
                                                 f" one of {', '.join(m.name for m in spec.metrics)}, or leave it out")
        for key, param in self.params.items():
            declared = spec.params.get(key)
            if declared is None:
                raise FieldProblem(f"params.{key}", f"model {self.model} has no parameter {key!r}: remove it, or"
                                                    f" name one of {', '.join(spec.params)}")
            if param.unit is not None and param.unit != declared.unit:
                raise FieldProblem(f"params.{key}", f"unit {param.unit!r} is not the model's {declared.unit!r}:"
                                                    f" write unit = {declared.unit!r}, or leave the unit out")
            param.unit, param.doc = declared.unit, param.doc or declared.doc
            param.hidden = param.hidden or declared.hidden
            if param.choices is None and declared.choices is not None:
                param.choices = list(declared.choices)
            try:
                check_param_value(f"params.{key}", declared, param.value)
            except ValueError as exc:
                raise FieldProblem(f"params.{key}", str(exc).removeprefix(f"params.{key} ")) from None
        missing = [k for k, p in spec.params.items() if p.required and k not in self.params]
        if missing:
            raise FieldProblem("params", f"model {self.model} needs {', '.join(missing)}: add"
                                         f" {missing[0]} = {{ value = … }} under [params]")
        if spec.time_stepped and self.time is None:
            raise FieldProblem("time", f"model {self.model} is time-stepped, so the scenario needs a [time] table:"
                                       " add [time] with duration = … and dt = … (s)")
        if not spec.time_stepped and self.time is not None:
            raise FieldProblem("time", f"model {self.model} is not time-stepped ({source} does not set"
                                       " time_stepped = True), so its scenarios take no [time] table: remove the"
                                       f" table, or, if the model steps in time, add time_stepped = True to {source}")
        try:
            spec.validate(self.defaults())
        except ValueError as exc:
            raise FieldProblem("params", f"{exc} (the model's validate, {source})") from None
        return self

    @property
    def spec(self) -> ModelSpec:
        """The scenario's model."""
        return registry.model(self.model)

    @field_validator("name")
    @classmethod
    def _identifier(cls, v: str) -> str:
        if not v.replace("_", "").isalnum() or not v[0].isalpha():
            raise ValueError(f"name must be an identifier like free_fall, got {v!r}")
        return v

    # -- parameters ---------------------------------------------------------------------------
    def defaults(self) -> dict[str, Any]:
        return {k: p.value for k, p in self.params.items()}

    def resolve(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        """Default parameters with ``overrides`` applied, each type-checked and range-checked."""
        values = self.defaults()
        for key, raw in (overrides or {}).items():
            if key not in self.params or self.params[key].hidden:
                known = ", ".join(k for k, p in self.params.items() if not p.hidden) or "none"
                raise UnknownNameError(f"scenario {self.name} has no parameter {key!r} (parameters: {known})")
            param = self.params[key]
            value = coerce_like(param.value, raw, f"{self.name}.{key}", self.spec.params[key].shape)
            try:
                check_param_value(f"{self.name}.{key}", param, value)
                check_param_value(f"{self.name}.{key}", self.spec.params[key], value)
            except ValueError as exc:
                raise ScenarioError(str(exc)) from None
            values[key] = value
        if overrides:
            try:
                self.spec.validate(values)
            except ValueError as exc:
                raise ScenarioError(f"{self.name}: {exc}") from None
        return values

    # -- requests -----------------------------------------------------------------------------
    def request(self, dt: float | None = None, overrides: dict[str, Any] | None = None,
                duration: float | None = None, limits: SizeLimits | None = None) -> Request:
        """Build the request every implementation answers.

        For time-stepped scenarios the number of steps is ``round(duration / dt)`` (at least 1)
        and the reported final time is ``steps * dt`` exactly; the truth is evaluated there.  With
        ``limits``, a request larger than them is refused (:class:`SizeError`) before anything is made
        for it, its derived inputs included.
        """
        resolved = self.resolve(overrides)
        if self.time is not None and dt is not None:
            dt = validate_dt(dt)
        if self.time is None:
            if dt is not None:
                raise ScenarioError(f"scenario {self.name} is not time-stepped; --dt does not apply")
            self._check_size(resolved, None, None, 1, limits)
            return Request(scenario=self.name, model=self.model, params=self.spec.derive(resolved))
        dt = self.time.dt if dt is None else dt
        duration = self.time.duration if duration is None else validate_positive("duration", duration)
        steps = max(1, round(duration / dt))
        stride = max(1, steps // (self.time.samples - 1))
        samples = len(range(0, steps + 1, stride)) + 1
        self._check_size(resolved, dt, steps, samples, limits)
        return Request(scenario=self.name, model=self.model, params=self.spec.derive(resolved), dt=dt, steps=steps,
                       sample_stride=stride)

    def _check_size(self, params: dict[str, Any], dt: float | None, steps: int | None, samples: int,
                    limits: SizeLimits | None) -> None:
        if limits is None:
            return
        if steps is not None and steps > limits.max_steps:
            raise SizeError("steps", steps, limits.max_steps,
                            f"{self.name} at dt = {dt:g} s for {steps * dt:g} s is {steps:.3g} steps,"
                            f" more than the limit of {limits.max_steps:.3g}")
        need = self.spec.footprint(params, samples)
        if need > limits.max_bytes:
            raise SizeError("bytes", need, limits.max_bytes,
                            f"{self.name} needs about {need / 2**30:.3g} GiB of memory for its inputs and"
                            f" results, more than the limit of {limits.max_bytes / 2**30:.3g} GiB")


@dataclass(frozen=True)
class SizeLimits:
    """How large a request may be before anything is made for it."""

    max_steps: int = 10_000_000  # steps of one run
    max_bytes: int = 2 << 30  # memory of its inputs and results (ModelSpec.footprint), bytes


class SizeError(PbmError):
    """A request larger than the limits; ``what`` is "steps" or "bytes", ``need`` what it would take."""

    def __init__(self, what: str, need: float, limit: float, message: str) -> None:
        super().__init__(message)
        self.what, self.need, self.limit = what, need, limit


def validate_dt(dt: Any) -> float:
    return validate_positive("dt", dt, unit="s")


def validate_positive(name: str, value: Any, unit: str = "s") -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be a number of {unit}, got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise ScenarioError(f"{name} must be a positive finite number of {unit}, got {value!r}")
    return x


def coerce_like(default: Any, raw: Any, where: str, shape: tuple[int | str, ...] | None = None) -> Any:
    """Coerce ``raw`` (a CLI string or a Python value) to the type of ``default``.

    Strings are parsed as TOML values (``1.5``, ``[0, 1, 0]``, ``true``, ``"name"``), with a bare word
    accepted for string parameters.  Lists of numbers (and of vectors) keep their element type and the
    model's declared ``shape`` (a symbolic size is any count ≥ 1), else the default's lengths; integers stay
    integers, however large.
    """
    if isinstance(raw, str) and not isinstance(default, str):
        try:
            raw = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            raise ScenarioError(f"{where}: cannot parse {raw!r} as {type(default).__name__}") from None
    if isinstance(default, bool):
        if not isinstance(raw, bool):
            raise ScenarioError(f"{where} must be true or false, got {raw!r}")
        return raw
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ScenarioError(f"{where} must be a number, got {raw!r}")
        if isinstance(default, int):  # an integer as itself (9007199254740993 is not a double)
            if isinstance(raw, float) and not raw.is_integer():
                raise ScenarioError(f"{where} must be an integer, got {raw!r}")
            return int(raw)
        try:
            return float(raw)
        except OverflowError:
            raise ScenarioError(f"{where} must be a finite number, got an integer of {len(str(raw))} digits") from None
    if isinstance(default, str):
        return str(raw)
    if isinstance(default, list):
        if not isinstance(raw, list):
            raise ScenarioError(f"{where} must be a list like {default!r}, got {raw!r}")
        shape = shape if shape is not None else shape_of(default)  # declared, else the scenario value's
        if shape is not None:
            try:
                check_shape(where, shape, raw)
            except ValueError as exc:
                raise ScenarioError(str(exc)) from None
            first = default[0] if default else 0.0
            like = first[0] if isinstance(first, list) and first else (0.0 if isinstance(first, list) else first)
            return [coerce_like(like, x, where) if len(shape) == 1 else [coerce_like(like, y, where) for y in x]
                    for x in raw]
        return raw
    return raw


# -- the catalog ----------------------------------------------------------------------------------

def catalog_dir() -> Path:
    return Path(str(resources.files("scenarios")))


def _line_of(text: str, field: tuple[str, ...]) -> int | None:
    """The line (1-based) of the TOML text that sets ``field`` (``("time", "dt")``, ``("params", "mass")``,
    ``("title",)``), or of its table; None where it is not written (a missing field)."""
    for n in range(len(field), 0, -1):
        table, key = ".".join(field[: n - 1]), field[n - 1]
        current = ""
        for i, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            if line.startswith("["):
                current = line.strip("[] ")
                if current == ".".join(field[:n]):
                    return i
            elif current == table and re.match(rf"""["']?{re.escape(key)}["']?\s*=""", line):
                return i
    return None


_FIELD_HINTS = {
    "missing": "is missing: add {field} = …",
    "extra_forbidden": "is not a field of a scenario: remove it or correct its name ({fields})",
}


def _describe(err: dict[str, Any], fields: str) -> tuple[tuple[str, ...], str]:
    """(field, what is wrong and what to do) of one pydantic error."""
    error = (err.get("ctx") or {}).get("error")
    if isinstance(error, FieldProblem):
        return tuple(error.field.split(".")), error.message
    loc = tuple(str(p) for p in err["loc"])
    field = ".".join(loc)
    kind = err["type"]
    if kind in _FIELD_HINTS:
        return loc, _FIELD_HINTS[kind].format(field=field, fields=fields)
    msg = err["msg"].removeprefix("Value error, ")
    got = err.get("input")
    return loc, f"{msg[0].lower()}{msg[1:]}, got {got!r}" if not isinstance(got, dict) else msg


def load_file(path: str | Path) -> Scenario:
    """Load and validate one scenario file: an error names the file, the line and the field, and what to do."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path.name}: cannot be read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path.name}: not valid TOML: {exc}: correct the TOML syntax there") from None
    try:
        scenario = Scenario.model_validate({**data, "path": str(path)})
    except ValidationError as exc:
        fields = ", ".join(f for f in Scenario.model_fields if f != "path")
        loc, what = _describe(exc.errors()[0], fields)
        line = _line_of(text, loc)
        at = f" line {line}" if line else ""
        raise ScenarioError(f"{path.name}{at}: {'.'.join(loc)} {what}" if what.startswith(("is ", "must "))
                            else f"{path.name}{at}: {'.'.join(loc)}: {what}") from None
    if scenario.name != path.stem:
        line = _line_of(text, ("name",))
        raise ScenarioError(f"{path.name} line {line}: name {scenario.name!r} does not match the file name:"
                            f" write name = \"{path.stem}\", or rename the file {scenario.name}.toml")
    return scenario


@cache
def _catalog() -> tuple[dict[str, Scenario], dict[str, str]]:
    """(the scenarios that load, by name; the files that do not, by stem → their error)."""
    dirs = [catalog_dir(), *(Path(s.scenario_dir) for s in registry.models().values() if s.scenario_dir)]
    files = sorted((f for d in dirs for f in d.glob("*.toml")), key=lambda f: f.name)
    out: dict[str, Scenario] = {}
    broken: dict[str, str] = {}
    where: dict[str, Path] = {}
    for f in files:
        if f.stem in broken:
            continue
        try:
            sc = load_file(f)
        except PbmError as exc:
            broken[f.stem] = str(exc)
            out.pop(f.stem, None)
            continue
        if sc.name in out:
            broken[sc.name] = (f"two scenario files are called {f.name} ({where[sc.name]} and {f}):"
                               " rename one")
            del out[sc.name]
            continue
        out[sc.name], where[sc.name] = sc, f
    return out, broken


def catalog() -> dict[str, Scenario]:
    """Every scenario in the catalog (``scenarios/`` and each model plugin's ``scenario_dir``) that loads,
    by name.  A file that does not load is left out and reported by :func:`broken` (and ``pbm list``): the
    rest keep working."""
    return _catalog()[0]


def broken() -> dict[str, str]:
    """Scenario files left out of :func:`catalog`: name (the file's stem) → the one-line error."""
    return dict(_catalog()[1])


catalog.cache_clear = _catalog.cache_clear  # type: ignore[attr-defined]  # as when catalog() was cached


def get(name: str) -> Scenario:
    """The scenario called ``name`` (or loaded from a path ending in .toml)."""
    if name.endswith(".toml"):
        return load_file(name)
    scenarios = catalog()
    if name in broken():
        raise ScenarioError(broken()[name])
    if name not in scenarios:
        import difflib

        close = difflib.get_close_matches(name, scenarios, n=1)
        hint = f"; did you mean {close[0]}?" if close else "; `pbm list` shows them"
        raise UnknownNameError(f"unknown scenario {name!r}{hint}")
    return scenarios[name]
