"""The tiny program that runs a Python submission inside the sandbox (standard library only).

The grader copies this file and the submission into a fresh directory and starts
``python -I -S _pbm_runner.py``; on stdin it sends ``{"module": FILE, "requests": [...],
"cpu_s": s, "wall_s": s}``.  The runner imports FILE, calls ``run(request)`` for each request in turn
and writes one line per request on the protocol channel (the original stdout):
``{"i": k, "response": {...}}`` or ``{"i": k, "error": "..."}``, or a single ``{"fatal": "..."}``
if the module cannot be imported.  The submission's own prints go to stderr.  Each request gets its
own CPU and wall-clock timer (``setitimer``); the grader enforces outer limits on the whole child.
"""

import errno
import json
import os
import signal
import sys
import time
import traceback


class LimitExceeded(BaseException):
    """Raised inside the submission's code when a per-request timer fires (not an Exception, so a
    student's ``except Exception`` does not swallow it)."""


def _on_timer(signum, frame):
    if signum == signal.SIGPROF:
        raise LimitExceeded("cpu")
    raise LimitExceeded("wall")


def _where(tb, module_file):
    """' (solution.py, line 42, in run_particle)' for the innermost frame in the submission."""
    frames = [f for f in traceback.extract_tb(tb) if os.path.basename(f.filename) == module_file]
    if not frames:
        return ""
    f = frames[-1]
    return f" ({module_file}, line {f.lineno}, in {f.name})"


def _describe(exc, limits, module_file):
    if isinstance(exc, LimitExceeded):
        if exc.args and exc.args[0] == "cpu":
            return f"exceeded the CPU time limit of {limits['cpu_s']:g} s per request"
        return f"timed out: no answer within {limits['wall_s']:g} s (wall clock) per request"
    where = _where(exc.__traceback__, module_file)
    if isinstance(exc, MemoryError):
        return f"ran out of memory (MemoryError at the sandbox's limit of {limits['memory_mb']} MiB)" + where
    msg = str(exc).strip().splitlines()[0][:300] if str(exc).strip() else ""
    text = f"{type(exc).__name__}: {msg}".rstrip(": ")
    hint = {errno.EAGAIN: f"hit the sandbox's process limit ({limits['processes']} processes)",
            errno.EFBIG: f"hit the sandbox's file size limit ({limits['file_mb']} MiB)",
            errno.ENETUNREACH: "the sandbox has no network", errno.EACCES: "the sandbox may not touch that file",
            errno.EROFS: "the sandbox may not touch that file"}.get(getattr(exc, "errno", None))
    return (f"{hint}: {text}" if hint and isinstance(exc, OSError) else text) + where


def _arm(limits):
    signal.setitimer(signal.ITIMER_PROF, float(limits["cpu_s"]))
    signal.setitimer(signal.ITIMER_REAL, float(limits["wall_s"]))


def _disarm():
    signal.setitimer(signal.ITIMER_PROF, 0)
    signal.setitimer(signal.ITIMER_REAL, 0)


def main():
    job = json.loads(sys.stdin.buffer.read().decode("utf-8"))
    proto = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)  # anything the submission prints goes to stderr, never onto the protocol channel
    main_pid = os.getpid()
    module_file = os.path.basename(job["module"])
    limits = {k: job[k] for k in ("cpu_s", "wall_s", "memory_mb", "processes", "file_mb")}
    signal.signal(signal.SIGPROF, _on_timer)
    signal.signal(signal.SIGALRM, _on_timer)

    def emit(obj):
        if os.getpid() != main_pid:  # a fork of the submission must not speak for it
            os._exit(0)
        proto.write(json.dumps(obj, allow_nan=True) + "\n")
        proto.flush()

    sys.path.insert(0, os.getcwd())
    try:
        import importlib.util

        spec = importlib.util.spec_from_file_location("submission", job["module"])
        module = importlib.util.module_from_spec(spec)
        sys.modules["submission"] = module
        _arm(limits)
        try:
            spec.loader.exec_module(module)
        finally:
            _disarm()
        run = getattr(module, "run", None)
        if not callable(run):
            emit({"fatal": f"{module_file} defines no function run(request)"})
            return
    except BaseException as exc:  # noqa: BLE001 - any failure to import is reported, not raised
        if os.getpid() != main_pid:
            os._exit(0)
        emit({"fatal": f"importing {module_file} failed: {_describe(exc, limits, module_file)}"})
        return

    for i, request in enumerate(job["requests"]):
        t0 = time.perf_counter()
        try:
            _arm(limits)
            try:
                response = run(request)
            finally:
                _disarm()
            if os.getpid() != main_pid:
                os._exit(0)
            try:
                text = json.dumps(response, allow_nan=True)
            except (TypeError, ValueError) as exc:
                emit({"i": i, "error": f"run() returned something that is not JSON data: {exc}"})
                continue
            proto.write('{"i": %d, "wall_s": %.6f, "response": %s}\n' % (i, time.perf_counter() - t0, text))
            proto.flush()
        except NotImplementedError as exc:
            emit({"i": i, "response": {"error": f"not implemented{': ' + str(exc) if str(exc) else ''}"}})
        except BaseException as exc:  # noqa: BLE001 - the submission's failure is the answer
            if os.getpid() != main_pid:
                os._exit(0)
            if isinstance(exc, (KeyboardInterrupt, SystemExit)) and not isinstance(exc, LimitExceeded):
                emit({"i": i, "error": f"run() raised {type(exc).__name__} (it must return a dict)"})
                continue
            emit({"i": i, "error": _describe(exc, limits, module_file)})


if __name__ == "__main__":
    main()
