"""Side by side: every solver (and method) on the same 3D column and 3D dam break, one after
the other in one process, so they share the machine's state. Prints wall time, steps,
particle-steps/s, wall time per simulated second, each case's error metric and threads.

    .venv/bin/python scripts/side_by_side.py [--across-column 20] [--across-dam 12] [--out DIR]

Needs the extra: pip install -e '.[splishsplash]'. Quote ratios from one run.
"""

import argparse
import tempfile
from pathlib import Path

from rich.console import Console
from rich.table import Table

from sphbench import case as case_mod
from sphbench.runner import run_case

SOLVERS = [("reference", {}), ("splishsplash", {"solver.method": "wcsph"}), ("splishsplash", {"solver.method": "dfsph"})]


def side_by_side(across_column: int, across_dam: int, out: Path, console: Console) -> list[tuple]:
    """Run every solver on both cases; one (case, solver label, metric, value, outcome) per run."""
    # h/dx = 2 for every solver: SPlisHSPlasH's support is 4 radii = 2 dx whatever the scene says
    same = {"dimension": 3, "resolution.support_ratio": 2.0}
    cases = [("hydrostatic", "pressure_rel_l2", {**same, "resolution.particles_across": across_column}),
             ("dam_break", "front_rel_error_mm", {**same, "resolution.particles_across": across_dam})]
    rows = []
    for name, metric, over in cases:
        for solver, opts in SOLVERS:
            o = run_case(case_mod.load(name, {**over, **opts}), solver, out, console=console, progress=False)
            value = o.evaluation.metrics.get(metric, float("nan")) if o.evaluation else float("nan")
            label = f"{solver} {opts.get('solver.method', '')}".strip()
            console.print(f"done: {name} {label}: {o.status}")
            rows.append((name, label, metric, value, o))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across-column", type=int, default=20)
    ap.add_argument("--across-dam", type=int, default=12)
    ap.add_argument("--out", type=Path, default=Path(tempfile.mkdtemp(prefix="sphbench-side-")))
    args = ap.parse_args()
    console = Console(width=200)
    table = Table("case", "solver", "error metric", "value", "wall s", "steps", "particles", "particle-steps/s",
                  "wall s / sim s", "threads", "status", title="side by side (one process, one after the other)")
    for name, label, metric, value, o in side_by_side(args.across_column, args.across_dam, args.out, console):
        cost = o.cost
        table.add_row(name, label, metric, f"{value:.3g}", f"{cost['stepping_s']:.1f}", str(int(cost["steps"])),
                      str(int(cost["n_particles"])), f"{cost['particle_steps_per_s']:.3g}",
                      f"{cost['stepping_s'] / max(cost['simulated_s'], 1e-12):.1f}", str(int(cost["threads"])), o.status)
    console.print(table)


if __name__ == "__main__":
    main()
