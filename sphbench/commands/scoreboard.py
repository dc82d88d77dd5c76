"""``sphbench scoreboard``: every standard case on every solver and scheme at three resolutions;
the time each takes to pass the case's gates, in one table and one page."""

from __future__ import annotations

import math
import shlex
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..case import CaseError
from ..exit_codes import EXIT_NOTHING, EXIT_OK
from ._common import cases_option, dask_options, executor_options, json_option, print_json


def add_parser(sub):
    sb = sub.add_parser("scoreboard", help="every standard case on every solver and scheme: time to pass its gates",
                        description="Run each case (default: every case tagged 'standard') on each contender "
                                    "(default: every installed solver, one per scheme) at three resolutions (default: "
                                    "the case's convergence study, else half, three quarters and all of its default), "
                                    "reusing stored runs with the same run key; then, from each error-cost curve, the "
                                    "run time (wall less compile) at which each gated metric meets its bound "
                                    "(interpolated on the log-log curve; 'not reached' when the finest run fails) and the time to pass every gate. "
                                    "Writes scoreboard.html into --out. Exit status: 0 the table was made (whatever "
                                    "the verdicts), 2 bad input, 3 nothing to put on it.")
    sb.add_argument("cases", nargs="*", help="case names (default: every case tagged 'standard')")
    sb.add_argument("--solvers", help="contenders, comma-separated, e.g. reference,pysph[scheme=\"edac\"] "
                                      "(default: every installed solver and scheme)")
    sb.add_argument("--resolutions", help="particles_across for every case, comma-separated, e.g. 10,20,40")
    sb.add_argument("--repeat", type=int, default=1, metavar="N",
                    help="run each N times (the first may be reused) and report the median time and the spread")
    sb.add_argument("--markdown", type=Path, metavar="FILE",
                    help="also write the tables as Markdown to FILE, with the command, date, machine and versions "
                         "(the docs' scoreboard is made this way)")
    sb.add_argument("--out", type=Path, default=Path("reports"))
    sb.add_argument("--quiet", action="store_true")
    json_option(sb)
    dask_options(sb)
    cases_option(sb)
    return sb


def run(args, console: Console) -> int:
    from ..scoreboard import contender, run_scoreboard
    from ..scoreboard_markdown import markdown
    from ..scoreboard_page import write_page
    from ..store import write_text_atomic

    if args.repeat < 1:
        raise CaseError(f"--repeat must be at least 1, got {args.repeat}")
    try:
        resolutions = [int(v) for v in args.resolutions.split(",")] if args.resolutions else None
    except ValueError:
        raise CaseError(f"--resolutions {args.resolutions!r}: expected integers separated by commas") from None
    if args.markdown and not args.markdown.parent.is_dir():
        raise CaseError(f"--markdown {args.markdown}: no folder {args.markdown.parent}")
    contenders = [contender(s) for s in _split(args.solvers)] if args.solvers else None
    quiet = args.quiet or args.json
    entries = run_scoreboard(args.cases or None, contenders, resolutions, args.out, args.repeat, console,
                             progress=not quiet, on_run=None if quiet else _progress(console), **executor_options(args))
    if not entries:
        console.print("nothing to put on the scoreboard", markup=False, highlight=False)
        return EXIT_NOTHING
    page = write_page(entries, args.out)
    if args.markdown:
        write_text_atomic(markdown(entries, _command(args)), args.markdown)
    if args.json:
        print_json(console, {"page": str(page), "entries": [_entry_json(e) for e in entries]})
        return EXIT_OK
    _table(entries, console)
    console.print(f"page: {page}", markup=False, highlight=False)
    return EXIT_OK


def _command(args) -> str:
    """The command line that makes this scoreboard again (``--markdown`` and ``--out`` as given)."""
    words = ["sphbench", "scoreboard", *args.cases]
    for flag, value in (("--solvers", args.solvers), ("--resolutions", args.resolutions), ("--out", args.out),
                        ("--markdown", args.markdown)):
        if value is not None:
            words += [flag, shlex.quote(str(value))]
    for folder in args.cases_dirs:
        words += ["--cases", shlex.quote(str(folder))]
    for flag, value in (("--workers", args.workers), ("--scheduler", args.scheduler), ("--threads", args.threads)):
        if value is not None:
            words += [flag, shlex.quote(str(value))]
    if args.repeat > 1:
        words += ["--repeat", str(args.repeat)]
    return " ".join(words)


def _split(text: str) -> list[str]:
    from ..sweep import _split_top

    return [p.strip() for p in _split_top(text) if p.strip()]


def _progress(console: Console):
    from ._common import run_line

    def line(case: str, r, n: int, total: int) -> None:
        run_line(console, n, total, f"{case} / {r.solver}, particles_across={r.overrides.get('resolution.particles_across')}",
                 r.status, "", r.wall_time_s, r.path.parent if r.reused else None)

    return line


def _spread(entry) -> str:
    """The wall times' spread (largest less smallest) of each run over ``--repeat``."""
    spreads = [r.cost.get("wall_time_spread_s", math.nan) for r in entry.runs]
    return ", ".join("-" if not math.isfinite(v) else f"{v:.2g}" for v in spreads) if entry.runs else "-"


def _table(entries, console: Console) -> None:
    repeated = any("wall_time_spread_s" in r.cost for e in entries for r in e.runs)
    columns = ["case", "solver", "particles across", "finest run", "time to pass (run time)", "stepping", "stable",
               "orders"]
    table = Table(*columns, *(["wall spread (s)"] if repeated else []),
                  title="scoreboard: the time to pass each case's gates")
    for e in entries:
        across = ", ".join(str(r.overrides.get("resolution.particles_across")) for r in e.runs)
        gated = [m for m in e.reach if m not in e.reported]
        orders = ", ".join(f"{m} {e.orders[m]:.2g}" for m in gated if math.isfinite(e.orders.get(m, math.nan)))
        table.add_row(e.case, escape(e.contender), across, escape(e.verdict), e.time_to_pass.text(),
                      "-" if e.refused else e.stepping_to_pass.text(),
                      "-" if e.refused else "yes" if e.stable else "no", orders or "-",
                      *([_spread(e)] if repeated else []))
    console.print(table)


def _entry_json(e) -> dict:
    return {"case": e.case, "solver": e.contender, "refused": e.refused or None, "stable": e.stable,
            "verdict": e.verdict,
            "time_to_pass_s": {"cost": e.time_to_pass.cost, "state": e.time_to_pass.state},
            "time_to_bound_s": {m: {"cost": r.cost, "state": r.state, "reported": m in e.reported}
                                for m, r in e.reach.items()},
            "stepping_to_bound_s": {m: {"cost": r.cost, "state": r.state} for m, r in e.reach_stepping.items()},
            "orders": e.orders,
            "runs": [{"particles_across": r.overrides.get("resolution.particles_across"), "status": r.status,
                      "metrics": r.metrics, "wall_time_s": r.wall_time_s, "cost": r.cost, "reused": r.reused,
                      "results": str(r.path) if r.path else None} for r in e.runs]}
