"""The grading rubric: which cases, how many points, which are hidden, and the sandbox's limits.

A rubric is a TOML file (the default is ``grading/default_rubric.toml``; ``docs/grading.md`` explains
every field).  Loading validates it with pydantic; the first problem is reported as one line naming
the file and the field, e.g. ``rubric my.toml: cases.3.colour: unknown field``.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from pbm import scenario as catalog
from pbm.errors import PbmError

from . import sandbox
from .submission import RunLimits

Visibility = Literal["hidden", "after_due_date", "after_published", "visible"]


class Scoring(BaseModel):
    model_config = ConfigDict(extra="forbid")

    partial_credit_multiple: float = Field(10.0, gt=1.0, description="credit reaches zero at this multiple of the bound")
    fidelity_points: float = Field(1.0, ge=0.0, description="default fidelity points of a time-stepped case")
    hidden_visibility: Visibility = "after_published"
    visible_visibility: Visibility = "visible"


class LimitsSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    request_wall_s: float = Field(2.0, gt=0)
    request_cpu_s: float = Field(2.0, gt=0)
    memory_mb: int = Field(512, ge=64)
    processes: int = Field(32, ge=1)
    output_kb: int = Field(8192, ge=1)
    submission_wall_s: float = Field(60.0, gt=0)
    build_wall_s: float = Field(120.0, gt=0)
    build_memory_mb: int = Field(2048, ge=128)
    build_disk_mb: int = Field(512, ge=16, description="the build's /build (a tmpfs)")
    files: int = Field(1000, ge=1, description="admission: files, folders and links in a submission")
    submission_mb: float = Field(32.0, gt=0, description="admission: total apparent size of its files")
    name_bytes: int = Field(255, ge=16, description="admission: the longest name")
    path_bytes: int = Field(1024, ge=64, description="admission: the longest path inside it")

    def run_limits(self) -> RunLimits:
        from .admission import Limits as Admission

        request = sandbox.Limits(wall_s=self.request_wall_s, cpu_s=self.request_cpu_s, memory_mb=self.memory_mb,
                                 processes=self.processes, output_bytes=self.output_kb << 10)
        build = sandbox.Limits(wall_s=self.build_wall_s, cpu_s=self.build_wall_s, memory_mb=self.build_memory_mb,
                               processes=max(64, self.processes), output_bytes=1 << 20, file_bytes=256 << 20,
                               disk_mb=self.build_disk_mb)
        admission = Admission(files=self.files, total_bytes=int(self.submission_mb * (1 << 20)),
                              name_bytes=self.name_bytes, path_bytes=self.path_bytes)
        return RunLimits(request=request, submission_wall_s=self.submission_wall_s, build=build, admission=admission)


class CaseSpec(BaseModel):
    """One graded case: a scenario, optionally with another dt, duration and parameters."""

    model_config = ConfigDict(extra="forbid")

    name: str
    scenario: str
    title: str | None = None
    points: float = Field(2.0, ge=0.0)
    fidelity_points: float | None = Field(None, ge=0.0)
    hidden: bool = False
    dt: float | None = Field(None, gt=0)
    duration: float | None = Field(None, gt=0)
    set: dict[str, Any] = Field(default_factory=dict)
    signature: bool | None = Field(None, description="also run at dt/2 to measure the error's order"
                                                     " (default: visible trajectory cases)")
    tolerance_factor: float = Field(1.0, gt=0, description="multiplies every accuracy bound of the case"
                                                           " (1: the bounds as derived from the lecture's method)")
    partial_credit_multiple: float | None = Field(None, gt=1.0, description="this case's own multiple")

    @field_validator("name")
    @classmethod
    def _identifier(cls, v: str) -> str:
        if not v.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"name must be letters, digits, _ and -, got {v!r}")
        return v


class Rubric(BaseModel):
    model_config = ConfigDict(extra="forbid")

    title: str = "pbm rubric"
    version: int = 1
    scoring: Scoring = Field(default_factory=Scoring)
    limits: LimitsSpec = Field(default_factory=LimitsSpec)
    cases: list[CaseSpec] = Field(min_length=1)
    path: str | None = None

    @model_validator(mode="after")
    def _unique(self) -> "Rubric":
        seen: set[str] = set()
        for c in self.cases:
            if c.name in seen:
                raise ValueError(f"two cases are called {c.name!r}")
            seen.add(c.name)
        return self

    def digest(self) -> str:
        """sha256 of the rubric's content (not its path): part of every result's fingerprint."""
        data = self.model_dump(exclude={"path"})
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()

    def max_score(self) -> float:
        return sum(c.points + (c.fidelity_points or 0.0) for c in self.cases)


def default_path() -> Path:
    return Path(str(resources.files("grading").joinpath("default_rubric.toml")))


def _field_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "(top level)"
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown field"
    return f"{where}: {msg}"


def load(path: str | Path | None = None) -> Rubric:
    """Load and validate a rubric (the default one if ``path`` is None); bad input is a PbmError."""
    p = Path(path) if path is not None else default_path()
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PbmError(f"rubric {p}: no such file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise PbmError(f"rubric {p.name}: not valid TOML: {exc}") from None
    try:
        rubric = Rubric.model_validate({**data, "path": str(p)})
    except ValidationError as exc:
        raise PbmError(f"rubric {p.name}: {_field_error(exc)}") from None
    scenarios = catalog.catalog()
    for i, case in enumerate(rubric.cases):
        if case.scenario not in scenarios:
            raise PbmError(f"rubric {p.name}: cases.{i}.scenario: unknown scenario {case.scenario!r} (`pbm list`)")
        sc = scenarios[case.scenario]
        if sc.time is None and (case.dt is not None or case.duration is not None):
            raise PbmError(f"rubric {p.name}: case {case.name}: scenario {sc.name} is not time-stepped;"
                           " dt and duration do not apply")
        if case.fidelity_points is None:
            case.fidelity_points = rubric.scoring.fidelity_points if sc.time is not None else 0.0
        elif sc.time is None and case.fidelity_points:
            raise PbmError(f"rubric {p.name}: case {case.name}: fidelity_points apply only to time-stepped scenarios")
    return rubric
