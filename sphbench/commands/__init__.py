"""The verbs of ``sphbench``, one module each: ``add_parser(subparsers)`` adds its subparser
and returns it, ``run(args, console)`` carries it out and returns the exit status. Each
imports what computes (numba, the runner) inside ``run``, so ``sphbench list`` stays fast."""

from __future__ import annotations

import importlib

# the order of ``sphbench --help``
VERBS = ("list", "run", "sweep", "scoreboard", "baseline", "gate", "stability", "check_solver", "export", "evaluate", "history",
         "compare", "publish", "serve", "report", "server", "upload")


def modules() -> list:
    return [importlib.import_module(f"{__name__}.{verb}") for verb in VERBS]
