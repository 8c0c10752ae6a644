"""What one grader leaves on the host, kept in one place and removed when it ends — however it ends.

A :class:`Session` (one per grader: the ``pbm grade`` process and the workers it forks share it) holds

- ``scratch``: a folder of its own (mode 711: traversable, not listable) in the system's temporary folder, in
  which every sandbox's folder (mode 700, its uid's), build and probe of this grader is made (:func:`folder`);
- its control groups: one folder per controller (:mod:`grading.cgroups`), named after the session, in which
  every sandbox's group is made.

:meth:`Session.close` (at the end of a batch, at the grader's exit) kills everything in those groups and
removes both.  Should the grader die without closing it — SIGKILL, a crash, a CI runner's timeout — its
**janitor** does the same: a small process (:mod:`grading.janitor`, standard library only) started with the
session, in a session of its own and deaf to SIGINT, SIGTERM and SIGHUP, which waits for the end of a pipe
that only the grader and its forked workers hold: when the last of them is gone, it cleans up and exits.
"""

from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from . import cgroups, janitor


class Session:
    """The scratch folder, control groups and janitor of one grader (see the module docstring)."""

    def __init__(self) -> None:
        self.owner = os.getpid()
        self.name = f"pbm-{self.owner}-{secrets.token_hex(4)}"
        self.scratch = Path(tempfile.mkdtemp(prefix=self.name + "-"))
        os.chmod(self.scratch, 0o711)  # the sandboxes' uids traverse it to their own folders (700); none can list it
        self.cgroups = [os.path.join(c.base, self.name) for c in cgroups.controllers()[0].values()]
        self.closed = False
        self._cache: Path | None = None
        r, self._hold = os.pipe()  # forked workers inherit the write end; exec'd programs do not (CLOEXEC)
        try:
            config = json.dumps({"scratch": str(self.scratch), "cgroups": self.cgroups})
            self._janitor = subprocess.Popen([sys.executable, "-I", "-S", janitor.__file__, config], stdin=r,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                             start_new_session=True, close_fds=True)
        finally:
            os.close(r)

    def folder(self, prefix: str) -> Path:
        """A fresh private folder (mode 700) in the scratch folder."""
        return Path(tempfile.mkdtemp(prefix=prefix, dir=self.scratch))

    def cache_folder(self) -> Path:
        """The session's build cache (made once, in the scratch folder)."""
        if self._cache is None:
            self._cache = self.folder("pbm-builds-")
        return self._cache

    def close(self) -> None:
        """Kill what is left in its groups, remove them and the scratch folder (the owner only; once)."""
        if self.closed or os.getpid() != self.owner:
            return
        self.closed = True
        janitor.clean(str(self.scratch), self.cgroups)
        os.close(self._hold)  # the janitor ends when the workers, which hold it too, are gone


_current: Session | None = None


def current() -> Session:
    """This process's session (a new one if there is none or it was closed; closed at exit)."""
    global _current
    if _current is None or _current.closed:
        from multiprocessing.util import Finalize

        _current = Session()
        # at interpreter exit, and when a multiprocessing worker that made it ends (which skips atexit)
        Finalize(_current, _current.close, exitpriority=0)
    return _current


def folder(prefix: str) -> Path:
    return current().folder(prefix)


@contextmanager
def scope() -> Iterator[Session]:
    """A session of its own for one batch: everything the batch left is gone when it ends."""
    global _current
    prev, _current = _current, Session()
    try:
        yield _current
    finally:
        _current.close()
        _current = prev
