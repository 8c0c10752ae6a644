"""Grade many submissions: in parallel, resumably, writing every result as soon as it is known.

Output folder::

    OUT/results.json                    Gradescope results of the batch (see :func:`batch_results`)
    OUT/gradebook.csv                   one row per submission, one column per model, total
    OUT/index.html                      the gradebook as a page, linking every feedback page
    OUT/submissions/ID/feedback.html    the student's page
    OUT/submissions/ID/results.json     that submission's Gradescope results.json
    OUT/submissions/ID/result.json      the full report (with the fingerprint used to resume)

``ID`` is short, safe and unique (:func:`submission_ids`), whatever the submissions are called.  A submission
refused at admission (:mod:`grading.admission`) gets its own result, page and row saying why; the batch goes
on.  A submission whose ``result.json`` carries the same fingerprint (its files, the rubric, the grader's
version) is not graded again.  Each submission's files are written as soon as it is graded; the batch
files at most a second later (every :data:`FLUSH_EVERY_S`) and at the end, even of an interrupted batch,
so its outputs are consistent for what is done.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import tempfile
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pbm.errors import PbmError
from pbm.executor import run_all

from . import admission, gradebook, gradescope, neutral, sandbox, session
from .grade import failed_report, grade_submission, submission_fingerprint
from .plan import Plan

#: the batch files (gradebook.csv, results.json, index.html) are rewritten at most this often while a batch runs, s
FLUSH_EVERY_S = 1.0
#: the longest id: a folder name any file system takes, a readable gradebook cell
ID_CHARS = 48
_SAFE = frozenset(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-")


def _safe(name: bytes) -> str:
    """Letters, digits, '.', '_' and '-' only (any other byte: '_'), not starting with '.' or '-'."""
    out = bytes(b if b in _SAFE else 0x5F for b in name) or b"_"
    if out[:1] in (b".", b"-"):
        out = b"_" + out[1:]
    return out.decode("ascii")


def submission_ids(paths: list[str]) -> list[str]:
    """Ids that cannot collide, stable across reruns of the same batch, short enough for any file system.

    Each is the submission's name (file or folder, without ``.py``), with parent folders added while two are
    equal ignoring case and adding one tells more of them apart; then made safe (:func:`_safe`) and at most :data:`ID_CHARS` long.  Where that changed
    the name, or two ids are still equal ignoring case (a case-insensitive file system would give them one
    folder), eight hex digits of the sha256 of its absolute path are appended; the same path given twice gets
    ``-2``, ``-3``, ….
    """
    parts = [os.fsencode(os.path.abspath(p)).split(b"/")[1:] or [b""] for p in paths]

    def name(i: int, d: int) -> bytes:
        return b"-".join(parts[i][-d:]).removesuffix(b".py") or b"_"

    depth = [1] * len(paths)
    grew = True
    while grew:  # each group of names equal ignoring case grows a folder if that tells some of them apart
        grew = False
        groups: dict[bytes, list[int]] = {}
        for i in range(len(paths)):
            groups.setdefault(name(i, depth[i]).lower(), []).append(i)
        for members in groups.values():
            if len({tuple(parts[i]) for i in members}) < 2 or any(depth[i] >= len(parts[i]) for i in members):
                continue
            if len({name(i, depth[i] + 1).lower() for i in members}) > 1:
                for i in members:
                    depth[i] += 1
                grew = True
    names = [name(i, d) for i, d in enumerate(depth)]
    ids = []
    for pp, n in zip(parts, names):
        s = _safe(n)
        if s.encode() != n or len(s) > ID_CHARS:
            s = f"{s[:ID_CHARS - 9]}-{hashlib.sha256(b'/' + b'/'.join(pp)).hexdigest()[:8]}"
        ids.append(s)
    counts = Counter(s.lower() for s in ids)
    for i, pp in enumerate(parts):
        if counts[ids[i].lower()] > 1 and len(ids[i]) <= ID_CHARS - 9:
            ids[i] = f"{ids[i]}-{hashlib.sha256(b'/' + b'/'.join(pp)).hexdigest()[:8]}"
    seen: Counter[str] = Counter()
    for i, s in enumerate(ids):  # the same path twice (or a hash shared by chance): numbered in order
        seen[s.lower()] += 1
        if seen[s.lower()] > 1:
            ids[i] = f"{s}-{seen[s.lower()]}"
    return ids


def _write(path: Path, text: str) -> None:
    """Write atomically (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def grade_task(path: str, sub_id: str, plan: Plan, build_cache: str | None = None,
               display: str | None = None, isolation: str = "namespaces", private: tuple[str, ...] = ()) -> dict[str, Any]:
    """Worker entry point (top level, picklable)."""
    return grade_submission(path, sub_id, plan, html=True, build_cache=build_cache, display=display,
                            isolation=isolation, private=private)


@dataclass
class BatchSummary:
    out_dir: Path
    reports: list[dict[str, Any]]
    graded: int
    reused: int


def batch_results(reports: list[dict[str, Any]], plan: Plan) -> dict[str, Any]:
    """One submission: its Gradescope object itself.  Several: ``{"submissions": [{id, path, …}]}``,
    each entry a Gradescope object with the submission's id and path added."""
    objs = [gradescope.results_json(r, plan.rubric) for r in reports]
    if len(objs) == 1:
        return objs[0]
    return {"submissions": [{"id": r["id"], "path": r["path"], **o} for r, o in zip(reports, objs)]}


def _index_html(reports: list[dict[str, Any]], plan: Plan) -> str:
    import html as h

    from reports.theme import page

    models = gradebook.model_order(plan.rubric)
    head = "".join(f"<th class='num'>{h.escape(m)}</th>" for m in models)
    rows = []
    for r in reports:
        per = {m: 0.0 for m in models}
        for c in r["cases"]:
            per[c["model"]] += c["score"]
        cells = "".join(f"<td class='num'>{per[m]:.2f}</td>" for m in models)
        status = "ok" if not r.get("error") else h.escape(str(r["error"])[:100])
        rows.append(f"<tr><td><a href='submissions/{h.escape(r['id'])}/feedback.html'>{h.escape(r['id'])}</a></td>"
                    f"<td>{status}</td>{cells}<td class='num'>{r['score']:.2f}</td></tr>")
    modes = {r.get("isolation", {}).get("mode", "namespaces") for r in reports}
    warn = ("" if modes <= {"namespaces"} else
            f"<div class='card'><span class='badge fail'>not isolated</span> {h.escape(sandbox.describe('none'))}"
            "</div>")
    body = (f"<h1>Gradebook</h1><p class='note'>{h.escape(plan.rubric.title)}; maximum {plan.rubric.max_score():g}"
            f" points.</p>{warn}<table class='sortable'><thead><tr><th>submission</th><th>status</th>{head}"
            f"<th class='num'>total</th></tr></thead><tbody>{''.join(rows)}</tbody></table>")
    return page("Gradebook", body)


def _load_done(out: Path, sub_id: str, fp: str) -> dict[str, Any] | None:
    f = out / "submissions" / sub_id / "result.json"
    try:
        rep = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if rep.get("fingerprint") == fp and rep.get("complete") and (f.parent / "feedback.html").is_file():
        return rep
    return None


def grade_batch(paths: list[str], plan: Plan, out_dir: str | Path, executor: str = "process",
                workers: int | None = None, regrade: bool = False, build_cache: bool = True,
                on_done: Callable[[dict[str, Any], bool], None] | None = None,
                isolation: str = "namespaces") -> BatchSummary:
    """Grade ``paths`` (validated first: a missing path is a PbmError before anything runs).

    With ``build_cache``, successful C++ builds are kept in ``OUT/.build-cache`` by the hash of their
    sources and toolchain, so identical sources (a resubmission, a regrade) are compiled once.
    ``isolation``: ``"namespaces"`` fails closed (a PbmError naming the remedy) where this machine cannot
    make them; ``"none"`` accepts the risk, and every result, page and the gradebook say so.
    """
    sandbox.require(isolation)
    for p in paths:
        admission.exists(p)
    out = Path(out_dir)
    for p in paths:
        if Path(os.path.abspath(out)).is_relative_to(Path(os.path.abspath(p))) and Path(p).is_dir():
            raise PbmError(f"--out {out} lies inside the submission {p}; choose another folder")
    out.mkdir(parents=True, exist_ok=True)
    ids = submission_ids(paths)
    order = {i: k for k, i in enumerate(ids)}
    private = tuple(str(p) for p in (plan.rubric.path, os.path.abspath(out)) if p)
    with session.scope(), _terminated_as_interrupted():
        return _grade(paths, ids, order, plan, out, executor, workers, regrade, build_cache, on_done, isolation,
                      private)


@contextmanager
def _terminated_as_interrupted():
    """SIGTERM (a CI runner's timeout, ``kill``) unwinds the batch like Ctrl-C: the workers are stopped, the
    batch files written, the sandboxes and scratch folders removed (a no-op outside the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    before = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


def _grade(paths: list[str], ids: list[str], order: dict[str, int], plan: Plan, out: Path, executor: str,
           workers: int | None, regrade: bool, build_cache: bool,
           on_done: Callable[[dict[str, Any], bool], None] | None, isolation: str,
           private: tuple[str, ...]) -> BatchSummary:
    done: dict[str, dict[str, Any]] = {}
    todo = []
    for path, sub_id in zip(paths, ids):
        try:
            fp = submission_fingerprint(path, plan, isolation)
        except PbmError:  # gone since it was named: its own result will say so
            fp = None
        prev = None if regrade or fp is None else _load_done(out, sub_id, fp)
        if prev is not None:
            done[sub_id] = prev
            if on_done:
                on_done(prev, True)
        else:
            cache = str(Path(os.path.abspath(out)) / ".build-cache") if build_cache else None
            todo.append((sub_id, grade_task, (os.path.abspath(path), sub_id, plan, cache, path, isolation, private)))
    display = dict(zip(ids, paths))

    flushed = {"at": float("-inf"), "dirty": False}

    def flush(force: bool = False) -> None:
        """Rewrite the batch files — at most every FLUSH_EVERY_S (each rewrite costs this process, which shares
        the machine with the workers, time in proportion to the batch), and always at the end."""
        if not force and time.monotonic() - flushed["at"] < FLUSH_EVERY_S:
            flushed["dirty"] = True
            return
        reports = [done[i] for i in sorted(done, key=order.__getitem__)]
        _write(out / "gradebook.csv", gradebook.csv_text(reports, plan.rubric))
        _write(out / "results.json", json.dumps(batch_results(reports, plan), indent=1))
        _write(out / "index.html", _index_html(reports, plan))
        flushed.update(at=time.monotonic(), dirty=False)

    if done:
        flush(force=True)
    graded = 0
    try:
        graded = _collect(todo, executor, workers, plan, out, display, isolation, done, flush, on_done)
    finally:
        if flushed["dirty"] or not done:
            flush(force=True)
    reports = [done[i] for i in sorted(done, key=order.__getitem__)]
    return BatchSummary(out, reports, graded, len(paths) - graded)


def _collect(todo: list, executor: str, workers: int | None, plan: Plan, out: Path, display: dict[str, str],
             isolation: str, done: dict[str, dict[str, Any]], flush: Callable[[], None],
             on_done: Callable[[dict[str, Any], bool], None] | None) -> int:
    """Write each submission's files as its report arrives; how many were graded."""
    graded = 0
    for sub_id, value, error in run_all(todo, executor=executor, workers=workers):
        if error is not None:
            if isinstance(error, PbmError) and "Dask scheduler" in str(error):
                raise error
            report = failed_report(display[sub_id], sub_id, plan,
                                   f"the grader failed on this submission: {type(error).__name__}: {error}",
                                   isolation)
            report["complete"] = False
            report["traceback"] = neutral.text("".join(traceback.format_exception(error))[-4000:])
            page = None
        else:
            report = value
            report["path"] = neutral.name(display[sub_id])
            report["complete"] = True
            page = report.pop("html", None)
        sub_dir = out / "submissions" / sub_id
        if page is None:
            from .feedback import render

            page = render(report, plan)
        _write(sub_dir / "feedback.html", page)
        _write(sub_dir / "results.json", json.dumps(gradescope.results_json(report, plan.rubric), indent=1))
        _write(sub_dir / "result.json", json.dumps(report, indent=1, default=str))
        done[sub_id] = report
        graded += 1
        flush()
        if on_done:
            on_done(report, False)
    return graded
