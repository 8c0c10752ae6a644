"""What the grader reads of a submission: one walk, on the grader's terms, bounded by the rubric's limits.

**The rule: the grader never follows a path the submission controls.**  The path staff name (on the command
line, in a batch) is theirs; everything below it is the submission's, and is read once, by :func:`walk`.
Every host-side step uses that walk's :class:`Snapshot` — what kind of submission it is, its fingerprint
(the resume key and the build cache's), the copy its sandbox gets — and none looks at the folder again:

- every entry is looked at with ``lstat`` and opened relative to its folder's descriptor with ``O_NOFOLLOW``
  (and ``O_NONBLOCK``: a named pipe cannot hold the grader); the descriptor is ``fstat``-ed and must be the
  entry that was looked at: what is read is what was checked, even if the entry is swapped in between;
- a symbolic link is kept only if it resolves — by the kernel's rules, applied to the walked tree, never to
  the disk — inside the same submission (the copy gets a link to the same place), or to a file among the
  course's examples (the copy gets that file, which every student has anyway).  A link anywhere else, a
  loop, a dangling link, a regular file that also has names outside the submission (a hard link: more links
  than the walk found names), a named pipe, socket or device is **left out**, named with why in the
  submission's feedback; when the left-out entry is the submission's entry point (``solution.py``, the
  ``Makefile``) the submission is refused;
- the admission limits (:class:`Limits`, the rubric's ``[limits]``): the number of entries, the total
  apparent size of its files (``st_size``, checked before a byte is read: a sparse 1 TiB file is refused from
  its size alone), the length of a name and of a path.  The walk stops where one is passed, so no step reads
  more of a submission than they allow; a refused submission gets its own result, page and gradebook row
  saying why, and the batch goes on;
- names are bytes (``os.fsencode``): any bytes are handled, and shown escaped (:func:`grading.neutral.name`).

Build outputs (``bin/``, ``build/``, ``__pycache__/``, ``.git/``, ``*.o``, ``*.pyc``) are counted as entries
but neither read nor copied.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pbm.errors import PbmError

from .neutral import name as shown

Kind = Literal["python", "make", "executable"]
SKIP_DIRS = frozenset({b"bin", b"build", b"__pycache__", b".git"})
SKIP_SUFFIXES = (b".o", b".pyc")
#: the course's examples, which students have anyway: a submission may link to their files (the fixtures do)
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: the kernel follows at most this many links while resolving one path (ELOOP beyond)
MAX_HOPS = 40
_READ = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


@dataclass(frozen=True)
class Limits:
    """Admission limits of one submission (the rubric's ``[limits]``: ``files``, ``submission_mb``,
    ``name_bytes``, ``path_bytes``)."""

    files: int = 1000  # entries: files, folders, links, build outputs (counted, not read)
    total_bytes: int = 32 << 20  # total apparent size (st_size) of its files, bytes
    name_bytes: int = 255  # one name, bytes
    path_bytes: int = 1024  # one path inside the submission, bytes


@dataclass(frozen=True)
class Entry:
    """One entry of the copy: a folder, a file (its bytes, when kept) or a link (its target, relative)."""

    kind: Literal["dir", "file", "link"]
    data: bytes = b""
    digest: bytes = b""  # sha256 of a file's content
    executable: bool = False
    target: bytes = b""  # a link's target, relative to the link's folder, inside the submission
    points_to: Literal["dir", "file", ""] = ""  # what a link resolves to


@dataclass
class Snapshot:
    """A submission as the grader read it (see the module docstring)."""

    path: str  # what staff named
    is_dir: bool = False
    kind: Kind | None = None
    entry: bytes = b""  # the entry point, relative: the .py file, the Makefile, the executable
    entries: dict[bytes, Entry] = field(default_factory=dict)  # relative path (b"/"-joined) → entry, sorted
    left_out: list[tuple[bytes, str]] = field(default_factory=list)  # (relative path, why)
    refused: str | None = None  # why the whole submission is refused
    size: int = 0  # bytes of file content kept
    digest: str = ""  # sha256 of kind, names, contents, links and what was left out
    kept: bool = True  # the files' bytes are held (False: walked for the digest only)

    @property
    def entry_name(self) -> str:
        return os.fsdecode(self.entry)

    def left_out_text(self) -> list[dict[str, str]]:
        """What was left out, for a report: ``[{"path": shown, "why": ...}]``."""
        return [{"path": shown(p), "why": why} for p, why in self.left_out]

    def materialise(self, dst: Path) -> None:
        """Write the copy into the (new, grader-owned) folder ``dst``: folders 755, files 644 (755 if
        executable), links as links to the same place inside."""
        if not self.kept:
            raise RuntimeError("this snapshot was walked without keeping the files' bytes")
        base = os.fsencode(dst)
        os.makedirs(base, exist_ok=True)
        for rel, e in self.entries.items():  # sorted: a folder comes before what it holds
            p = base + b"/" + rel
            if e.kind == "dir":
                os.mkdir(p, 0o755)
            elif e.kind == "link":
                os.symlink(e.target, p)
            else:
                fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
                try:
                    view = memoryview(e.data)
                    while view:
                        view = view[os.write(fd, view):]
                    os.fchmod(fd, 0o755 if e.executable else 0o644)
                finally:
                    os.close(fd)


class _Refused(Exception):
    """A limit was passed: the walk stops."""


@dataclass
class _Node:
    kind: str  # "dir", "file", "link", "other"
    ino: tuple[int, int] = (0, 0)
    nlink: int = 1
    size: int = 0
    data: bytes = b""
    digest: bytes = b""
    executable: bool = False
    text: bytes = b""  # a link's text
    why: str = ""  # "other": what it is


def _kind_of(mode: int) -> str:
    return {stat.S_IFIFO: "a named pipe", stat.S_IFSOCK: "a socket", stat.S_IFCHR: "a device",
            stat.S_IFBLK: "a device"}.get(stat.S_IFMT(mode), "not a regular file")


class _Walker:
    def __init__(self, limits: Limits, keep: bool, root: bytes) -> None:
        self.limits, self.keep, self.root = limits, keep, root
        self.count = 0
        self.total = 0
        self.nodes: dict[bytes, _Node] = {}
        self.left_out: dict[bytes, str] = {}

    # -- reading --
    def budget(self, size: int, what: bytes) -> None:
        if self.total + size > self.limits.total_bytes:
            raise _Refused(f"its files hold more than {_mb(self.limits.total_bytes)} together (the rubric's limit,"
                           f" [limits] submission_mb; {shown(what) or 'the file'} alone is {_mb(size)})")

    def read(self, fd: int, st: os.stat_result, rel: bytes) -> _Node:
        """A regular file's node: its content read from ``fd`` (never more than the budget allows)."""
        self.budget(st.st_size, rel)
        chunks, n, h = [], 0, hashlib.sha256()
        allowed = self.limits.total_bytes - self.total
        while True:
            chunk = os.read(fd, min(1 << 20, allowed - n + 1))
            if not chunk:
                break
            n += len(chunk)
            if n > allowed:
                self.budget(n, rel)  # it grew while being read
            h.update(chunk)
            if self.keep:
                chunks.append(chunk)
        self.total += n
        return _Node("file", (st.st_dev, st.st_ino), st.st_nlink, n, b"".join(chunks), h.digest(),
                     bool(st.st_mode & 0o111))

    def tree(self, rootfd: int) -> None:
        """Walk the folder open at ``rootfd``, depth first; a folder is reopened from the root, component by
        component without following links, when its turn comes (no more descriptors open than its depth)."""
        stack: list[tuple[bytes, tuple[int, int]]] = [(b"", (0, 0))]
        while stack:
            prefix, ino = stack.pop()
            fd = self.reopen(rootfd, prefix, ino)
            if fd is None:
                continue
            try:
                subs = [sub for name in self.names(fd) if (sub := self.visit(fd, prefix, name)) is not None]
            finally:
                os.close(fd)
            stack.extend(reversed(subs))

    def reopen(self, rootfd: int, rel: bytes, ino: tuple[int, int]) -> int | None:
        fd = os.dup(rootfd)
        try:
            for part in rel.split(b"/") if rel else []:
                nxt = os.open(part, _DIR, dir_fd=fd)
                os.close(fd)
                fd = nxt
            if rel and (os.fstat(fd).st_dev, os.fstat(fd).st_ino) != ino:
                raise OSError(0, "another folder")
            return fd
        except OSError as exc:
            os.close(fd)
            self.nodes.pop(rel, None)
            self.left_out[rel] = f"changed while the grader read it ({exc.strerror})"
            return None

    def names(self, fd: int) -> list[bytes]:
        out = []
        with os.scandir(fd) as it:
            for e in it:
                self.count += 1
                if self.count > self.limits.files:
                    raise _Refused(f"it has more than {self.limits.files} files and folders (the rubric's limit,"
                                   " [limits] files)")
                out.append(os.fsencode(e.name))
        return sorted(out)

    def visit(self, fd: int, prefix: bytes, name: bytes) -> tuple[bytes, tuple[int, int]] | None:
        rel = prefix + b"/" + name if prefix else name
        if len(name) > self.limits.name_bytes:
            raise _Refused(f"a name is longer than {self.limits.name_bytes} bytes ({shown(name)[:80]}…; the rubric's"
                           " limit, [limits] name_bytes)")
        if len(rel) > self.limits.path_bytes:
            raise _Refused(f"a path is longer than {self.limits.path_bytes} bytes ({shown(rel)[:80]}…; the rubric's"
                           " limit, [limits] path_bytes)")
        try:
            st = os.stat(name, dir_fd=fd, follow_symlinks=False)
        except OSError as exc:
            self.left_out[rel] = f"cannot be read ({exc.strerror})"
            return None
        if name in SKIP_DIRS or not stat.S_ISDIR(st.st_mode) and name.endswith(SKIP_SUFFIXES):
            return None  # a build output: counted, not read
        try:
            if stat.S_ISLNK(st.st_mode):
                self.nodes[rel] = _Node("link", text=os.fsencode(os.readlink(name, dir_fd=fd)))
            elif stat.S_ISDIR(st.st_mode):
                self.nodes[rel] = _Node("dir")
                return rel, (st.st_dev, st.st_ino)
            elif stat.S_ISREG(st.st_mode):
                self.budget(st.st_size, rel)  # before it is opened: its size alone may refuse it
                f = os.open(name, _READ, dir_fd=fd)
                try:
                    now = os.fstat(f)
                    if _same(now, st) and stat.S_ISREG(now.st_mode):
                        self.nodes[rel] = self.read(f, now, rel)
                    else:
                        self.left_out[rel] = "changed while the grader read it"
                finally:
                    os.close(f)
            else:
                self.left_out[rel] = f"{_kind_of(st.st_mode)}, not a file"
        except OSError as exc:  # swapped for a link (ELOOP), removed, …
            self.left_out[rel] = f"changed while the grader read it ({exc.strerror})"
        return None

    # -- links --
    def resolve(self, rel: bytes) -> tuple[str, bytes]:
        """Where the link ``rel`` leads: ("inside", path), ("examples", absolute path), ("outside", its
        text), ("loop", b"") or ("missing", path)."""
        cur = rel.split(b"/")[:-1]
        todo: list[bytes] = []
        hops = 0
        text = self.nodes[rel].text
        while True:
            if text:
                if text.startswith(b"/"):
                    inside = self.under_root(text)
                    if inside is None:
                        return self.outside(text, self.nodes[rel].text)
                    cur, todo = [], inside + todo
                else:
                    todo = text.split(b"/") + todo
                text = b""
            if not todo:
                return "inside", b"/".join(cur)
            c = todo.pop(0)
            if c in (b"", b"."):
                continue
            if c == b"..":
                if cur:
                    cur.pop()
                    continue
                # above the submission: back in only through its own folder's name
                rest = [t for t in todo if t not in (b"", b".")]
                if rest[:1] == [os.path.basename(self.root)]:
                    todo = rest[1:]
                    continue
                return self.outside(os.path.dirname(self.root) + b"/" + b"/".join(todo), self.nodes[rel].text)
            cur.append(c)
            key = b"/".join(cur)
            node = self.nodes.get(key)
            if node is None or key in self.left_out:
                return "missing", key
            if node.kind == "link":
                hops += 1
                if hops > MAX_HOPS:
                    return "loop", b""
                cur.pop()
                text = node.text
            elif node.kind != "dir" and todo:
                return "missing", key  # a file used as a folder (ENOTDIR)

    def under_root(self, path: bytes) -> list[bytes] | None:
        if path == self.root or path.startswith(self.root + b"/"):
            return path[len(self.root):].split(b"/")
        return None

    def outside(self, path: bytes, text: bytes) -> tuple[str, bytes]:
        norm = os.path.normpath(path)
        examples = os.fsencode(EXAMPLES)
        if norm.startswith(examples + b"/"):
            return "examples", norm
        return "outside", text

    def example(self, path: bytes, rel: bytes) -> _Node | None:
        """The course's example file at ``path`` (opened without following links below examples/)."""
        parts = path[len(os.fsencode(EXAMPLES)) + 1:].split(b"/")
        fd = os.open(EXAMPLES, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            for p in parts[:-1]:
                nxt = os.open(p, _DIR, dir_fd=fd)
                os.close(fd)
                fd = nxt
            f = os.open(parts[-1], _READ, dir_fd=fd)
        except OSError:
            return None
        finally:
            os.close(fd)
        try:
            st = os.fstat(f)
            return self.read(f, st, rel) if stat.S_ISREG(st.st_mode) else None
        finally:
            os.close(f)

    def hard_links(self) -> None:
        names: dict[tuple[int, int], list[bytes]] = defaultdict(list)
        for rel, n in self.nodes.items():
            if n.kind == "file" and n.nlink > 1:
                names[n.ino].append(rel)
        for rels in names.values():
            if len(rels) < self.nodes[rels[0]].nlink:
                for rel in rels:
                    self.left_out[rel] = ("a hard link: the same file has names outside the submission (submit a copy"
                                          " of the file itself)")

    def entries(self) -> dict[bytes, Entry]:
        self.hard_links()
        out: dict[bytes, Entry] = {}
        links = [rel for rel, n in self.nodes.items() if n.kind == "link" and rel not in self.left_out]
        resolved: dict[bytes, tuple[str, bytes]] = {rel: self.resolve(rel) for rel in links}
        for rel, (where, to) in resolved.items():
            text = shown(self.nodes[rel].text)
            if where == "examples":
                node = self.example(to, rel)
                if node is None:
                    self.left_out[rel] = f"a link to {text}, which is not a file of the course's examples"
                else:
                    self.nodes[rel] = node
            elif where == "outside":
                self.left_out[rel] = (f"a link to {text}, outside the submission (a link must stay inside it; submit"
                                      " the file itself)")
            elif where == "loop":
                self.left_out[rel] = f"a link to {text}: a loop of links"
            elif where == "missing":
                self.left_out[rel] = f"a link to {text}, which leads to nothing in the submission"
        for rel in sorted(self.nodes):
            n = self.nodes[rel]
            if rel in self.left_out:
                continue
            if n.kind == "dir":
                out[rel] = Entry("dir")
            elif n.kind == "file":
                out[rel] = Entry("file", n.data, n.digest, n.executable)
            elif n.kind == "link":
                target = resolved[rel][1]
                kind = self.nodes[target].kind if target else "dir"
                if target in self.left_out:
                    self.left_out[rel] = f"a link to {shown(target)}, which is left out"
                    continue
                rel_target = os.path.relpath(target or b".", os.path.dirname(rel) or b".")
                out[rel] = Entry("link", target=rel_target, points_to="dir" if kind == "dir" else "file")
        return out


def _same(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _mb(n: int) -> str:
    return f"{n / (1 << 20):.4g} MiB" if n < 1 << 40 else f"{n / (1 << 40):.4g} TiB"


def exists(path: str | os.PathLike) -> None:
    """A PbmError if the submission ``path`` (staff's input: checked before any work) does not exist."""
    if not os.path.lexists(path):
        raise PbmError(f"submission '{shown(path)}' does not exist")


def walk(path: str | os.PathLike, limits: Limits = Limits(), keep: bool = True) -> Snapshot:
    """Read the submission at ``path`` once (see the module docstring); ``keep=False`` keeps only the digest.

    Never raises for what the submission holds (its problems are the snapshot's ``refused`` and
    ``left_out``); a path that does not exist or cannot be opened at all is a PbmError (the caller's input).
    """
    named = os.fspath(path)
    real = os.path.realpath(named)
    snap = Snapshot(path=named, kept=keep)
    try:
        fd = os.open(real, _READ)
    except FileNotFoundError:
        raise PbmError(f"submission '{shown(named)}' does not exist") from None
    except OSError as exc:
        raise PbmError(f"submission '{shown(named)}' cannot be opened: {exc.strerror}") from None
    walker = _Walker(limits, keep, os.fsencode(real))
    try:
        st = os.fstat(fd)
        snap.is_dir = stat.S_ISDIR(st.st_mode)
        if snap.is_dir:
            walker.tree(fd)
        elif stat.S_ISREG(st.st_mode):
            leaf = os.fsencode(os.path.basename(real))
            if len(leaf) > limits.name_bytes:
                raise _Refused(f"its name is longer than {limits.name_bytes} bytes ([limits] name_bytes)")
            walker.count = 1
            walker.nodes[leaf] = walker.read(fd, st, leaf)
        else:
            snap.refused = f"it is {_kind_of(st.st_mode)}, neither a file nor a folder"
    except _Refused as exc:
        snap.refused = f"the grader refused it: {exc}"
    finally:
        os.close(fd)
    if snap.refused is None:
        snap.entries = walker.entries()
        snap.left_out = sorted(walker.left_out.items())
        _find_entry(snap, walker)
    snap.size = sum(len(e.data) for e in snap.entries.values())
    snap.digest = _digest(snap)
    if snap.refused is not None:
        snap.entries, snap.size = {}, 0
    return snap


def _find_entry(snap: Snapshot, walker: _Walker) -> None:
    """The submission's kind and entry point, from its top-level names (docs/protocol.md)."""
    left = dict(snap.left_out)
    top = [rel for rel in [*snap.entries, *left] if b"/" not in rel]

    def usable(rel: bytes) -> bool:
        e = snap.entries.get(rel)
        return rel in left or (e is not None and (e.kind == "file" or e.points_to == "file"))

    if not snap.is_dir:
        rel = top[0] if top else b""
        e = snap.entries.get(rel)
        kind: Kind | None = "python" if rel.endswith(b".py") else "executable" if e and e.executable else None
        if kind is None:
            snap.refused = "it is neither a .py file, an executable, nor a folder with a Makefile or solution.py"
            return
    else:
        pys = sorted(r for r in top if r.endswith(b".py") and usable(r))
        makefile = next((r for r in (b"Makefile", b"makefile") if r in top and usable(r)), None)
        if makefile is not None:
            kind, rel = "make", makefile
        elif b"solution.py" in top and usable(b"solution.py"):
            kind, rel = "python", b"solution.py"
        elif len(pys) == 1:
            kind, rel = "python", pys[0]
        else:
            snap.refused = "it is a folder without a Makefile or solution.py (and not exactly one .py file)"
            return
    if rel in left:
        snap.refused = f"its entry point {shown(rel)} is left out: {left[rel]}"
        return
    snap.kind, snap.entry = kind, rel


def _digest(snap: Snapshot) -> str:
    h = hashlib.sha256(b"pbm-walk-1\0" + (snap.kind or "refused").encode() + b"\0" + snap.entry + b"\0")
    for rel, e in snap.entries.items():
        h.update(rel + b"\0" + e.kind.encode() + b"\0" + (e.digest if e.kind == "file" else e.target) + b"\0")
        h.update(b"x" if e.executable else b"-")
    for rel, why in snap.left_out:
        h.update(b"left out\0" + rel + b"\0" + why.encode() + b"\0")
    if snap.refused:
        h.update(b"refused\0" + snap.refused.encode())
    return h.hexdigest()
