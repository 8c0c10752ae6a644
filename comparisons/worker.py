"""Where jobs (:func:`comparisons.run.run_job`) run: in this process, or in a persistent child process
per engine family, so an engine that segfaults or hangs loses one job, not the report.

The child is ``python -m comparisons.worker``: one JSON job per stdin line, one JSON record per line on
its original stdout (anything an engine prints, C libraries writing to fd 1 included, goes to stderr).
A child that dies, prints something that is not a record, or runs past the job's timeout yields a
failed record for that job and is restarted for the next one: :mod:`pbm.child`, the harness's one
child-process runner, enforces it from outside.  Bad input in the child comes back as
``{"pbm_error": …}`` and is raised here as :class:`~pbm.errors.PbmError`.
"""

from __future__ import annotations

import atexit
import json
import os
import sys
from dataclasses import replace
from typing import Any

from pbm.child import JsonLineChild, Limits, describe_signal, stderr_tail
from pbm.errors import PbmError


class InProcessRunner:
    """Runs jobs here (tests, trusted engines, Implementation objects that cannot be pickled)."""

    def run(self, job: dict[str, Any], timeout_s: float | None = None) -> dict[str, Any]:
        from .run import run_job

        return run_job(job)

    def close(self) -> None:
        pass


class ChildRunner:
    """A persistent ``python -m comparisons.worker`` answering one job per line (:class:`pbm.child.JsonLineChild`:
    the parent enforces the timeout, kills the child's whole process tree on a failure and starts a fresh
    one for the next job)."""

    def __init__(self, command: list[str] | None = None) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.child = JsonLineChild(command or [sys.executable, "-m", "comparisons.worker"], ENGINE_LIMITS, env=env)

    def close(self) -> None:
        self.child.close(grace_s=2.0)

    def run(self, job: dict[str, Any], timeout_s: float | None = None) -> dict[str, Any]:
        base = {"scenario": job["scenario"], "engine": job["engine"], "dt": job.get("dt"), "status": "failed",
                "params": job.get("overrides") or {}, "phases": {}}
        limits = replace(ENGINE_LIMITS, wall_s=timeout_s or ENGINE_LIMITS.wall_s)
        reply = self.child.request(job, limits)
        if reply.ok:
            if "pbm_error" in reply.value:
                raise PbmError(reply.value["pbm_error"])
            return reply.value
        return {**base, "reason": _reason(reply.outcome, timeout_s)}


#: what an engine's worker may use per job: trusted code, so only a (per-job) wall clock and generous
#: output caps (a record with a plotted trajectory is a few MB at most)
ENGINE_LIMITS = Limits(wall_s=1e9, cpu_s=None, stdout_bytes=256 << 20, stderr_bytes=64 << 20)


def _reason(out: Any, timeout_s: float | None) -> str:
    """Why a job got no record, in the words of the report's failed cells."""
    if out.timed_out:
        return f"timed out after {timeout_s:g} s"
    if out.garbage is not None:
        return f"engine process printed something other than a record: {out.garbage!r}"
    if out.overflow:
        return f"engine process {out.failure()}"
    rc = out.returncode
    if rc is not None and rc < 0:
        return f"engine process killed by {describe_signal(-rc)} (crash)"
    if rc is not None:
        return f"engine process exited with status {rc}: {stderr_tail(out.stderr) or 'no message'}"
    return f"engine process failed: {out.failure() or 'no answer'}"


_RUNNERS: dict[str, ChildRunner] = {}


def runner_for(engine: Any, isolate: bool) -> InProcessRunner | ChildRunner:
    """The persistent child of this process for installed engines (one for all: each start costs ≈ 1 s of
    imports), or one per student submission; or an in-process runner."""
    if not isolate or not isinstance(engine, str):
        return InProcessRunner()
    base = engine if engine.startswith("student:") else "engines"
    if base not in _RUNNERS:
        _close_with_this_process()
        _RUNNERS[base] = ChildRunner()
    return _RUNNERS[base]


def _close_with_this_process() -> None:
    """Have this process's children closed (and reaped) when it ends, a pool worker too: a
    multiprocessing worker leaves through ``os._exit``, which skips :mod:`atexit` but runs multiprocessing's
    own finalizers.  Reaped children count in the parent's ``RUSAGE_CHILDREN`` (the report's CPU seconds)
    and outlive nothing."""
    import multiprocessing.util

    if not _RUNNERS:
        multiprocessing.util.Finalize(None, close_runners, exitpriority=10)


def run_isolated(scenario: str, engine: str, dt: float | None = None, overrides: dict[str, Any] | None = None,
                 duration: float | None = None, timeout_s: float = 120.0, trajectories: bool = True) -> dict[str, Any]:
    """One case in a child process of its own (closed afterwards): a segfault, a hang or garbage is a
    failed record; bad input raises :class:`~pbm.errors.PbmError` as in this process."""
    runner = ChildRunner()
    try:
        return runner.run({"scenario": scenario, "engine": engine, "dt": dt, "overrides": overrides or {},
                           "duration": duration, "trajectory": "full" if trajectories else None}, timeout_s)
    finally:
        runner.close()


@atexit.register
def close_runners() -> None:
    """Stop every child this process started (each also exits by itself when its stdin closes)."""
    for r in list(_RUNNERS.values()):
        r.close()
    _RUNNERS.clear()


def main() -> None:
    """The child's loop: one job per stdin line, one record per line on the original stdout."""
    from pbm.protocol import to_jsonable

    from .run import run_job

    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        if not line.strip():
            continue
        job = json.loads(line)
        try:
            rec = run_job(job)
        except PbmError as exc:
            rec = {"pbm_error": str(exc)}
        out.write(json.dumps(to_jsonable(rec)) + "\n")
        out.flush()


if __name__ == "__main__":
    main()
