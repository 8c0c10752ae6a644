"""What the grader reads of a submission (grading.admission), the ids it gives submissions (grading.batch),
what it shows of their text (grading.neutral) and how it parses their answers (pbm.child.loads) — each
checked as a rule over generated cases, against an independent computation: the kernel's own resolution of
links, json.loads, a recursive depth."""

from __future__ import annotations

import json
import os
import random
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from grading import admission, neutral
from grading.admission import Limits, walk
from grading.batch import ID_CHARS, submission_ids
from pbm import child

ROOT = Path(__file__).resolve().parent.parent
SAFE_ID = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-")


def _inside(path: str, root: Path) -> bool:
    return path == str(root) or path.startswith(str(root) + "/")


# -- links: kept exactly when the kernel resolves them inside ------------------------------------------------

NAMES = ["a", "b", "c", "sub", "x.py"]


@st.composite
def trees(draw):
    """A small tree of folders, files and links whose targets are inside, outside (a marked file, /etc),
    absolute, relative through '..', dangling or loops."""
    entries = []
    for _ in range(draw(st.integers(1, 12))):
        depth = draw(st.integers(0, 2))
        rel = "/".join(draw(st.sampled_from(NAMES)) for _ in range(depth + 1))
        kind = draw(st.sampled_from(["file", "dir", "link", "link"]))
        target = None
        if kind == "link":
            target = draw(st.one_of(
                st.sampled_from(["../outside/secret.txt", "/etc/passwd", "{root}/a", "{root}/../outside/secret.txt",
                                 ".", "..", "missing", "{parent}/outside"]),
                st.lists(st.sampled_from([*NAMES, "..", "."]), min_size=1, max_size=4).map("/".join)))
        entries.append((rel, kind, target))
    return entries


def build(tmp: Path, entries) -> Path:
    outside = tmp / "outside"
    outside.mkdir(exist_ok=True)
    (outside / "secret.txt").write_text("OUTSIDE-SECRET")
    root = tmp / "sub"
    root.mkdir()
    (root / "Makefile").write_text("all:\n")  # a C++ submission, whatever else it holds
    for rel, kind, target in entries:
        p = root / rel
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            if kind == "file":
                p.write_text(f"content of {rel}")
            elif kind == "dir":
                p.mkdir()
            else:
                p.symlink_to(target.format(root=root, parent=tmp))
        except OSError:  # a path through a file or a link: that entry is simply not made
            continue
    return root


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(entries=trees())
def test_a_link_is_kept_exactly_when_the_kernel_resolves_it_inside_and_nothing_outside_is_read(tmp_path_factory,
                                                                                              entries):
    tmp = tmp_path_factory.mktemp("tree")
    root = build(tmp, entries)
    snap = walk(root)
    kept = {os.fsdecode(rel) for rel, e in snap.entries.items() if e.kind == "link"}
    left = {os.fsdecode(rel) for rel, _ in snap.left_out}
    links = set()
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            if p.is_symlink():
                links.add(str(p.relative_to(root)))
    # the kernel's answer: where the link leads, and that it exists
    inside = {rel for rel in links if _inside(os.path.realpath(root / rel), root) and os.path.exists(root / rel)}
    assert kept == inside - left  # (a link into something itself left out goes too)
    assert not (links - inside) & kept
    assert all(rel in left for rel in links - inside)
    copy = tmp / "copy"
    snap.materialise(copy)
    for dirpath, dirs, files in os.walk(copy):
        for name in dirs + files:
            p = Path(dirpath) / name
            if p.is_symlink():
                assert _inside(os.path.realpath(p), copy) and p.exists(), p  # a kept link stays inside the copy
            elif p.is_file():
                assert "OUTSIDE-SECRET" not in p.read_text(errors="replace")
                assert p.read_bytes() == (root / p.relative_to(copy)).read_bytes()
    assert all(e.data != b"OUTSIDE-SECRET" for e in snap.entries.values())


def test_a_link_into_the_course_examples_brings_that_file(tmp_path):
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("from lecture import run\n")
    (sub / "lecture.py").symlink_to(ROOT / "examples/python/solution.py")
    (sub / "examples").symlink_to(ROOT / "examples")  # a folder of them: not a file
    snap = walk(sub)
    assert snap.entries[b"lecture.py"].data == (ROOT / "examples/python/solution.py").read_bytes()
    assert [p for p, _ in snap.left_out] == [b"examples"]


def test_hard_links_pipes_and_devices_are_left_out_and_never_block(tmp_path):
    outside = tmp_path / "staff.py"
    outside.write_text("STAFF")
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("x = 1\n")
    os.link(outside, sub / "stolen.py")  # a name outside the submission: left out
    os.link(sub / "solution.py", sub / "again.py")  # both names inside: kept
    os.mkfifo(sub / "pipe")
    if os.geteuid() == 0:
        os.mknod(sub / "null", 0o666 | 0o020000, os.makedev(1, 3))
    result: dict = {}
    t = threading.Thread(target=lambda: result.update(snap=walk(sub)))
    t.start()
    t.join(10)
    assert not t.is_alive(), "a named pipe held the walk"
    snap = result["snap"]
    left = dict(snap.left_out)
    assert "hard link" in left[b"stolen.py"] and "named pipe" in left[b"pipe"]
    assert os.geteuid() != 0 or "device" in left[b"null"]
    assert snap.entries[b"again.py"].data == b"x = 1\n"


def test_a_file_swapped_for_a_link_while_it_is_read_is_never_followed(tmp_path):
    """TOCTOU: a thread swaps a file for a link to a file outside, as fast as it can, while the grader walks."""
    secret = tmp_path / "secret"
    secret.write_text("OUTSIDE-SECRET")
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("x = 1\n")
    target = sub / "data.txt"
    stop = threading.Event()

    def swap() -> None:
        while not stop.is_set():
            for make in (lambda: target.write_text("mine"), lambda: target.symlink_to(secret)):
                try:
                    make()
                except FileExistsError:
                    pass
                try:
                    os.unlink(target)
                except FileNotFoundError:
                    pass

    t = threading.Thread(target=swap, daemon=True)
    t.start()
    try:
        for _ in range(300):
            e = walk(sub).entries.get(b"data.txt")
            assert e is None or (e.kind == "file" and e.data in (b"", b"mine")), e
    finally:
        stop.set()
        t.join()


# -- the admission limits: exact at the boundary, and nothing read beyond them ---------------------------------

def test_the_file_count_limit_is_exact(tmp_path):
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("")
    for i in range(9):
        (sub / f"f{i}").write_text("")
    assert walk(sub, Limits(files=10)).refused is None
    (sub / "f9").write_text("")
    assert "more than 10 files" in walk(sub, Limits(files=10)).refused


def test_no_byte_is_read_beyond_the_size_limit(tmp_path, monkeypatch):
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("x")
    (sub / "big.bin").write_bytes(b"\0" * (3 << 20))
    read = []
    real = os.read
    monkeypatch.setattr(admission.os, "read", lambda fd, n: read.append(n) or real(fd, n))
    snap = walk(sub, Limits(total_bytes=2 << 20))
    assert "more than 2 MiB" in snap.refused and "big.bin alone is 3 MiB" in snap.refused
    assert sum(read) <= 2 << 20  # refused from its size, before a byte of it was read
    with open(sub / "sparse", "wb") as f:
        f.truncate(1 << 40)
    t0 = time.monotonic()
    assert "1 TiB" in walk(sub).refused and time.monotonic() - t0 < 1


def test_names_and_paths_beyond_their_limits_are_refused(tmp_path):
    sub = tmp_path / "s"
    (sub / ("d" * 30) / ("e" * 30)).mkdir(parents=True)
    (sub / "solution.py").write_text("")
    assert walk(sub, Limits(path_bytes=64)).refused is None
    assert "path is longer than 50 bytes" in walk(sub, Limits(path_bytes=50)).refused
    assert "name is longer than 20 bytes" in walk(sub, Limits(name_bytes=20)).refused


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=st.lists(st.binary(min_size=1, max_size=40).filter(lambda b: b"/" not in b and b"\0" not in b
                                                                 and b not in (b".", b"..")),
                      min_size=1, max_size=6, unique=True))
def test_any_bytes_in_a_name_are_read_copied_and_shown(tmp_path_factory, names):
    tmp = tmp_path_factory.mktemp("names")
    sub = tmp / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("")
    made = []
    for n in names:
        try:
            with open(os.path.join(os.fsencode(sub), n), "wb") as f:
                f.write(n)
            made.append(n)
        except OSError:  # the file system's own limits
            continue
    snap = walk(sub)
    assert snap.refused is None
    for n in made:
        if not n.endswith((b".o", b".pyc")) and n not in admission.SKIP_DIRS:
            assert snap.entries[n].data == n
    snap.materialise(tmp / "copy")
    for n in made:
        if n in snap.entries:
            with open(os.path.join(os.fsencode(tmp / "copy"), n), "rb") as f:
                assert f.read() == n
    assert all(neutral.name(rel).isprintable() for rel in snap.entries)
    assert walk(sub, keep=False).digest == snap.digest


def test_the_digest_is_the_content(tmp_path):
    sub = tmp_path / "s"
    sub.mkdir()
    (sub / "solution.py").write_text("x = 1\n")
    first = walk(sub).digest
    assert walk(sub).digest == first == walk(sub, keep=False).digest
    (sub / "solution.py").write_text("x = 2\n")
    assert walk(sub).digest != first


# -- ids ---------------------------------------------------------------------------------------------------

#: names as the system gives them: any bytes (argv and listings decode them with surrogateescape)
names_st = st.lists(st.tuples(st.sampled_from(["sec1", "sec2", "Sec1"]),
                              st.one_of(st.binary(min_size=1, max_size=300), st.text(min_size=1).map(os.fsencode))
                              .filter(lambda b: b"/" not in b and b"\0" not in b and b not in (b".", b".."))
                              .map(os.fsdecode)), min_size=1, max_size=12)


@settings(max_examples=200, deadline=None)
@given(names=names_st)
def test_ids_never_collide_are_safe_short_and_stable(names):
    paths = [f"/class/{folder}/{name}" for folder, name in names]
    ids = submission_ids(paths)
    assert len({i.lower() for i in ids}) == len(ids)  # not even on a case-insensitive file system
    assert all(set(i) <= SAFE_ID and i[0] not in ".-" and 0 < len(i) <= ID_CHARS + 3 for i in ids)
    assert submission_ids(paths) == ids  # the same batch again: the same ids
    if len(set(paths)) == len(paths):  # reordered: each path keeps its id
        order = list(range(len(paths)))
        random.Random(len(paths)).shuffle(order)
        assert submission_ids([paths[k] for k in order]) == [ids[k] for k in order]


def test_readable_ids_stay_as_they_were():
    assert submission_ids(["subs/victim", "examples/python/solution.py", "examples/cpp/solution"]) == [
        "victim", "python-solution", "cpp-solution"]
    ids = submission_ids(["x/a b.py", "x/a_b.py"])
    assert ids[1] == "a_b" and ids[0].startswith("a_b-") and ids[0] != ids[1]


# -- what is shown of a submission's text -------------------------------------------------------------------

@given(st.one_of(st.text(), st.tuples(st.sampled_from(["", " ", "\t", "\r", "\n"]),
                                      st.sampled_from(list("=+-@＝＋－＠")), st.text()).map("".join)))
@example("=HYPERLINK(\"http://x\")")
@example("\x1b]52;c;cHdu\x07")
@example("a\u202eb")
@example("caf\udce9")
def test_shown_text_is_printable_and_no_cell_is_a_formula(s):
    assert all(c.isprintable() or c in "\n\t" for c in neutral.text(s))
    assert neutral.one_line(s).isprintable()
    cell = neutral.csv_cell(s)
    assert cell.isprintable() and cell[:1] not in neutral.FORMULA_START
    assert cell.lstrip()[:1] not in ("=", "+", "-", "@")
    if s.isprintable() and s.lstrip()[:1] not in "=+-@＝＋－＠" and s[:1]:
        assert cell == s  # a harmless text is left as it is


# -- answers parsed with limits -----------------------------------------------------------------------------

json_values = st.recursive(st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False), st.integers(-10**30, 10**30),
                                     st.text(alphabet="[]{}\"\\ab,:0123456789")),
                           lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                   st.dictionaries(st.text(max_size=3), inner, max_size=3)),
                           max_leaves=30)


def depth(x) -> int:
    if isinstance(x, list):
        return 1 + max((depth(v) for v in x), default=0)
    if isinstance(x, dict):
        return 1 + max((depth(v) for v in x.values()), default=0)
    return 0


@settings(max_examples=300, deadline=None)
@given(value=json_values)
def test_answers_within_the_limits_parse_as_json_does_and_deeper_ones_are_refused(value):
    text = json.dumps(value)
    d = depth(value)
    for limit in (max(d, 1), d + 1):
        assert child.loads(text, max_depth=limit) == json.loads(text)
    if d >= 2:
        with pytest.raises(child.TooLarge, match="nested more than"):
            child.loads(text, max_depth=d - 1)


def test_long_numbers_and_deep_nests_are_refused_with_a_reason():
    with pytest.raises(child.TooLarge, match="an integer of more than 300 digits"):
        child.loads(b"[" + b"9" * 301 + b"]")  # more than a double holds: float() of it overflows
    with pytest.raises(child.TooLarge, match="an integer of more than 300 digits"):
        child.loads(b'{"x": [' + b"1" * 10**6 + b"]}")
    assert child.loads(b'["' + b"1" * 1000 + b'"]') == ["1" * 1000]  # a string is not a number
    assert child.loads(b"[" + b"9" * 300 + b"]") == [int("9" * 300)] and float(int("9" * 300)) < float("inf")
    assert child.loads(b"[1." + b"0" * 1000 + b"]") == [1.0]  # a long float is just a float
    with pytest.raises(child.TooLarge, match="nested more than 32"):
        child.loads(b"[" * 10**6 + b"]" * 10**6)
    assert str(child.loads(b'{"x": NaN}')["x"]) == "nan"  # parsed; the contract refuses it by key
