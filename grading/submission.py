"""A student's submission: find it, build it, and have it answer requests inside the sandbox.

Three kinds (``docs/protocol.md``):

- a Python file defining ``run(request: dict) -> dict``, or a directory holding ``solution.py`` and
  any helper modules it imports;
- a directory with a ``Makefile`` (the course's C++): ``make`` is run once, in the sandbox, on a copy,
  and must produce ``bin/solution``;
- any other executable file: one process per request, the request as JSON on stdin, the response as
  JSON on stdout.

The grader reads a submission once (:func:`grading.admission.walk`: never following a link it controls,
within the rubric's admission limits) and works from that snapshot only: its kind, its fingerprint, the
copy its sandbox gets.  Every kind answers through one runner (:mod:`grading.child_runner`) started in the
submission's sandbox (:mod:`grading.sandbox`) and driven by :class:`pbm.child.JsonLineChild`: a Python
submission's requests all go to one interpreter, an executable is started by the runner once per request in
an emptied folder.  The grader enforces each request's wall-clock and CPU limit and the output caps from
outside; a request that breaks one costs its own answer, the runner is killed with everything it started,
and a fresh one (with a fresh uid) answers the rest.  What the runner says is not trusted (a submission can
write on its channel): every field is checked, and timings come from the grader's own clock.

:class:`SubmissionEngine` makes a submission an :class:`pbm.protocol.Implementation`, so
``pbm run SCENARIO --engine student:PATH`` works on it.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import os
import shutil
import sys
import time
from dataclasses import dataclass, field, replace
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from pbm import child, registry
from pbm.errors import PbmError
from pbm.protocol import Implementation, Request, Result, Unsupported

from . import admission, sandbox, session
from .admission import Kind, Snapshot
from .neutral import name as shown
from .protocol import ResponseError, decode, parse_response

EXECUTABLE = "bin/solution"  # what `make` must build in a C++ submission
#: the largest program a build may hand back, bytes
BINARY_BYTES = 64 << 20
#: a start (bwrap, the interpreter, importing the submission) may take this much beyond one request's limits
START_ALLOWANCE_S = 3.0


@dataclass(frozen=True)
class RunLimits:
    """The limits a submission runs under (the rubric's ``[limits]``)."""

    request: sandbox.Limits = field(default_factory=sandbox.Limits)
    submission_wall_s: float = 60.0  # all requests of one submission together
    build: sandbox.Limits = field(default_factory=lambda: sandbox.Limits(
        wall_s=120, cpu_s=120, memory_mb=2048, processes=64, output_bytes=1 << 20, file_bytes=256 << 20,
        disk_mb=512))
    admission: admission.Limits = field(default_factory=admission.Limits)


@dataclass
class Answer:
    """One request's answer: the decoded response, or why there is none."""

    response: Any = None
    error: str | None = None
    wall_s: float = 0.0


@dataclass(frozen=True)
class Located:
    path: Path  # what the user named
    kind: Kind
    entry: str  # the entry point inside it (the .py file, the Makefile, the executable)


def locate(path: str | os.PathLike, limits: admission.Limits = admission.Limits()) -> Located:
    """What kind of submission ``path`` is (one walk, keeping nothing); a missing, unrecognisable or refused
    one is a PbmError (for a student's own tools: ``pbm run``, the pytest plugin)."""
    snap = admission.walk(path, limits, keep=False)
    if snap.refused or snap.kind is None:
        raise PbmError(f"submission {shown(path)!r}: {snap.refused}")
    return Located(Path(path), snap.kind, snap.entry_name)


def resolve_isolation(isolation: str) -> str:
    """``"namespaces"`` or ``"none"``; ``"auto"`` (a student's own machine: ``pbm run``, the pytest plugin) is
    namespaces where this machine can make them."""
    if isolation == "auto":
        return "namespaces" if sandbox.backend() is not None else "none"
    if isolation not in sandbox.MODES:
        raise PbmError(f"unknown isolation {isolation!r} (use {' or '.join(sandbox.MODES)})")
    return isolation


@cache
def sandbox_python(isolation: str = "namespaces") -> str:
    """The system interpreter a sandboxed run can start (in namespaces only /usr is there; without them the
    grader's own may sit in a private home directory).  Standard library only: started with ``-I -S``."""
    mine = os.path.realpath(sys.executable)
    if isolation == "namespaces":
        candidates = [mine if mine.startswith("/usr/") else "", "/usr/bin/python3", "/usr/local/bin/python3"]
    else:
        candidates = [mine, getattr(sys, "_base_executable", ""), "/usr/bin/python3", "/usr/local/bin/python3",
                      shutil.which("python3") or ""]
    root = sandbox.new_root("pbm-probe-")
    try:
        jail = sandbox.Jail(root, sandbox.Limits(wall_s=10, cpu_s=10), isolation=isolation)
        for exe in dict.fromkeys(os.path.realpath(c) for c in candidates if c):
            check = "import base64, json, selectors, subprocess, sys; print(sys.version_info >= (3, 8))"
            out = jail.run([exe, "-I", "-S", "-c", check])
            if out.ok and out.stdout.strip() == b"True":
                return exe
    finally:
        sandbox.remove_tree(root)
    where = "under /usr (the sandbox shows only /usr)" if isolation == "namespaces" else "outside any private home"
    raise PbmError(f"no Python 3.8+ interpreter that the sandbox can run: install python3 {where}")


@cache
def toolchain() -> str:
    """The compiler and make versions a build depends on (part of the build cache's key)."""
    import subprocess

    out = []
    for tool in ("g++", "make"):
        try:
            out.append(subprocess.run([tool, "--version"], capture_output=True, text=True, timeout=10, check=False).stdout
                       .splitlines()[0])
        except (OSError, IndexError, subprocess.SubprocessError):
            out.append(f"{tool}: none")
    return " | ".join(out)


def _runner_source() -> bytes:
    return resources.files("grading").joinpath("child_runner.py").read_bytes()


class Submission:
    """A submission, read once, built at most once, answering requests under the sandbox.

    ``isolation``: ``"namespaces"`` (bubblewrap; a PbmError naming the remedy when this machine cannot make
    them), ``"none"`` (the risk accepted: uid, rlimits and outside limits only) or ``"auto"``.  ``private``:
    more of the grader's paths to cover should they lie where the sandbox can see (the rubric, ``--out``).
    ``snapshot``: the walk already made of it (:func:`grading.admission.walk`, keeping the files), else it is
    walked here.
    """

    def __init__(self, path: str | os.PathLike, limits: RunLimits | None = None,
                 build_cache: str | os.PathLike | None = None, isolation: str = "namespaces",
                 private: tuple[str, ...] = (), snapshot: Snapshot | None = None) -> None:
        self.limits = limits or RunLimits()
        self.snapshot = snapshot if snapshot is not None else admission.walk(path, self.limits.admission)
        self.build_cache = Path(build_cache) if build_cache is not None else None
        self.isolation = resolve_isolation(isolation)
        self.private = tuple(str(p) for p in private)
        self.build_cached = False
        self._binary: bytes | None = None
        self.build_error: str | None = None
        self.start_error: str | None = None  # it could not start at all (an import error, say)
        self.build_log: str = ""
        self._prepared = False

    @property
    def kind(self) -> Kind | None:
        return self.snapshot.kind

    # -- preparation --------------------------------------------------------------------------------
    def prepare(self) -> str | None:
        """Build (C++) or stage (executables) once; returns why it cannot run, or None."""
        if self._prepared:
            return self.build_error
        self._prepared = True
        if self.snapshot.refused:
            self.build_error = self.snapshot.refused
            return self.build_error
        sandbox.require(self.isolation)
        sandbox_python(self.isolation)
        if self.kind == "executable":
            self._binary = self.snapshot.entries[self.snapshot.entry].data
        elif self.kind == "make":
            cached = self._cache_entry()
            if cached is not None and (cached / "solution").is_file():
                self._binary = (cached / "solution").read_bytes()
                self.build_log = (cached / "build.log").read_text(encoding="utf-8", errors="replace")
                self.build_cached = True
            else:
                self.build_error = self._build()
                if self.build_error:
                    return self.build_error
                if cached is not None:
                    self._store(cached)
        return None

    def _cache_entry(self) -> Path | None:
        """Where a successful build of exactly these sources with this toolchain is kept (None: no cache)."""
        if self.build_cache is None:
            return None
        key = hashlib.sha256(f"{self.snapshot.digest}|{toolchain()}".encode()).hexdigest()[:40]
        return self.build_cache / key

    def _store(self, entry: Path) -> None:
        """Keep a successful build (atomically: concurrent workers may store the same entry)."""
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = entry.parent / f".tmp-{os.getpid()}-{entry.name}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(mode=0o700)
        (tmp / "solution").write_bytes(self._binary or b"")
        os.chmod(tmp / "solution", 0o555)
        (tmp / "build.log").write_text(self.build_log, encoding="utf-8")
        os.chmod(tmp, 0o755)
        try:
            os.rename(tmp, entry)
        except OSError:  # another worker stored it first
            shutil.rmtree(tmp, ignore_errors=True)

    def _build(self) -> str | None:
        """``make`` in the sandbox, on a copy in its ``/build/src`` (a tmpfs of ``disk_mb``); the program comes
        back through the runner's stdout (:func:`grading.child_runner.serve_build`), never by a path."""
        root = sandbox.new_root("pbm-build-")
        try:
            self.snapshot.materialise(root / "src")
            (root / "pbm" / "runner.py").write_bytes(_runner_source())
            lim = self.limits.build
            jail = sandbox.Jail(root, lim, isolation=self.isolation, cwd="/build", env={"MAKEFLAGS": ""},
                                private=self.private)
            out = jail.run([sandbox_python(self.isolation), "-I", "-S", jail.path("/pbm/runner.py"), "build",
                            jail.path("/build"), jail.path("/src"), str(BINARY_BYTES),
                            "1" if self.isolation == "namespaces" else "0"], stdout_bytes=BINARY_BYTES + 4096)
            self.build_log = out.stderr.decode("utf-8", "replace")[-4000:]
            head, _, data = out.stdout.partition(b"\n")
            try:
                info = child.loads(head) if head else None
            except ValueError:
                info = None
            info = info if isinstance(info, dict) else {}
            rc = info.get("make")
            if out.failure() or type(rc) is not int or rc != 0:
                why = out.failure() or (f"exited with status {rc}" if type(rc) is int else
                                        str(info.get("why") or "did not finish"))
                last = [ln for ln in self.build_log.splitlines() if "error" in ln.lower()][:1]
                return f"the build failed: make {why}" + (f"; first error: {last[0].strip()[:240]}" if last else "")
            if info.get("size") != len(data) or not data:
                return (f"the build succeeded but did not produce {EXECUTABLE} (the protocol's executable):"
                        f" {str(info.get('why') or 'nothing came back')[:200]}")
            self._binary = data
            return None
        finally:
            sandbox.remove_tree(root)

    def close(self) -> None:
        self._binary = None
        self._prepared = False

    # -- answering ------------------------------------------------------------------------------------
    def _stage(self, root: Path) -> tuple[list[str], int]:
        """Put the runner and the submission into a sandbox folder: the runner's command line and the size of
        the submission's copy."""
        (root / "pbm" / "runner.py").write_bytes(_runner_source())
        lim = self.limits.request
        jail_path = (lambda p: p) if self.isolation == "namespaces" else (lambda p: str(root / p.lstrip("/")))
        config = {"memory_mb": lim.memory_mb, "processes": lim.processes, "file_mb": lim.file_bytes >> 20,
                  "stdout_bytes": lim.output_bytes, "reap": self.isolation == "namespaces"}
        if self.kind == "python":  # the file, or solution.py with its helper modules: copied into /work at start
            self.snapshot.materialise(root / "src")
            config["src"] = jail_path("/src")
            mode, target, size = "python", self.snapshot.entry_name, self.snapshot.size
        else:
            (root / "pbm" / "solution").write_bytes(self._binary or b"")
            os.chmod(root / "pbm" / "solution", 0o555)
            mode, target, size = "exec", jail_path("/pbm/solution"), 0
        return [sandbox_python(self.isolation), "-I", "-S", jail_path("/pbm/runner.py"), mode, target,
                json.dumps(config)], size

    def answer(self, requests: list[Request]) -> list[Answer]:
        """One Answer per request, in order; never raises for what the submission does."""
        why = self.prepare()
        if why:
            return [Answer(error=why) for _ in requests]
        deadline = time.monotonic() + self.limits.submission_wall_s
        lim = self.limits.request
        root = sandbox.new_root()
        answers: list[Answer] = []
        try:
            argv, size = self._stage(root)
            jail = sandbox.Jail(root, lim, isolation=self.isolation, private=self.private, src_bytes=size,
                                cpu_backstop_s=self.limits.submission_wall_s + START_ALLOWANCE_S)
            start = replace(lim, wall_s=lim.wall_s + START_ALLOWANCE_S, cpu_s=lim.cpu_s + START_ALLOWANCE_S)
            # an executable's answer comes back base64-encoded in the runner's line: 4/3 of its cap
            cap = lim.output_bytes if self.kind == "python" else lim.output_bytes * 4 // 3 + 4096
            runner = child.JsonLineChild(argv, lim.child(cap), start_limits=start.child(cap), hello=_hello,
                                         launch=jail.launch)
            try:
                for i, request in enumerate(requests):
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        answers += [self._budget_error()] * (len(requests) - i)
                        break
                    this = lim.child(cap) if remaining >= lim.wall_s else replace(lim.child(cap), wall_s=remaining)
                    reply = runner.request({"i": i, "request": request.to_json()}, this)
                    if reply.ok and reply.value.get("i") != i:  # a line left from an earlier request (one the
                        runner.kill()  # submission wrote itself): out of step; a fresh runner is asked again
                        reply = runner.request({"i": i, "request": request.to_json()}, this)
                    if reply.start_failed:  # it cannot start (an import error, say): every answer says so
                        answers += [Answer(error=reply.failure)] * (len(requests) - i)
                        if i == 0:
                            self.start_error = reply.failure
                        break
                    answers.append(self._to_answer(i, reply))
            finally:
                runner.close(grace_s=0.2)
        finally:
            sandbox.remove_tree(root)
        return answers

    def _budget_error(self) -> Answer:
        return Answer(error=f"not run: the submission used up its total time budget of"
                            f" {self.limits.submission_wall_s:g} s on earlier requests")

    def _to_answer(self, i: int, reply: child.Reply) -> Answer:
        """The runner's reply as an Answer.  Nothing in it is trusted (the submission may have written it):
        each field must have its type, and the time is the grader's own measure of the request."""
        out = reply.outcome
        wall = out.wall_s
        if not reply.ok:
            return Answer(error=reply.failure, wall_s=wall)
        msg = reply.value
        if type(msg.get("i")) is not int or msg["i"] != i:
            return Answer(error="the sandbox's runner answered out of turn", wall_s=wall)
        if "error" in msg:
            return Answer(error=str(msg["error"])[:500], wall_s=wall)
        if self.kind == "python":
            return Answer(response=msg.get("response"), wall_s=wall)
        rc, overflow, encoded = msg.get("returncode"), msg.get("overflow"), msg.get("stdout", "")
        if not (isinstance(encoded, str) and (rc is None or type(rc) is int and -256 < rc < 256)
                and overflow in (None, "stdout")):
            return Answer(error="the sandbox's runner sent an unreadable answer", wall_s=wall)
        try:
            stdout = base64.b64decode(encoded, validate=True)
        except (binascii.Error, ValueError):
            return Answer(error="the sandbox's runner sent an unreadable answer", wall_s=wall)
        run = child.Outcome(stdout=stdout, stderr=out.stderr, returncode=rc, wall_s=wall,
                            cpu_s=out.cpu_s, overflow=overflow, limits=out.limits)
        if run.overflow:
            run.limits = replace(out.limits, stdout_bytes=self.limits.request.output_bytes)
        failure = run.failure()
        if failure:
            return Answer(error=failure, wall_s=wall)
        try:
            return Answer(response=decode(stdout), wall_s=wall)
        except ResponseError as exc:
            return Answer(error=str(exc), wall_s=wall)


_UNISOLATED_NOTE = "ran without the sandbox's namespaces (bubblewrap cannot make them on this machine)"


def _hello(msg: dict) -> str | None:
    """The runner's first line: ready, or why the submission cannot serve (all its answers say so)."""
    if msg.get("ready") is True:
        return None
    if "fatal" in msg:
        return str(msg["fatal"])[:500]
    return "the sandbox's runner did not start properly"


def process_build_cache() -> Path:
    """A build cache private to this grader (in its session's scratch folder, removed with it): repeated
    engines on one C++ submission, as a report's sweep creates them, compile it once."""
    return session.current().cache_folder()


class SubmissionEngine(Implementation):
    """A submission as a harness engine (``student:PATH``).

    Made by ``pbm run --engine student:PATH`` and the pytest plugin (a student's own code on their own
    machine), it uses the sandbox's namespaces where the machine can make them (``isolation="auto"``) and
    says so in each result's notes where it cannot; ``pbm grade`` passes ``isolation="namespaces"``.
    """

    name = "student"
    VARIANTS = "any"  # student:PATH — the variant is the submission's path (pbm.registry.ANY)

    def __init__(self, path: str, limits: RunLimits | None = None,
                 build_cache: str | os.PathLike | None = None, isolation: str = "auto",
                 private: tuple[str, ...] = (), snapshot: Snapshot | None = None) -> None:
        super().__init__(None)
        self.submission = Submission(path, limits, build_cache if build_cache is not None else process_build_cache(),
                                     isolation=isolation, private=private, snapshot=snapshot)
        self.path = path
        self._unsupported: dict[str, str] = {}
        self._version: str | None = None

    @property
    def label(self) -> str:
        return f"student:{self.path}"

    def version(self) -> str:
        if self._version is None:
            self._version = (f"submission {shown(os.path.basename(self.path))} ({self.submission.kind},"
                             f" sha256 {self.submission.snapshot.digest[:12]})")
        return self._version

    def supports(self, model: str, scenario: str | None = None) -> str | None:
        if model not in registry.models():
            return f"the submission protocol has no {model} model"
        return self._unsupported.get(model)

    def run(self, request: Request) -> Result:
        """One request; a failure of the submission raises (the runner records it as the case's reason)."""
        out = self.run_many([request])[0]
        if isinstance(out, BaseException):
            raise out
        return out

    def run_many(self, requests: list[Request]) -> list[Result | BaseException]:
        """Answer several requests in one go (one runner in one sandbox); failures are returned, one per
        request, not raised."""
        return [self.to_result(r, a) for r, a in zip(requests, self.submission.answer(requests))]

    def to_result(self, request: Request, ans: Answer) -> Result | BaseException:
        if ans.error is not None:
            return ResponseError(ans.error)
        try:
            result = parse_response(request, ans.response, engine=self.label)
        except Unsupported as exc:
            self._unsupported[request.model] = str(exc)
            return exc
        except ResponseError as exc:
            return exc
        result.engine_version = self.version()
        result.wall_s = ans.wall_s
        if self.submission.isolation == "none":
            result.notes = [*(result.notes or []), _UNISOLATED_NOTE]
        return result
