"""``pbm grade``: grade submissions on a rubric; per-student pages, a gradebook and results.json.

Also the Gradescope entry point: ``pbm grade --gradescope`` grades ``/autograder/submission`` and
writes ``/autograder/results/results.json`` (see docs/grading.md for the ``run_autograder`` script).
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
def grade_cmd(submissions: tuple[str, ...], rubric_path: str | None, out_dir: str, workers: int | None,
              executor: str, regrade: bool, build_cache: bool, gradescope: bool, gradescope_root: str,
              print_default_rubric: bool) -> None:
    """Grade each SUBMISSION (a .py file, a C++ folder with a Makefile, or an executable)."""
    from . import rubric as rubric_mod

    if print_default_rubric:
        click.echo(rubric_mod.default_path().read_text(encoding="utf-8"), nl=False)
        return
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

    from .submission import locate

    parse_executor(executor)
    for p in paths:  # bad paths fail before any work
        locate(p)
    rub = rubric_mod.load(rubric_path)
    from .batch import grade_batch
    from .plan import build

    plan = build(rub)
    n = len(paths)

    def progress(report: dict, reused: bool) -> None:
        how = "kept from an earlier run" if reused else f"{report.get('execution_time', 0.0):.1f} s"
        note = f"  ({report['error']})" if report.get("error") else ""
        click.echo(f"{report['id']}: {report['score']:.2f} / {report['max_score']:g}  [{how}]{note}", err=gradescope)

    summary = grade_batch(paths, plan, out_dir, executor=executor, workers=workers, regrade=regrade,
                          build_cache=build_cache and not gradescope, on_done=progress)
    click.echo(f"graded {summary.graded} of {n} submission(s), kept {summary.reused}; wrote {summary.out_dir}/"
               f"{{results.json, gradebook.csv, index.html, submissions/*/feedback.html}}",
               err=gradescope)
