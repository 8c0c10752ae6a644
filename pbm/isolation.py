"""Run one case in a child process, so an engine that segfaults, hangs or leaks cannot take the
batch down with it.

:func:`run_isolated` starts ``python -m pbm.isolation``, sends the case as JSON on stdin and reads one
record as JSON from stdout.  A child that dies (signal, non-zero exit), prints something that is not
a record, or runs past ``timeout_s`` yields a record with ``status: failed`` and the reason; the
caller's process is never at risk.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from typing import Any

from .errors import PbmError


def run_isolated(scenario: str, engine: str, dt: float | None = None, overrides: dict[str, Any] | None = None,
                 duration: float | None = None, timeout_s: float = 120.0, trajectories: bool = True) -> dict[str, Any]:
    case = {"scenario": scenario, "engine": engine, "dt": dt, "overrides": overrides or {}, "duration": duration,
            "trajectories": trajectories}
    base = {"scenario": scenario, "engine": engine, "dt": dt, "status": "failed", "params": overrides or {}}
    try:
        proc = subprocess.run([sys.executable, "-m", "pbm.isolation"], input=json.dumps(case), capture_output=True,
                              text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {**base, "reason": f"timed out after {timeout_s:g} s"}
    if proc.returncode < 0:
        name = signal.Signals(-proc.returncode).name
        return {**base, "reason": f"engine process killed by {name} (crash)"}
    last = (proc.stderr.strip().splitlines() or [""])[-1]
    if proc.returncode == 2 and last.startswith("pbm: error: "):  # bad input, reported by _child
        raise PbmError(last.removeprefix("pbm: error: "))
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        return {**base, "reason": f"engine process exited with status {proc.returncode}: {tail}"}
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return {**base, "reason": "engine process printed no record"}


def _child() -> None:
    from .runner import run_case

    case = json.loads(sys.stdin.read())
    try:
        rec = run_case(case["scenario"], case["engine"], dt=case["dt"], overrides=case["overrides"],
                       duration=case["duration"], trajectories=case["trajectories"])
    except PbmError as exc:
        print(f"pbm: error: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.stdout.write("\n" + json.dumps(rec) + "\n")


if __name__ == "__main__":
    _child()
