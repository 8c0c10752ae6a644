"""Where independent work runs: in this process, in local processes, or on a Dask cluster.

The report's sweeps and the grader's batches both go through :func:`run_all`, so one option picks
the executor everywhere:

- ``serial`` — in this process (debugging, tests);
- ``process`` — a local process pool of ``workers`` processes (default: all cores);
- ``dask://HOST:PORT`` — an existing dask.distributed scheduler; each task is submitted as it is.

Tasks are ``(key, fn, args)`` with ``fn`` a picklable top-level function.  Results are yielded as
they complete, so a caller can write each one down before the next arrives; a task that raises
yields the exception instead of a value, and the rest go on.

**Nothing outlives the caller.**  A local worker dies with the process that started it, however that one
ends: each asks the kernel for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``, set first thing, then
the parent checked to be still there), and leaves Ctrl-C to the parent (which stops every worker when the
run is abandoned — an exception, Ctrl-C, SIGTERM turned into an exit — rather than waiting for their tasks).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from functools import cache
from typing import Any

from .errors import PbmError

Task = tuple[Any, Callable[..., Any], tuple]


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def parse_executor(spec: str) -> tuple[str, str | None]:
    """('serial' | 'process' | 'dask', address or None); a bad spec is a PbmError."""
    if spec in ("serial", "process"):
        return spec, None
    if spec.startswith("dask://"):
        addr = spec.removeprefix("dask://")
        host, _, port = addr.rpartition(":")
        if not host or not port.isdigit():
            raise PbmError(f"--executor dask://HOST:PORT needs a host and a port, got {spec!r}")
        return "dask", f"tcp://{addr}"
    raise PbmError(f"unknown executor {spec!r} (use serial, process or dask://HOST:PORT)")


PR_SET_PDEATHSIG = 1


@cache
def prctl() -> Callable[..., int] | None:
    """libc's prctl (loaded in the parent: a child calls it between fork and exec), or None off Linux."""
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return None


def die_with_parent(parent: int, leave_ctrl_c: bool = True) -> None:
    """In a child process: SIGKILL when ``parent`` (its parent) dies; it exits at once if that happened
    already.  ``leave_ctrl_c``: SIGINT is ignored (the parent handles Ctrl-C and stops its children).
    After a change of uid (which clears the setting), call it again."""
    if leave_ctrl_c:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    call = prctl()
    if call is not None:
        call(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)


def run_all(tasks: Iterable[Task], executor: str = "process", workers: int | None = None,
            max_pending: int | None = None) -> Iterator[tuple[Any, Any, BaseException | None]]:
    """Run tasks and yield ``(key, value, error)`` as each completes (error is None on success)."""
    kind, address = parse_executor(executor)
    tasks = list(tasks)
    if kind == "serial" or (kind == "process" and (workers or default_workers()) == 1) or len(tasks) <= 1:
        for key, fn, args in tasks:
            try:
                yield key, fn(*args), None
            except Exception as exc:  # noqa: BLE001 - reported to the caller, the batch goes on
                yield key, None, exc
        return
    if kind == "dask":
        yield from _run_dask(tasks, address)
        return
    n = workers or default_workers()
    limit = max_pending or 4 * n
    pool = ProcessPoolExecutor(max_workers=n, initializer=die_with_parent, initargs=(os.getpid(),))
    try:
        pending: dict = {}
        it = iter(tasks)
        for key, fn, args in it:
            pending[pool.submit(fn, *args)] = key
            if len(pending) >= limit:
                break
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                key = pending.pop(fut)
                exc = fut.exception()
                yield key, (None if exc else fut.result()), exc
                nxt = next(it, None)
                if nxt is not None:
                    pending[pool.submit(nxt[1], *nxt[2])] = nxt[0]
    except BaseException:  # abandoned (an error, Ctrl-C, SIGTERM, the caller stopped iterating): stop the workers
        kill = getattr(pool, "kill_workers", None)  # Python 3.14
        if kill is not None:
            kill()
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(tasks: list[Task], address: str) -> Iterator[tuple[Any, Any, BaseException | None]]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise PbmError(f"the dask executor needs dask.distributed: {exc}") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise PbmError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = {client.submit(fn, *args, pure=False): key for key, fn, args in tasks}
        for fut in as_completed(futures):
            key = futures[fut]
            if fut.status == "error":
                yield key, None, fut.exception()
            else:
                yield key, fut.result(), None
    finally:
        client.close()
