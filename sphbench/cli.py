"""Command line: ``sphbench list`` and ``sphbench run``.

Exit status of ``run``: 0 the run completed and every gate holds; 1 it completed but a gate
is breached; 2 bad input (case file, override, solver) or the run failed or went unstable.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from . import __version__, case as case_mod, solvers
from .case import CaseError
from .solvers import SolverError
from .validations import get_kind

EXIT_OK, EXIT_GATE, EXIT_ERROR = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphbench", description="Validation and benchmark suite for SPH solvers.")
    p.add_argument("--version", action="version", version=f"sphbench {__version__}")
    sub = p.add_subparsers(dest="verb", required=True)

    ls = sub.add_parser("list", help="list cases or solvers")
    ls.add_argument("what", choices=["cases", "solvers"])

    run = sub.add_parser("run", help="run a case, compare with its reference, write results",
                         description="Run CASE (a name from cases/ or a path to a .toml file) on a "
                                     "solver; write results.nc, VTK frames and print the metrics. "
                                     "Exit status: 0 gates hold, 1 a gate is breached, 2 error/unstable.")
    run.add_argument("case")
    run.add_argument("--solver", default="reference", help="registry name or pkg.module:Class (default: reference)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a case key, value parsed as TOML (repeatable), e.g. resolution.particles_across=20")
    run.add_argument("--out", type=Path, default=Path("reports"), help="results folder (default: reports/)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--threads", type=int, help="compute threads (default: all cores)")
    return p


def _list(what: str, console: Console) -> int:
    if what == "cases":
        table = Table("name", "kind", "tags", "description")
        for name in case_mod.case_names():
            try:
                c = case_mod.load(name)
                table.add_row(name, c.kind, ", ".join(c.tags), c["description"].split(". ")[0].rstrip(".") + ".")
            except CaseError as e:
                table.add_row(name, "?", "", f"[red]invalid: {e}[/red]")
    else:
        table = Table("name", "version", "status", "can model")
        for entry in solvers.available():
            if entry.cls is None:
                table.add_row(entry.name, "-", f"[red]unavailable[/red]: {entry.error}", "")
            else:
                table.add_row(entry.name, entry.cls().version(), "available", entry.cls.capabilities.describe())
    console.print(table)
    return EXIT_OK


def _summary(outcome, console: Console) -> None:
    ev = outcome.evaluation
    gates = {g.metric: g for g in outcome.gates}
    kind = get_kind(outcome.case.kind)
    shown = ev.metrics if ev else {}
    if hasattr(kind, "summary_tables") and ev:
        for title, head, rows in kind.summary_tables(ev):
            readable = Table(*head, title=title)
            for row in rows:
                readable.add_row(*row)
            console.print(readable)
        shown = {k: v for k, v in shown.items() if k in gates or k.endswith("_max")}
    table = Table(title=f"{outcome.case.name} on {outcome.solver}: {outcome.status}")
    for col in ("metric", "value", "units", "gate", "verdict"):
        table.add_column(col)
    for name, value in shown.items():
        g = gates.get(name)
        verdict = "" if g is None else ("[green]PASS[/green]" if g.passed else "[red]FAIL[/red]")
        table.add_row(name, f"{value:.4g}", ev.units.get(name, ""), g.bound if g else "", verdict)
    console.print(table)
    c = outcome.cost
    if "steps" in c:
        console.print(f"cost: {c['wall_time_s']:.1f} s wall ({c['compile_s']:.1f} s compile, "
                      f"{c['stepping_s']:.1f} s stepping), {int(c['steps'])} steps, {int(c['n_particles'])} particles, "
                      f"{c['particle_steps_per_s']:.3g} particle-steps/s on {int(c['threads'])} threads")
    else:
        console.print(f"cost: {c['wall_time_s']:.1f} s wall")
    console.print(f"results: {outcome.results_path}")
    if (outcome.run_dir / "vtk").is_dir():
        console.print(f"vtk:     {outcome.run_dir / 'vtk' / 'series.pvd'}")


def _run(args, console: Console) -> int:
    from .runner import run_case  # numba import only for verbs that compute

    if args.threads is not None:
        import numba

        if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
            raise SolverError(f"--threads must be between 1 and {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(args.threads)
    case = case_mod.load(args.case, args.overrides)
    outcome = run_case(case, args.solver, args.out, console=console, progress=not args.quiet)
    _summary(outcome, console)
    if not outcome.completed:
        console.print(f"[red]{outcome.status}[/red]")
        return EXIT_ERROR
    return EXIT_OK if all(g.passed for g in outcome.gates) else EXIT_GATE


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    console = Console()
    err = Console(stderr=True)
    try:
        if args.verb == "list":
            return _list(args.what, console)
        return _run(args, console)
    except (CaseError, SolverError) as e:
        err.print(f"error: {e}", markup=False, highlight=False, soft_wrap=True)
        return EXIT_ERROR
    except KeyboardInterrupt:
        err.print("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
