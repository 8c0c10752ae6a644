"""Make what a submission wrote safe to show: in a terminal, a log, an HTML page or a spreadsheet cell.

Everything a submission controls — its file names, its messages, its build log, the notes and versions in
its answers — may carry control characters: a terminal escape (``ESC ] 52`` writes the clipboard, ``ESC [ 2 J``
clears the screen), a carriage return that overwrites a line, a bidirectional override that shows text in
another order than it is stored, bytes that are not UTF-8.  The rule: **a character is shown as itself only
if it is printable** (``str.isprintable``: not Unicode's *Other* — control, format, surrogate, private use,
unassigned — nor a *Separator* other than the space), plus newline and tab where text keeps its lines;
anything else is shown as its escape (``\\x1b``, ``\\u202e``; a byte that was not UTF-8, carried as a
surrogate by ``os.fsdecode``, as ``\\xe9``).  :func:`report` applies it to every string of a report, the one
place all the grader's outputs are made from.

Spreadsheets run a cell that begins with ``=``, ``+``, ``-`` or ``@`` (or a tab or carriage return before
one) as a formula (OWASP, "CSV injection"): :func:`csv_cell` prefixes such a cell with ``'``, which makes
it text.
"""

from __future__ import annotations

import os
import unicodedata
from typing import Any

#: characters a cell may not begin with (OWASP's list; the tab and CR are escaped by text() anyway)
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def _escape(c: str) -> str:
    n = ord(c)
    if 0xDC80 <= n <= 0xDCFF:  # a byte that was not UTF-8 (os.fsdecode's surrogateescape)
        return f"\\x{n - 0xDC00:02x}"
    if n <= 0xFF:
        return f"\\x{n:02x}"
    return f"\\u{n:04x}" if n <= 0xFFFF else f"\\U{n:08x}"


def text(s: str, lines: bool = True) -> str:
    """``s`` with every non-printable character escaped (newlines and tabs kept when ``lines``)."""
    if s.isprintable():
        return s
    keep = "\n\t" if lines else ""
    return "".join(c if c.isprintable() or c in keep else _escape(c) for c in s)


def one_line(s: str) -> str:
    """``s`` on one line, non-printable characters escaped (a terminal's progress line, a table cell)."""
    return text(s, lines=False)


def name(path: str | bytes | os.PathLike) -> str:
    """A file name or path as text, whatever bytes it holds (not UTF-8 → ``\\xe9``), on one line."""
    raw = os.fsencode(path)
    return one_line(raw.decode("utf-8", "surrogateescape"))


def csv_cell(value: Any) -> str:
    """One spreadsheet cell: on one line, escaped, and never a formula."""
    s = one_line(str(value))
    first = unicodedata.normalize("NFKC", s.lstrip()[:1])  # a fullwidth ＝ is an = to some spreadsheets
    if s[:1] in FORMULA_START or first in FORMULA_START:
        return "'" + s
    return s


def report(obj: Any) -> Any:
    """A copy of ``obj`` (a report: dicts, lists, strings, numbers) with :func:`text` applied to every string,
    keys included."""
    if isinstance(obj, str):
        return text(obj)
    if isinstance(obj, dict):
        return {(text(k) if isinstance(k, str) else k): report(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [report(v) for v in obj]
    return obj
