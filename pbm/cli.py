"""The ``pbm`` command line: list scenarios, run one, build the report, benchmark, grade.

Bad input gives one line ``pbm: error: …`` on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import click

from . import scenario as catalog
from .errors import PbmError


def parse_sets(items: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise PbmError(f"--set takes KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="pbm-harness")
def cli() -> None:
    """pbm-harness: verify the course's physics models against analytic truths, on every engine."""


@cli.command("list")
@click.option("--json", "as_json", is_flag=True, help="machine-readable output")
@click.option("--matrix/--no-matrix", default=True, help="show which engines run each scenario")
def list_cmd(as_json: bool, matrix: bool) -> None:
    """Scenarios, what each checks, and the scenario × engine matrix; broken scenario files and models
    (left out, the rest working) with the reason."""
    from . import registry
    from .matrix import support_matrix

    scenarios = catalog.catalog()
    cells = support_matrix(scenarios.values()) if matrix else {}
    broken = [{"name": name, "status": "broken", "reason": why} for name, why in catalog.broken().items()]
    broken += [{"name": None, "model": name, "status": "broken", "reason": why}
               for name, why in registry.broken_models().items()]
    if as_json:
        out = [{"name": s.name, "status": "ok", "model": s.model, "lecture": s.lecture, "checks": s.checks,
                "truth": s.truth, "parameters": {k: {"value": p.value, "unit": p.unit, "doc": p.doc}
                                                 for k, p in s.params.items() if not p.hidden},
                "engines": cells.get(s.name, {})} for s in scenarios.values()]
        click.echo(json.dumps(out + broken, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    con = Console(width=None if sys.stdout.isatty() else LIST_WIDTH)
    table = Table(title="scenarios", show_lines=False)
    table.add_column("scenario", style="bold", no_wrap=True)
    table.add_column("§", no_wrap=True)
    table.add_column("what it checks")
    for s in scenarios.values():
        table.add_row(s.name, s.lecture.split()[0], s.checks)
    con.print(table)
    if broken:
        left_out = Table(title="broken, left out (the rest works)", title_style="bold red")
        left_out.add_column("scenario or model", style="bold red", no_wrap=True)
        left_out.add_column("why, and what to do")
        for b in broken:
            left_out.add_row(b["name"] or f"model {b['model']}", b["reason"])
        con.print(left_out)
    if cells:
        con.print(support_table(scenarios.values(), cells))


#: the width `pbm list` prints at when stdout is not a terminal (a terminal's own width otherwise)
LIST_WIDTH = 100


def support_table(scenarios: Any, cells: dict[str, dict[str, str | None]]) -> Any:
    """The scenario × engine matrix, one column per engine: one mark per variant, in the order the
    caption names them, so 13 variants fit 100 columns without cutting a name."""
    from rich.table import Table

    from .matrix import by_family, variant_name

    groups = by_family(next(iter(cells.values())))
    order = "; ".join(f"{fam}: {' · '.join(variant_name(v) for v in labels)}"
                      for fam, labels in groups.items() if len(labels) > 1)
    matrix = Table(title="scenario × engine (✓ runs, · cannot: `pbm list --json` says why)",
                   caption=f"one mark per variant, in this order — {order}" if order else None)
    matrix.add_column("scenario", style="bold", no_wrap=True)
    for fam in groups:
        matrix.add_column(fam, justify="center", no_wrap=True)
    for s in scenarios:
        matrix.add_row(s.name, *["".join("✓" if cells[s.name][v] is None else "·" for v in labels)
                                 for labels in groups.values()])
    return matrix


def _format(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.10g}"
    if isinstance(x, list) and len(x) <= 8 and all(isinstance(v, (int, float)) for v in x):
        return "[" + ", ".join(f"{v:.10g}" for v in x) + "]"
    if isinstance(x, list):
        return f"[{len(x)} items]"
    return str(x)


@cli.command("run")
@click.argument("scenario")
@click.option("--engine", "-e", default="reference", show_default=True, help="implementation, e.g. mujoco:rk4")
@click.option("--dt", type=str, default=None, help="time step in seconds (default: the scenario's)")
@click.option("--duration", type=str, default=None, help="simulated time in seconds (default: the scenario's)")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="override a scenario parameter")
@click.option("--json", "as_json", is_flag=True, help="print exactly one JSON object on stdout")
@click.option("--trajectory/--no-trajectory", default=False, help="include the sampled trajectory in --json")
@click.option("--max-steps", type=int, default=10_000_000, show_default=True,
              help="refuse a run of more steps (raise it to run one)")
@click.option("--max-memory-mb", type=int, default=2048, show_default=True,
              help="refuse a run predicted to need more memory, MiB")
@click.option("--max-seconds", type=float, default=600.0, show_default=True,
              help="refuse a run predicted (from a short probe) to take longer, s")
def run_cmd(scenario: str, engine: str, dt: str | None, duration: str | None, sets: tuple[str, ...],
            as_json: bool, trajectory: bool, max_steps: int, max_memory_mb: int, max_seconds: float) -> None:
    """Run SCENARIO on an engine and compare it with the analytic truth.

    Exit status: 0 when the run completed (whether or not its checks passed), 1 when the engine failed
    (the record, with status failed, is printed all the same), 2 for bad input, 3 when the harness's truth
    could not be computed (status error: the engine's answer is in the record, unjudged).
    """
    from comparisons.run import run_case

    dt_v = catalog.validate_dt(dt) if dt is not None else None
    dur_v = catalog.validate_positive("duration", duration) if duration is not None else None
    if max_steps < 1 or max_memory_mb < 1 or not max_seconds > 0:
        raise PbmError("--max-steps, --max-memory-mb and --max-seconds must be positive")
    limits = {"max_steps": max_steps, "max_bytes": max_memory_mb << 20, "max_seconds": max_seconds}
    try:
        rec = run_case(scenario, engine, dt=dt_v, overrides=parse_sets(sets), duration=dur_v,
                       trajectories=trajectory, limits=limits, progress=True)
    except catalog.SizeError as exc:
        flag, need = {"steps": ("--max-steps", f"{exc.need:.0f}"),
                      "bytes": ("--max-memory-mb", f"{math.ceil(exc.need / 2**20)}"),
                      "seconds": ("--max-seconds", f"{math.ceil(exc.need)}")}[exc.what]
        raise PbmError(f"{exc}; {flag} {need} allows it") from None
    if as_json:
        click.echo(json.dumps(rec))
    else:
        _print_record(rec)
    if rec["status"] == "unsupported":
        raise PbmError(f"{rec['engine']} cannot run {rec['scenario']}: {rec['reason']}")
    if rec["status"] == "error":
        click.echo(f"pbm: {rec['reason']} on {rec['scenario']} (the harness's, not {rec['engine']}'s: its answer is"
                   " in the record, unjudged)", err=True)
        sys.exit(3)
    if rec["status"] == "failed":
        click.echo(f"pbm: {rec['engine']} failed on {rec['scenario']}: {rec['reason']}", err=True)
        sys.exit(1)


def _print_record(rec: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    head = f"[bold]{rec['scenario']}[/] on [bold]{rec['engine']}[/]"
    if rec.get("engine_version"):
        head += f" ({rec['engine_version']})"
    if rec.get("dt"):
        head += f"  dt = {rec['dt']:g} s, {rec['steps']} steps"
    con.print(head)
    if rec["status"] != "ok":
        con.print(f"[red]{rec['status']}[/]: {rec['reason']}")
        return
    t = Table("quantity", "implementation", "truth")
    for k, v in rec["values"].items():
        if k in rec["truth"] or not isinstance(v, list) or len(v) <= 8:
            t.add_row(k, _format(v), _format(rec["truth"].get(k, "")))
    con.print(t)
    checks = {c["metric"]: c for c in rec["checks"]}
    m = Table("metric", "value", "bound", "")
    for k, v in rec["metrics"].items():
        c = checks.get(k)
        mark = "" if c is None else ("[green]pass[/]" if c["passed"] else "[red]FAIL[/]")
        m.add_row(k, _format(v), _format(c["bound"]) if c else "", mark)
    con.print(m)
    if rec.get("timing") and rec["timing"]["steps"]:
        tm = rec["timing"]
        con.print(f"stepping: {tm['wall_s']:.4g} s wall for {tm['steps']} steps")
    for note in rec.get("notes", []) + rec.get("truth_notes", []):
        con.print(f"note: {note}")


@cli.command("report", context_settings={"ignore_unknown_options": False})
@click.option("--quick", is_flag=True, help="a reduced ladder for a first look")
@click.option("--out", "out_dir", default="reports/out", show_default=True, help="output folder")
@click.option("--engines", default=None, help="comma-separated engines (default: all installed)")
@click.option("--executor", default="process", show_default=True,
              help="'process' (local processes), 'serial', or dask://HOST:PORT")
@click.option("--workers", type=int, default=None, help="local worker processes (default: all cores)")
@click.option("--scenarios", default=None, help="comma-separated scenarios (default: the whole catalog)")
@click.option("--dt-max", type=float, default=None, help="largest step of the ladder, s (default 1/30)")
@click.option("--dt-min", type=float, default=None, help="smallest step of the ladder, s (default 1e-5; quick 1e-4)")
@click.option("--max-steps", type=int, default=None, help="skip ladder points needing more steps (2e5; quick 2e4)")
@click.option("--repeats", type=int, default=None, help="timed runs per point, minimum taken (5; quick 1)")
def report_cmd(quick: bool, out_dir: str, engines: str | None, executor: str, workers: int | None,
               scenarios: str | None, dt_max: float | None, dt_min: float | None, max_steps: int | None,
               repeats: int | None) -> None:
    """Run the whole comparison and write reports/out/index.html and results.json."""
    from reports.build import build_report

    path = build_report(out_dir=out_dir, quick=quick, engines=engines.split(",") if engines else None,
                        executor=executor, workers=workers, argv=sys.argv,
                        scenarios=scenarios.split(",") if scenarios else None,
                        ladder={"dt_max": dt_max, "dt_min": dt_min, "max_steps": max_steps, "repeats": repeats})
    click.echo(f"wrote {path}")


@cli.command("diff")
@click.argument("a")
@click.argument("b")
@click.option("--html", "html", default=None, help="write the page here (default: diff.html next to B)")
@click.option("--no-html", is_flag=True, help="do not write the page")
@click.option("--json", "as_json", is_flag=True, help="print the differences as one JSON object on stdout")
@click.option("--strict", is_flag=True, help="also exit 1 when something was skipped for time on one side only")
def diff_cmd(a: str, b: str, html: str | None, no_html: bool, as_json: bool, strict: bool) -> None:
    """What changed from results.json A to B (files or report folders): exit 0 same, 1 changed, 2 bad input."""
    from reports.diff import main as diff_main

    code = diff_main(a, b, html=html, write_html=not no_html, as_json=as_json, strict=strict)
    if code:
        sys.exit(code)


@cli.command("bench")
@click.option("--quick", is_flag=True, help="fewer repetitions")
@click.option("--only", multiple=True, help="run only this benchmark module (repeatable)")
def bench_cmd(quick: bool, only: tuple[str, ...]) -> None:
    """Benchmarks that print figures: adapter overhead, particle throughput, report time."""
    from benchmarks.run import main as bench_main

    bench_main(quick=quick, only=list(only) or None)


def _grade_entry() -> None:
    try:
        from grading.cli import grade_cmd
    except ImportError:
        return
    cli.add_command(grade_cmd, "grade")


_grade_entry()


def main(argv: list[str] | None = None) -> None:
    """Entry point: one-line errors, exit 2 on bad input."""
    try:
        cli.main(args=argv, prog_name="pbm", standalone_mode=False)
    except PbmError as exc:
        click.echo(f"pbm: error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        click.echo("pbm: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        click.echo(f"pbm: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except BrokenPipeError:
        sys.exit(0)


if __name__ == "__main__":
    main()
