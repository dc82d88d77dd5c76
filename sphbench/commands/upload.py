"""``sphbench upload``: every stored run of a results folder sent to a results service."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from rich.console import Console

from ..case import CaseError
from ..exit_codes import EXIT_BREACH, EXIT_ERROR, EXIT_NOTHING, EXIT_OK

TOKEN_ENV = "SPHBENCH_TOKEN"


def add_parser(sub):
    up = sub.add_parser("upload", help="send the runs of a results folder to a results service (sphbench server)",
                        description="Upload each completed run under RESULTS_DIR (its results.nc) to the service at "
                                    f"--to, with the write token in ${TOKEN_ENV}. One line per run: stored, already "
                                    "stored (the same file), refused: why, and any alert the run raised. Exit status: "
                                    "0 all stored, 1 an alert fired, 2 refused (bad token, bad file, server "
                                    "unreachable), 3 no run in the folder.")
    up.add_argument("results_dir", type=Path, metavar="RESULTS_DIR")
    up.add_argument("--to", required=True, metavar="URL", help="the service, e.g. http://127.0.0.1:8000")
    up.add_argument("--project", default=os.environ.get("SPHBENCH_PROJECT", "default"),
                    help="project on the service (default: $SPHBENCH_PROJECT, else 'default')")
    up.add_argument("--branch", help="branch the runs belong to (default: $SPHBENCH_BRANCH, else the branch "
                                     "checked out here, else 'unknown')")
    up.add_argument("--commit", help="commit the runs were made at (default: the run's own git commit, else "
                                     "the one checked out here)")
    up.add_argument("--tries", type=int, default=4, help="connection attempts per run (default 4; 0.5, 1, 2 s apart)")
    up.add_argument("--backoff", type=float, default=0.5, help=argparse.SUPPRESS)  # seconds before the 2nd try (tests)
    return up


def run(args, console: Console) -> int:
    from .. import store
    from ..service import client

    token = os.environ.get(TOKEN_ENV, "")
    if not token:
        raise CaseError(f"upload: no token: set ${TOKEN_ENV} to a write token of project {args.project!r} "
                        "(sphbench server token create)")
    if not args.results_dir.is_dir():
        raise CaseError(f"{args.results_dir}: no such results folder")
    if args.tries < 1:
        raise CaseError(f"--tries must be at least 1, got {args.tries}")
    branch = args.branch or os.environ.get("SPHBENCH_BRANCH") or client.branch_here() or "unknown"
    runs = store.runs(args.results_dir)
    code = EXIT_OK
    for r in runs:
        who = f"{r.case} / {r.solver} {r.run_key[:12]}"
        if not r.complete:
            console.print(f"{who}: not uploaded: {r.status}", markup=False, highlight=False)
            continue
        commit, date = (args.commit, "") if args.commit else client.commit_of(r.attrs)
        reply = client.post(args.to, args.project, token, r.results.read_bytes(), branch, commit, date,
                            tries=args.tries, backoff=args.backoff)
        line = reply.kind + (f": {reply.detail}" if reply.detail else "")
        line += "".join(f"; alert: {a['message']}" for a in reply.alerts)
        console.print(f"{who}: {line}", markup=False, highlight=False)
        if reply.kind in ("refused", "unreachable"):
            code = EXIT_ERROR
            if reply.kind == "unreachable" or reply.http_status == 401:
                break  # every other run would meet the same server, or the same token
        elif reply.alerts and code == EXIT_OK:
            code = EXIT_BREACH
    if not runs:
        console.print(f"nothing to upload: no run under {args.results_dir}", markup=False)
        return EXIT_NOTHING
    return code
