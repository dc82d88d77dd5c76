"""Command line: ``sphbench list``, ``run``, ``sweep`` and ``gate`` (exit codes in ``sphbench.ci``).

Exit status of ``run``: 0 the run completed and every gate holds; 1 it completed but a gate
is breached; 2 bad input (case file, override, solver) or the run failed or went unstable.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from . import __version__, case as case_mod, solvers
from .case import CaseError
from .solvers import SolverError
from .kinds import get as get_kind

EXIT_OK, EXIT_GATE, EXIT_ERROR = 0, 1, 2


def _dask_options(verb) -> None:
    verb.add_argument("--workers", type=int, metavar="N",
                      help="run on a Dask LocalCluster of N worker processes on this machine")
    verb.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask scheduler (tcp://host:port)")
    verb.add_argument("--threads", type=int, metavar="N",
                      help="compute threads per run (default: every core serially; cores / N with --workers; "
                           "1 with --scheduler)")


def _executor(args) -> dict:
    """The executor options of a verb: serial, a LocalCluster or a scheduler."""
    from .executor import default_threads

    if args.workers is not None and args.scheduler is not None:
        raise CaseError("give --workers or --scheduler, not both")
    if args.workers is not None and args.workers < 1:
        raise CaseError(f"--workers must be at least 1, got {args.workers}")
    if args.threads is not None and args.threads < 1:
        raise CaseError(f"--threads must be at least 1, got {args.threads}")
    threads = args.threads or (default_threads(args.workers) if args.workers else (1 if args.scheduler else None))
    return {"workers": args.workers, "scheduler": args.scheduler, "threads": threads}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphbench", description="Validation and benchmark suite for SPH solvers.")
    p.add_argument("--version", action="version", version=f"sphbench {__version__}")
    sub = p.add_subparsers(dest="verb", required=True)

    ls = sub.add_parser("list", help="list cases, solvers, kinds, or a solver's options",
                        description="list cases (name, kind, tags, where it comes from, description), solvers, "
                                    "validation kinds, or 'list options SOLVER' (name, type, default, meaning).")
    ls.add_argument("what", choices=["cases", "solvers", "kinds", "options"])
    ls.add_argument("solver", nargs="?", help="with 'options': the solver whose options to list")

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
    run.add_argument("--max-wall", type=float, metavar="S", help="end the run as 'failed: budget' after S s of wall time")
    run.add_argument("--max-steps", type=int, metavar="N", help="end the run as 'failed: budget' after N steps")
    run.add_argument("--json", action="store_true", help="print one JSON summary instead of tables")
    sw = sub.add_parser("sweep", help="run the product of listed values; metrics against spacing with fitted order",
                        description="Run CASE for every combination of the listed values (each stored as usual; "
                                    "identical runs already in --out are reused), then print each metric against "
                                    "particle spacing with the least-squares order of convergence; with several "
                                    "solvers, one side-by-side table of errors and costs. Exit status: 0 all runs "
                                    "completed (or were refused: a solver that cannot model the scene), 2 a run "
                                    "failed or went unstable, or bad input.")
    sw.add_argument("case")
    sw.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="values to sweep, parsed as TOML, e.g. resolution.particles_across=10,20,40 (repeatable)")
    sw.add_argument("--solver", default="reference",
                    help="a solver, or several side by side: reference,pysph[scheme=edac] (options in brackets, "
                         "key=value separated by ';'); each runs every combination, one after the other")
    sw.add_argument("--out", type=Path, default=Path("reports"))
    sw.add_argument("--force", action="store_true", help="rerun even where an identical run exists")
    sw.add_argument("--quiet", action="store_true")
    sw.add_argument("--json", action="store_true", help="print one JSON summary instead of tables")
    _dask_options(sw)
    bl = sub.add_parser("baseline", help="record a solver's own validated ensemble of series, for series gates",
                        description="baseline record CASE... runs each case --runs times with the initial lattice "
                                    "jittered by --jitter dx (seeds 0..runs-1) and stores the ensemble mean and "
                                    "spread of every observed series in <out>/baselines/<case>/<solver>.nc, for "
                                    "the case's [gates.series] (sphbench gate --baseline <out>). Exit status: 0 "
                                    "recorded, 2 a run did not complete or bad input.")
    bl.add_argument("action", choices=["record"])
    bl.add_argument("cases", nargs="+")
    bl.add_argument("--solver", default="reference")
    bl.add_argument("--runs", type=int, default=5, help="ensemble size (default 5; at least 3)")
    bl.add_argument("--jitter", type=float, default=1e-3, help="initial displacement, fraction of dx (default 1e-3)")
    bl.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    bl.add_argument("--out", type=Path, default=Path("baseline"), help="baseline folder (default: baseline/)")
    bl.add_argument("--force", action="store_true", help="rerun even where an identical run exists")
    bl.add_argument("--quiet", action="store_true")
    _dask_options(bl)
    gt = sub.add_parser("gate", help="run cases (or read results) and judge their gates, for CI",
                        description="Run the named cases (default: every case tagged 'ci') and evaluate their "
                                    "gates, or with --from judge results already on disk. Exit status: 0 every "
                                    "gate holds, 1 a gate is breached, 2 a run failed or went unstable, "
                                    "3 nothing to evaluate.")
    gt.add_argument("cases", nargs="*")
    gt.add_argument("--tag", help="select cases by tag (default: ci when no case is named)")
    gt.add_argument("--solver", default="reference")
    gt.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    gt.add_argument("--out", type=Path, default=Path("reports"), help="where runs are written (default: reports/)")
    gt.add_argument("--from", dest="from_dir", type=Path, help="judge results in this folder, run nothing")
    gt.add_argument("--baseline", type=Path, help="results folder holding the baseline runs (relative gates) and "
                                                  "recorded ensembles (series gates)")
    gt.add_argument("--baseline-solver", metavar="SOLVER",
                    help="judge series against the ensemble recorded for SOLVER (default: the solver gated), "
                         "e.g. a development build against the released solver's ensemble")
    gt.add_argument("--junit", type=Path, help="write JUnit XML here")
    gt.add_argument("--force", action="store_true", help="rerun even where a run with the same run key is stored")
    gt.add_argument("--allow-overrides", action="store_true",
                    help="let --set gates.… change bounds (marked 'overridden' in the table, results and JUnit)")
    gt.add_argument("--quiet", action="store_true")
    gt.add_argument("--json", action="store_true", help="print one JSON summary instead of gate lines")
    _dask_options(gt)
    st = sub.add_parser("stability", help="stable / unstable / failed over a grid of one or two varied keys",
                        description="Run CASE over the grid of one or two --vary KEY=V1,V2,... (reusing stored "
                                    "runs), print the map (stable with its error, unstable with the time, failed) "
                                    "and write it to <out>/stability/. Exit status 0, or 2 on bad input.")
    st.add_argument("case")
    st.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...")
    st.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a fixed override for every cell (repeatable)")
    st.add_argument("--solver", default="reference")
    st.add_argument("--out", type=Path, default=Path("reports"))
    st.add_argument("--max-wall", type=float, default=300.0, metavar="S", help="budget per run (default 300 s)")
    st.add_argument("--quiet", action="store_true")
    _dask_options(st)
    cs = sub.add_parser("check-solver", help="drive a solver through the contract on a tiny scene, report violations",
                        description="Run solver NAME on a tiny resting column and check every rule of the solver "
                                    "contract (frame shapes, dtypes, times, particle order, units, stats), one line "
                                    "each. Exit status: 0 every rule holds, 2 a rule is broken or the solver failed.")
    cs.add_argument("solver")
    ex = sub.add_parser("export", help="write a case's scene (scene.json, initial.vtu) for a solver that is a program",
                        description="Write CASE's scene without running anything: DIR/scene.json (every parameter "
                                    "in SI units) and DIR/initial.vtu (fluid particles, kind 0, and wall particles, "
                                    "kind 1, with velocity, density, pressure, mass). Exit status 0, or 2.")
    ex.add_argument("case")
    ex.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ex.add_argument("--out", type=Path, required=True, help="folder for scene.json and initial.vtu")
    ev = sub.add_parser("evaluate", help="validate frames written by any program against a case",
                        description="Read the frames at --frames (a .pvd series, or a folder of .vtu / .vtp / .vtk "
                                    "files), validate them as CASE's observer does for a run, write results.nc and "
                                    "print metrics and gates. Exit status: 0 gates hold, 1 a gate is breached, 2 the "
                                    "frames cannot be used (missing fields, wrong particle count, non-finite values, "
                                    "no frames) or bad input.")
    ev.add_argument("case")
    ev.add_argument("--frames", type=Path, required=True, metavar="PATH")
    ev.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ev.add_argument("--dt", type=float, help="s per frame number, when neither a .pvd nor field data gives the time")
    ev.add_argument("--field", action="append", default=[], metavar="OURS=THEIRS",
                    help="a point-data name in the files, e.g. pressure=p (repeatable)")
    ev.add_argument("--solver-name", default="external", help="name the results are stored under (default external)")
    ev.add_argument("--out", type=Path, default=Path("reports"), help="results folder (default: reports/)")
    ev.add_argument("--json", action="store_true", help="print one JSON summary instead of tables")
    hs = sub.add_parser("history", help="every metric and the speed over commits, per case, solver and machine",
                        description="Read the results folders (--from, repeatable; default reports/) and print, for "
                                    "each case, solver, machine and parameter set, the gated metrics and particle-"
                                    "steps/s of every completed run, ordered by commit date. Exit status 0, 3 when "
                                    "there is nothing, 2 on bad input.")
    hs.add_argument("cases", nargs="*")
    hs.add_argument("--from", dest="from_dirs", action="append", type=Path, default=[], metavar="DIR")
    cp = sub.add_parser("compare", help="two results folders (or two commits in one) side by side, with verdicts",
                        description="Compare the runs of the same case, solver and parameters in A and B (folders; "
                                    "with --in DIR, commit prefixes within DIR): each metric A, B, ratio, verdict. "
                                    "Exit status: 0 nothing got worse, 1 an accuracy metric got worse beyond "
                                    "--tolerance or the speed dropped beyond --max-slowdown, 3 nothing matches, "
                                    "2 bad input.")
    cp.add_argument("a")
    cp.add_argument("b")
    cp.add_argument("--in", dest="within", type=Path, metavar="DIR", help="A and B are commits of runs in DIR")
    cp.add_argument("--tolerance", default="1%", help="how much worse an accuracy metric may get (default 1%%)")
    cp.add_argument("--max-slowdown", default="10%", help="how much slower B may be (default 10%%)")
    cp.add_argument("--junit", type=Path, help="write JUnit XML here")
    pb = sub.add_parser("publish", help="a static site of results: index, a page per case with history, stability",
                        description="Read the results folders (--from, repeatable; default reports/) and write a "
                                    "static site to --out: index.html (cases and solvers with their latest verdicts, "
                                    "failed runs), cases/<case>.html (figures, history plots, speed against error), "
                                    "stability.html. It opens offline; any static host serves it.")
    pb.add_argument("--from", dest="from_dirs", action="append", type=Path, default=[], metavar="DIR")
    pb.add_argument("--out", type=Path, required=True, help="the site folder")
    pb.add_argument("--title", help="site title (default: sphbench results)")
    sv = sub.add_parser("serve", help="serve a site (or a results folder, republished as runs land) on 127.0.0.1",
                        description="Serve FOLDER over HTTP: a published site as it is, or a results folder "
                                    "published into FOLDER/site and republished whenever a run starts or ends. "
                                    "Binds 127.0.0.1 unless --host says otherwise; Ctrl-C stops it (exit 0).")
    sv.add_argument("folder", type=Path)
    sv.add_argument("--port", type=int, default=8000, help="port (default 8000; 0 picks a free one)")
    sv.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    sv.add_argument("--interval", type=float, default=2.0, metavar="S", help="seconds between checks for new results")
    rp = sub.add_parser("report", help="write one self-contained HTML page from the runs in --out",
                        description="Read <out>/runs/**/results.nc and write <out>/index.html (inline figures, "
                                    "no network, no JavaScript).")
    rp.add_argument("--out", type=Path, default=Path("reports"))
    rp.add_argument("--title", help="page title (default: sphbench report)")
    rp.add_argument("--baseline", type=Path, help="draw each gated series over the ensemble recorded in this folder")
    run.add_argument("--report", action="store_true", help="refresh <out>/index.html after the run")
    for verb in (ls, run, sw, gt, st):
        verb.add_argument("--cases", dest="cases_dirs", action="append", type=Path, default=[], metavar="DIR",
                          help="a folder of case files, searched before $SPHBENCH_CASES and the standard cases "
                               "(repeatable)")
    return p


def _report(args, console: Console) -> int:
    from . import store
    from .report import build

    if not store.runs(args.out):
        raise CaseError(f"no runs under {args.out}/runs: nothing to report")
    console.print(f"report: {build(args.out, args.title, args.baseline)}")
    return EXIT_OK


def _stability(args, console: Console) -> int:
    from .stability import grid, stability_map

    if any("," in o.partition("=")[2] and "[" not in o for o in args.overrides):
        raise CaseError("stability --set takes one value; list values with --vary")
    ds = stability_map(args.case, args.vary, args.solver, args.out, console, not args.quiet,
                       fixed=args.overrides, max_wall=args.max_wall, **_executor(args))
    corner, cols, rows = grid(ds)
    table = Table(corner, *cols, title=f"stability of {args.case} on {args.solver} (stable: {ds.attrs['error_metric']})")
    style = {"stable": "green", "unstable": "red", "failed": "yellow"}
    for label, cells in rows:
        table.add_row(label, *[f"[{style[v]}]{v}[/{style[v]}] {detail}" for v, detail in cells])
    console.print(table)
    console.print(f"map: {ds.attrs['path']}")
    return EXIT_OK


def _fraction(text: str, what: str) -> float:
    """'10%' or '0.1' -> 0.1."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise CaseError(f"{what} {text!r}: expected a percentage such as 10%") from None
    if not 0 <= value < 10:
        raise CaseError(f"{what} {text!r}: expected a percentage between 0% and 1000%")
    return value


def _history(args, console: Console) -> int:
    from . import history

    lines = history.lines(history.points(args.from_dirs or [Path("reports")], args.cases))
    for (case, solver, machine, digest), pts in lines.items():
        gated = [m for m in pts[-1].gates if m in pts[-1].metrics] or sorted(pts[-1].metrics)[:4]
        shown = [*[m for m in gated if m != history.SPEED], history.SPEED]
        table = Table("commit", "date", "solver identity", *shown,
                      title=f"{case} / {solver} on {machine} (parameters {digest[:10]})")
        for p in pts:
            table.add_row(p.commit, p.when[:19], p.attrs.get("solver_version", ""),
                          *[f"{p.metrics.get(m, float('nan')):.4g}" for m in shown])
        console.print(table)
    if not lines:
        console.print("nothing to show: no completed runs", markup=False)
        return 3
    return EXIT_OK


def _compare(args, console: Console) -> int:
    from . import history

    tolerance, slowdown = _fraction(args.tolerance, "--tolerance"), _fraction(args.max_slowdown, "--max-slowdown")
    if args.within is not None:
        a_pts, b_pts = history.split_by_commit(history.points([args.within]), args.a, args.b)
    else:
        a_pts, b_pts = history.points([Path(args.a)]), history.points([Path(args.b)])
    comparisons = history.compare(a_pts, b_pts, tolerance, slowdown)
    style = {"worse": "red", "better": "green"}
    for c in comparisons:
        table = Table("metric", "A", "B", "B / A", "verdict", "note",
                      title=f"{c.case} / {c.solver} (parameters {c.digest[:10]})")
        for r in c.rows:
            s = style.get(r.verdict)
            table.add_row(r.metric, f"{r.a:.4g}", f"{r.b:.4g}", f"{r.ratio:.4g}",
                          f"[{s}]{r.verdict}[/{s}]" if s else r.verdict, r.detail)
        console.print(table)
    if args.junit:
        history.junit(comparisons, args.junit)
    code = history.exit_status(comparisons)
    worse = sum(r.worse for c in comparisons for r in c.rows)
    console.print(f"compared {len(comparisons)} case/solver pairs: {worse} worse" if comparisons else
                  "nothing to compare: no case, solver and parameters in both", markup=False)
    return code


def _check_solver(args, console: Console) -> int:
    from .contract import check

    checks = check(args.solver)
    for c in checks:
        word = "SKIP" if c.passed is None else ("PASS" if c.passed else "FAIL")
        console.print(f"{word}  {c.rule}{'' if c.passed or not c.detail else ': ' + c.detail}", markup=False)
    broken = sum(c.passed is False for c in checks)
    console.print(f"{args.solver}: {len(checks) - broken} of {len(checks)} rules hold", markup=False)
    return EXIT_OK if not broken else EXIT_ERROR


def _is_gate_key(override: str) -> bool:
    return override.partition("=")[0].strip().split(".")[0] == "gates"


def _gate_overrides(args, names: list[str]) -> list[str]:
    """The ``--set gates.…`` of a gate run: refused unless --allow-overrides, and each must
    name a metric of at least one selected case."""
    keys = [o for o in args.overrides if _is_gate_key(o)]
    if keys and not args.allow_overrides:
        raise CaseError(f"gate: --set {keys[0].partition('=')[0].strip()} rewrites a gate; gates are pinned to "
                        "the case files (explore with run/sweep, or pass --allow-overrides)")
    for o in keys:
        key = o.partition("=")[0].strip()
        if names and not any(case_mod.accepts(n, key) for n in names):
            raise CaseError(f"--set {key}: no metric of that name in the kinds of {', '.join(names)}")
    return keys


def _gate(args, console: Console) -> int:
    from . import ci, executor, store

    ci.check_names(args.cases)
    if args.from_dir is not None:
        if any(not _is_gate_key(o) for o in args.overrides):
            raise CaseError("gate --from judges stored runs: only --set gates.… (with --allow-overrides) applies")
        gate_keys = _gate_overrides(args, args.cases)
        runs = ci.collect(args.from_dir, args.cases, args.tag or (None if args.cases else "ci"))
        verdicts = [ci.judge_stored(r, gate_keys, args.baseline, args.baseline_solver) for r in runs]
    else:
        names = ci.select_cases(args.cases, args.tag)
        gate_keys = _gate_overrides(args, names)
        cases, tasks = [], []
        out = str(store.prepare(args.out).resolve())
        for name in names:
            keys = [o.partition("=")[0].strip() for o in args.overrides]
            skipped = [k for k in keys if not case_mod.accepts(name, k)]
            if skipped and not args.json:
                console.print(f"{name}: --set {', '.join(skipped)} does not apply to this kind, ignored", markup=False)
            kept = tuple(case_mod.parse_override(o) for o, k in zip(args.overrides, keys) if k not in skipped)
            cases.append(case_mod.load(name, list(kept)))  # validated before anything runs
            tasks.append(executor.Task(name, kept, args.solver, out, args.force, (), None, case_mod.added_folders()))
        options = _executor(args)
        tasks = [dataclasses.replace(t, threads=options["threads"]) for t in tasks]
        verdicts = []
        for case, done in zip(cases, executor.execute(tasks, options["workers"], options["scheduler"], console,
                                                      not (args.quiet or args.json))):
            if done.run_dir is None:
                verdicts.append(ci.CaseVerdict(case.name, args.solver, done.status, Path(out)))
                continue
            if not args.json:
                if done.reused:
                    console.print(f"{case.name}: reused {done.run_dir} (same run key; --force reruns)", markup=False)
                elif done.status != "completed":
                    console.print(f"{case.name}: {done.status}", markup=False)
            v = ci.verdict(store.read(done.run_dir), case, args.baseline, args.baseline_solver)
            v.notes += done.notes
            verdicts.append(v)
    code = ci.exit_status(verdicts)
    if args.junit:
        ci.junit(verdicts, args.junit)
    if args.json:
        _print_json(console, {"exit_status": code, "junit": str(args.junit) if args.junit else None, "verdicts": [
            {"case": v.case, "solver": v.solver, "status": v.status, "run": str(v.path), "gates": _gates_json(v.gates),
             "notes": v.notes, "overrides": v.overrides} for v in verdicts]})
        return code
    for v in verdicts:
        if not v.completed:
            console.print(f"{v.case:<16} {'(run)':<30} {v.status}  ERROR", markup=False)
        for g in v.gates:
            console.print(f"{v.case:<16} {g.metric:<30} {g.value:>11.4g}  {g.bound:<34} "
                          f"{'PASS' if g.passed else 'FAIL'}  margin {g.margin:+.1%}"
                          f"{'  overridden' if g.overridden else ''}", markup=False)
        for note in v.notes:
            console.print(f"{v.case:<16} {note}", markup=False)
    n = sum(len(v.gates) for v in verdicts)
    failed = sum(not g.passed for v in verdicts for g in v.gates)
    broken = sum(not v.completed for v in verdicts)
    console.print(f"total: {n - failed} passed, {failed} failed, {broken} runs failed, unstable or incomplete, "
                  f"{len(verdicts)} results", markup=False)
    if args.junit:
        console.print(f"junit: {args.junit}")
    if code == ci.EXIT_NOTHING:
        console.print("nothing to evaluate: no matching cases or results", markup=False)
    return code


def _sweep(args, console: Console) -> int:
    from .sweep import orders, run_sweep, split_solvers

    several = len(split_solvers(args.solver)) > 1
    if not args.sets and not several:
        raise CaseError("sweep needs at least one --set KEY=V1,V2,... (or several solvers: --solver a,b)")
    runs = run_sweep(args.case, args.sets, args.solver, args.out, args.force, console, not (args.quiet or args.json),
                     **_executor(args))
    code = EXIT_OK if all(r.status.startswith(("completed", "refused")) for r in runs) else EXIT_ERROR
    if args.json:
        _print_json(console, {
            "case": args.case, "solver": args.solver, "exit_status": code,
            "runs": [{"solver": r.solver, "overrides": r.overrides, "spacing_m": r.spacing, "status": r.status,
                      "metrics": r.metrics, "cost": r.cost, "wall_time_s": r.wall_time_s, "reused": r.reused,
                      "results": str(r.path)} for r in runs],
            "orders": [{"settings": o, "metric": m, "order": order} for o, m, order in orders(runs)]})
        return code
    if args.sets:
        _convergence_tables(args.case, runs, orders(runs), console)
    if several:
        _side_by_side_table(args.case, runs, console)
    else:
        cost = Table("settings", "dx (m)", "wall s", "run", title="runs")
        for r in runs:
            cost.add_row(_settings(r.overrides), f"{r.spacing:.3g}", f"{r.wall_time_s:.1f}",
                         "reused" if r.reused else (r.status if r.status != "completed" else "ran"))
        console.print(cost)
    for r in runs:
        for note in r.notes:
            console.print(f"{r.solver} {_settings(r.overrides)}: {note}", markup=False)
    return code


def _settings(overrides: dict) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in overrides.items()) or "-"


def _convergence_tables(case: str, runs, fits_list, console: Console) -> None:
    spacings = sorted({r.spacing for r in runs if r.spacing == r.spacing}, reverse=True)
    fits = {(tuple(o.items()), m): order for o, m, order in fits_list}

    def others(r):
        return (("solver", r.solver),) + tuple((k, str(v)) for k, v in r.overrides.items()
                                                if k != "resolution.particles_across")

    for metric in sorted({m for r in runs for m in r.metrics}):
        table = Table("settings", *[f"dx={s:.3g}" for s in spacings], "order", title=f"{case}: {metric}")
        for key in dict.fromkeys(others(r) for r in runs):
            by_dx = {r.spacing: r.metrics.get(metric) for r in runs if others(r) == key}
            cells = [f"{by_dx[s]:.3g}" if by_dx.get(s) is not None else "-" for s in spacings]
            order = fits.get((key, metric), float("nan"))
            table.add_row(escape(", ".join(f"{k.split('.')[-1]}={v}" for k, v in key)), *cells, f"{order:.2f}")
        console.print(table)


def _side_by_side_table(case: str, runs, console: Console) -> None:
    """One row per run: the case's gated metrics, then costs; stepping time against the first
    solver's at the same settings (runs went one after the other in this process)."""
    from . import case as case_mod

    gated = list(case_mod.load(case)["gates"]) or sorted({m for r in runs for m in r.metrics})
    gated = [m for m in gated if any(m in r.metrics for r in runs)]
    table = Table("solver", "settings", *gated, "wall s", "compile s", "stepping s", "steps", "particle-steps/s",
                  "wall s / sim s", "stepping vs first", "threads", "run", title=f"{case}: side by side")
    first: dict[tuple, float] = {}
    for r in runs:
        key = tuple(r.overrides.items())
        c = r.cost
        first.setdefault(key, c.get("stepping_s", float("nan")))
        rel = c.get("stepping_s", float("nan")) / first[key] if first[key] else float("nan")
        steps = c.get("steps", float("nan"))
        per_sim = c.get("wall_time_s", float("nan")) / c["simulated_s"] if c.get("simulated_s") else float("nan")
        table.add_row(escape(r.solver), _settings(r.overrides), *[f"{r.metrics[m]:.4g}" if m in r.metrics else "-" for m in gated],
                      *[f"{c.get(k, float('nan')):.1f}" for k in ("wall_time_s", "compile_s", "stepping_s")],
                      f"{steps:.0f}" if steps else "not reported", f"{c.get('particle_steps_per_s', float('nan')):.3g}",
                      f"{per_sim:.1f}", f"{rel:.2f}x", f"{c.get('threads', float('nan')):.0f}",
                      "reused" if r.reused else r.status)
    console.print(table)


def _gates_json(gates) -> list[dict]:
    return [{"metric": g.metric, "value": g.value, "bound": g.bound, "passed": g.passed, "margin": g.margin,
             "overridden": g.overridden} for g in gates]


def _print_json(console: Console, data: dict) -> None:
    """One JSON document on stdout; non-finite numbers become null (JSON has no NaN)."""
    import json
    import math

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    console.file.write(json.dumps(clean(data), indent=1, default=str) + "\n")


def _first_sentence(text: str) -> str:
    """Up to the first full stop that ends a sentence (not one of "sec.", "eqs.", "et al.")."""
    for m in re.finditer(r"\.(\s|$)", text):
        word = text[:m.start()].rsplit(None, 1)[-1].lstrip("([{\"'") if text[:m.start()].strip() else ""
        if word.lower() not in _ABBREVIATIONS and not re.fullmatch(r"[A-Z]", word):
            return text[:m.start() + 1]
    return text


_ABBREVIATIONS = {"sec", "secs", "eq", "eqs", "al", "fig", "figs", "e.g", "i.e", "cf", "vs", "ref", "approx", "no"}


def _list(args, console: Console) -> int:
    what = args.what
    if what == "options":
        if not args.solver:
            raise SolverError("list options needs a solver name, e.g. sphbench list options splishsplash")
        cls = solvers.get(args.solver)
        table = Table("option", "type", "default", "meaning", title=f"options of {args.solver} (keys of a case's solver table)")
        for name, opt in getattr(cls, "options", {}).items():
            table.add_row(name, opt.describe(), "-" if opt.default is None else repr(opt.default), opt.doc)
        console.print(table if table.row_count else f"{args.solver} takes no options")
        return EXIT_OK
    if what == "kinds":
        from . import kinds

        table = Table("kind", "module", "status", "metrics")
        for col in table.columns:
            col.overflow = "fold"
        for e in kinds.available():
            table.add_row(e.name, e.target, "available" if e.module else f"[red]unavailable[/red]: {e.error}",
                          ", ".join(e.module.METRICS) if e.module else "")
        console.print(table)
        return EXIT_OK
    if what == "cases":
        table = Table("name", "kind", "tags", "from", "description")
        for col in table.columns:
            col.overflow = "fold"  # never cut an error or a name at the terminal's width
        for name, path in case_mod.catalog().items():
            try:
                c = case_mod.load(name)
                table.add_row(name, c.kind, ", ".join(c.tags), case_mod.source(path), _first_sentence(c["description"]))
            except CaseError as e:
                table.add_row(name, "?", "", case_mod.source(path), f"[red]invalid: {escape(str(e))}[/red]")
    else:
        table = Table("name", "version", "status", "can model")
        for col in table.columns:
            col.overflow = "fold"
        for entry in solvers.available():
            if entry.cls is None:
                table.add_row(entry.name, "-", f"[red]unavailable[/red]: {escape(entry.error)}", "")
            else:
                table.add_row(entry.name, entry.cls().version(), "available", entry.cls.capabilities.describe())
    console.print(table, soft_wrap=False)  # piped output folds long cells instead of cutting them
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
        bound = "" if g is None else g.bound + (" (overridden)" if g.overridden else "")
        table.add_row(name, f"{value:.4g}", ev.units.get(name, ""), bound, verdict)
    console.print(table)
    c = outcome.cost
    phys = outcome.case.params.get("physics")
    if phys:
        b, k = phys["boundary"], phys["kernels"]
        console.print(f"scheme: viscosity {phys['viscosity']['kind']}, boundary {b['kind']}"
                      f"{' (' + b['slip'] + ')' if b['kind'] == 'wall_particles' else ''}, "
                      f"pressure gradient {phys['pressure_gradient']}, eos {phys['eos']['kind']}, "
                      f"kernels {k['density']}/{k['pressure']}/{k['viscosity']} (density/pressure/viscosity)")
    if "steps" in c:
        # a program run as an external solver reports neither its steps nor (unless described) its threads
        steps = (f"{int(c['steps'])} steps, {int(c['n_particles'])} particles, {c['particle_steps_per_s']:.3g} "
                 "particle-steps/s" if c["steps"] else f"steps not reported, {int(c['n_particles'])} particles")
        threads = f" on {int(c['threads'])} threads" if c["threads"] else ""
        harness = f", {c['harness_s']:.2f} s harness" if "harness_s" in c else ""
        console.print(f"cost: {c['wall_time_s']:.1f} s wall ({c['compile_s']:.1f} s compile, "
                      f"{c['stepping_s']:.1f} s stepping{harness}), {steps}{threads}")
    else:
        console.print(f"cost: {c['wall_time_s']:.1f} s wall")
    console.print(f"results: {outcome.results_path}")
    if (outcome.run_dir / "vtk").is_dir():
        console.print(f"vtk:     {outcome.run_dir / 'vtk' / 'series.pvd'}")


def _evaluate(args, console: Console) -> int:
    from .runner import evaluate_frames

    renames = {}
    for f in args.field:
        ours, sep, theirs = f.partition("=")
        if not sep or ours not in ("velocity", "density", "pressure", "kind") or not theirs:
            raise CaseError(f"--field {f!r}: expected velocity|density|pressure|kind=NAME")
        renames[ours] = theirs
    if args.dt is not None and not args.dt > 0:
        raise CaseError(f"--dt must be > 0, got {args.dt:g}")
    case = case_mod.load(args.case, args.overrides)
    outcome = evaluate_frames(case, args.frames, args.out, args.solver_name, args.dt, renames)
    return _report_outcome(outcome, args, console)


def _report_outcome(outcome, args, console: Console, report=None) -> int:
    """Print a run's (or an evaluation's) summary, or its JSON; its exit status."""
    code = EXIT_ERROR if not outcome.completed else (EXIT_OK if all(g.passed for g in outcome.gates) else EXIT_GATE)
    if args.json:
        ev = outcome.evaluation
        _print_json(console, {"case": outcome.case.name, "solver": outcome.solver, "status": outcome.status,
                              "exit_status": code, "metrics": ev.metrics if ev else {},
                              "units": ev.units if ev else {}, "gates": _gates_json(outcome.gates),
                              "cost": outcome.cost, "results": str(outcome.results_path),
                              "report": str(report) if report else None})
        return code
    _summary(outcome, console)
    if report:
        console.print(f"report: {report}")
    if not outcome.completed:
        console.print(f"[red]{outcome.status}[/red]")
    return code


def _run(args, console: Console) -> int:
    from .runner import run_case  # numba import only for verbs that compute

    if args.threads is not None:
        import numba

        if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
            raise SolverError(f"--threads must be between 1 and {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(args.threads)
    case = case_mod.load(args.case, args.overrides)
    outcome = run_case(case, args.solver, args.out, console=console, progress=not (args.quiet or args.json),
                       max_wall=args.max_wall, max_steps=args.max_steps)
    report = None
    if args.report:
        from .report import build

        report = build(args.out)
    return _report_outcome(outcome, args, console, report)


def main(argv: list[str] | None = None) -> int:
    from .executor import ExecutorError
    from .runner import Interrupted, handle_signals
    from .store import StoreError

    args = _parser().parse_args(argv)
    console = Console()
    if not console.is_terminal:  # a CI log or a pipe: whole lines, never wrapped at 80 columns
        console = Console(soft_wrap=True, width=max(console.width, 250))
    err = Console(stderr=True)

    def fail(msg: str) -> int:
        err.print(f"error: {msg}", markup=False, highlight=False, soft_wrap=True)
        return EXIT_ERROR

    restore = handle_signals()
    try:
        case_mod.add_case_folders(getattr(args, "cases_dirs", None) or [])
        if args.verb == "list":
            return _list(args, console)
        if args.verb == "sweep":
            return _sweep(args, console)
        if args.verb == "baseline":
            from .series_gates import record

            for path in record(args.cases, args.solver, args.runs, args.out, args.jitter, args.overrides, args.force,
                               console, not args.quiet, **_executor(args)):
                console.print(f"baseline: {path}", markup=False)
            return EXIT_OK
        if args.verb == "gate":
            return _gate(args, console)
        if args.verb == "stability":
            return _stability(args, console)
        if args.verb == "report":
            return _report(args, console)
        if args.verb == "check-solver":
            return _check_solver(args, console)
        if args.verb == "history":
            return _history(args, console)
        if args.verb == "export":
            from . import scenefile
            from .kinds import get as kind_of

            case = case_mod.load(args.case, args.overrides)
            if not getattr(kind_of(case.kind), "SIMULATES", True):
                raise CaseError(f"case {case.name!r} runs no solver: it has no scene to export")
            scene_json, initial = scenefile.write_scene(kind_of(case.kind).build_scene(case), args.out, case)
            console.print(f"scene:     {scene_json}\nparticles: {initial}", markup=False)
            return EXIT_OK
        if args.verb == "evaluate":
            return _evaluate(args, console)
        if args.verb == "publish":
            from .report import publish

            folders = args.from_dirs or [Path("reports")]
            for f in folders:
                if not (Path(f) / "runs").is_dir():
                    raise CaseError(f"{f}: no runs/ folder: nothing to publish")
            console.print(f"site: {publish(folders, args.out, args.title)}")
            return EXIT_OK
        if args.verb == "serve":
            from .serve import serve

            try:
                serve(args.folder, args.port, args.host, args.interval, console)
            except (KeyboardInterrupt, Interrupted):  # a signal before serving began
                pass
            console.print("stopped", markup=False)
            return EXIT_OK
        if args.verb == "compare":
            return _compare(args, console)
        return _run(args, console)
    except (CaseError, SolverError, StoreError, ExecutorError) as e:
        return fail(str(e))
    except OSError as e:  # a folder or file that cannot be read or written
        where = f"{e.filename}: " if e.filename else ""
        return fail(f"{where}{e.strerror or e}")
    except Interrupted as e:
        if e.outcome is not None:
            err.print(f"{e.outcome.case.name}: {e.outcome.status}; results kept: {e.outcome.results_path}",
                      markup=False, highlight=False, soft_wrap=True)
        else:
            err.print(f"interrupted by {e}", markup=False)
        return 128 + e.signum
    except KeyboardInterrupt:
        err.print("interrupted by SIGINT", markup=False)
        return 130
    except Exception as e:  # a bug: still one line and exit 2 (exit 1 means a breached gate)
        import tempfile
        import traceback

        fd, path = tempfile.mkstemp(prefix="sphbench-traceback-", suffix=".txt")
        with open(fd, "w") as f:
            f.write(traceback.format_exc())
        return fail(f"internal error {type(e).__name__}: {e} (traceback: {path}; please report it)")
    finally:
        restore()


if __name__ == "__main__":
    sys.exit(main())
