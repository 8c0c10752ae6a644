"""User-facing errors: one line, no traceback, exit status 2."""

from __future__ import annotations


class PbmError(Exception):
    """An error caused by input (a scenario file, a CLI argument, a submission).

    The message is a single line that names what is wrong; the CLI prints it as
    ``pbm: error: <message>`` on stderr and exits with status 2.
    """

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class ScenarioError(PbmError):
    """A scenario file is malformed, mistyped, or asks for an unknown parameter."""


class UnknownNameError(PbmError):
    """An unknown scenario, engine, model or metric name."""


class ModelError(PbmError):
    """A model spec breaks the rules of :mod:`pbm.model` (a plugin's mistake, reported in one line)."""


class ExternalFailure(Exception):
    """A failure of something outside the harness (a student's program, say) that its message describes in
    full: where the harness's own code noticed it says nothing, so :func:`located` shows no file and line."""


def located(exc: BaseException) -> str:
    """``Type: message (at file:line)`` for a failure in code (see :func:`origin`); ``Type: message`` for an
    :class:`ExternalFailure`, whose place in the harness is noise."""
    text = f"{type(exc).__name__}: {exc}"
    return text if isinstance(exc, ExternalFailure) else f"{text} (at {origin(exc)})"


def origin(exc: BaseException) -> str:
    """``file:line`` where ``exc`` arose in the code of this project or of a plugin: the innermost frame of
    its traceback outside the Python installation (the standard library and installed packages), or the
    innermost frame where there is none; a SyntaxError's own file and line.  Paths below the working
    folder are given relative to it."""
    import sysconfig
    import traceback
    from pathlib import Path

    def shown(path: str, line: int | None) -> str:
        p = Path(path)
        try:
            p = p.resolve().relative_to(Path.cwd().resolve())
        except (ValueError, OSError):
            pass
        return f"{p}:{line}"

    if isinstance(exc, SyntaxError) and exc.filename:
        return shown(exc.filename, exc.lineno)
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "?"
    installed = tuple(str(Path(sysconfig.get_paths()[k]).resolve()) for k in ("stdlib", "purelib", "platlib"))
    own = [f for f in frames if not str(Path(f.filename).resolve()).startswith(installed)
           and not f.filename.startswith("<")]
    f = (own or frames)[-1]
    return shown(f.filename, f.lineno)
