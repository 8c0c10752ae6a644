"""``pbm grade``: grade submissions on a rubric; per-student pages, a gradebook and results.json.

Also the Gradescope entry point: ``pbm grade --gradescope`` grades ``/autograder/submission`` and
writes ``/autograder/results/results.json`` (see docs/grading.md for the ``run_autograder`` script), and
``pbm grade --check-isolation``: staff's one command to see the sandbox contain each escape on this machine.
"""

from __future__ import annotations

from pathlib import Path

import click

from pbm.errors import PbmError


@click.command("grade")
@click.argument("submissions", nargs=-1)
@click.option("--rubric", "rubric_path", default=None, help="rubric TOML (default: the packaged default rubric)")
@click.option("--out", "out_dir", default="grading-out", show_default=True, help="output folder")
@click.option("--workers", type=int, default=None, help="parallel local workers (default: all cores)")
@click.option("--executor", default="process", show_default=True,
              help="'process' (local processes), 'serial', or dask://HOST:PORT (an existing Dask cluster)")
@click.option("--regrade", is_flag=True, help="grade again even what an earlier run finished")
@click.option("--build-cache/--no-build-cache", default=True, show_default=True,
              help="keep successful C++ builds in OUT/.build-cache by the hash of their sources")
@click.option("--gradescope", is_flag=True, help="Gradescope mode: grade ROOT/submission into ROOT/results")
@click.option("--gradescope-root", default="/autograder", show_default=True, help="Gradescope's folder")
@click.option("--print-default-rubric", is_flag=True, help="print the default rubric (to copy and edit) and exit")
@click.option("--isolation", type=click.Choice(["namespaces", "none"]), default="namespaces", show_default=True,
              help="namespaces: every submission in bubblewrap namespaces (refuses where they cannot be made);"
                   " none: accept the risk of grading without them (every result and the gradebook say so)")
@click.option("--check-isolation", is_flag=True,
              help="try each escape (the harness, the grader's files and processes, the network, files left"
                   " behind, hangs, floods) in the sandbox, and each attack on the grader's own side (links out"
                   " of a submission, odd names, huge files, formulas, forged answers, a killed grader) on this"
                   " machine, print what held, and exit")
def grade_cmd(submissions: tuple[str, ...], rubric_path: str | None, out_dir: str, workers: int | None,
              executor: str, regrade: bool, build_cache: bool, gradescope: bool, gradescope_root: str,
              print_default_rubric: bool, isolation: str, check_isolation: bool) -> None:
    """Grade each SUBMISSION (a .py file, a C++ folder with a Makefile, or an executable)."""
    from . import rubric as rubric_mod
    from . import sandbox

    if print_default_rubric:
        click.echo(rubric_mod.default_path().read_text(encoding="utf-8"), nl=False)
        return
    if check_isolation:
        from .isolation_check import check_isolation as run_checks

        sandbox.require("namespaces")
        checks = run_checks()
        width = max(len(c.name) for c in checks)
        for c in checks:
            click.echo(f"{'held' if c.held else 'FAILED':<7}{c.name:<{width + 2}}{c.detail}")
        failed = [c.name for c in checks if not c.held]
        click.echo(f"{len(checks) - len(failed)} of {len(checks)} escapes contained"
                   f" ({sandbox.describe('namespaces')})" + (f"; NOT contained: {', '.join(failed)}" if failed else ""))
        raise SystemExit(1 if failed else 0)
    if workers is not None and workers < 1:
        raise PbmError(f"--workers must be at least 1, got {workers}")
    paths = list(submissions)
    if gradescope:
        root = Path(gradescope_root)
        if not paths:
            paths = [str(root / "submission")]
        out_dir = str(root / "results")
        regrade = True
    if not paths:
        raise PbmError("no submissions given (pbm grade SUBMISSION... ; --help for the options)")
    from pbm.executor import parse_executor

    from .admission import exists

    parse_executor(executor)
    for p in paths:  # bad paths fail before any work
        exists(p)
    sandbox.require(isolation)  # fail closed, before any work, with the remedy
    rub = rubric_mod.load(rubric_path)
    from .batch import grade_batch
    from .plan import build

    plan = build(rub)
    n = len(paths)

    from .neutral import one_line

    def progress(report: dict, reused: bool) -> None:
        how = "kept from an earlier run" if reused else f"{report.get('execution_time', 0.0):.1f} s"
        note = f"  ({report['error']})" if report.get("error") else ""
        click.echo(one_line(f"{report['id']}: {report['score']:.2f} / {report['max_score']:g}  [{how}]{note}"),
                   err=gradescope)

    if isolation == "none":
        click.echo(f"warning: {sandbox.describe('none')}", err=True)
    summary = grade_batch(paths, plan, out_dir, executor=executor, workers=workers, regrade=regrade,
                          build_cache=build_cache and not gradescope, on_done=progress, isolation=isolation)
    click.echo(f"graded {summary.graded} of {n} submission(s), kept {summary.reused}; wrote {summary.out_dir}/"
               f"{{results.json, gradebook.csv, index.html, submissions/*/feedback.html}}",
               err=gradescope)
