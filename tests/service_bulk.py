"""Synthetic runs in bulk for the service's benchmarks: ``fill(engine, n)`` inserts ``n`` runs
of one project (with two metrics and two verdicts each) in a few statements per 10^4 runs,
spread over branches, cases, solver names and code identities, machines and commits as a
team's history would be: most runs on main, each solver's identity changing every few
dozen commits. No file is read: each run's blob is a few bytes of its own."""

from __future__ import annotations

import hashlib
import random
from datetime import datetime, timedelta, timezone

from sqlalchemy import Engine, insert

from sphbench.service.model import Blob, Branch, Commit, Machine, Metric, Project, Run, Solver, Verdict

BRANCHES = ["main", "feature/a", "feature/b", "release"]
CASES = [f"case{k:02d}" for k in range(12)]
SOLVERS = ["reference", "pysph", "splishsplash"]
MACHINES = ["ci-1", "ci-2", "laptop"]
CHUNK = 10_000


def fill(engine: Engine, n: int, project: str = "p", seed: int = 1) -> None:
    rng = random.Random(seed)
    commits = max(10, n // 50)
    identities = 20
    start = datetime(2026, 1, 1, tzinfo=timezone.utc)
    with engine.begin() as conn:
        conn.execute(insert(Project.__table__), [{"id": 1, "name": project, "private": False}])
        conn.execute(insert(Branch.__table__), [{"id": i + 1, "project_id": 1, "name": b} for i, b in enumerate(BRANCHES)])
        conn.execute(insert(Machine.__table__), [{"id": i + 1, "name": m, "description": m} for i, m in enumerate(MACHINES)])
        conn.execute(insert(Solver.__table__), [{"id": s * identities + k + 1, "name": name, "version": "1",
                                                  "identity": f"1+{k:04x}"}
                                                 for s, name in enumerate(SOLVERS) for k in range(identities)])
        conn.execute(insert(Commit.__table__), [{"id": c + 1, "project_id": 1, "hash": f"{c:040x}",
                                                  "date": (start + timedelta(hours=c)).isoformat()}
                                                 for c in range(commits)])
        for first in range(0, n, CHUNK):
            ids = range(first + 1, min(n, first + CHUNK) + 1)
            runs, blobs, metrics, verdicts = [], [], [], []
            for i in ids:
                commit = (i - 1) * commits // n            # history in order: commit dates rise with ids
                s = rng.randrange(len(SOLVERS))
                sha = hashlib.sha256(str(i).encode()).hexdigest()
                blobs.append({"sha256": sha, "size": 3, "data": b"abc"})
                runs.append({"id": i, "project_id": 1, "case": rng.choice(CASES),
                             "solver_id": s * identities + commit * identities // commits + 1,
                             "machine_id": rng.randrange(len(MACHINES)) + 1,
                             "branch_id": 1 if rng.random() < 0.7 else rng.randrange(2, len(BRANCHES) + 1),
                             "commit_id": commit + 1, "blob_sha256": sha, "run_key": sha[:20],
                             "parameters_digest": "ab" * 8, "overrides": "", "label": "synthetic", "status": "completed",
                             "run_created": "", "created": start + timedelta(seconds=i), "wall_s": 1.0, "compile_s": 0.1,
                             "stepping_s": 0.8 * (1 + 0.05 * rng.random()), "harness_s": 0.1, "steps": 1000,
                             "particle_steps_per_s": 1e6 * (1 + 0.05 * rng.random()), "threads": 2})
                for name, value, bound in (("err_l2", 0.02 * (1 + 0.1 * rng.random()), "<= 0.03"),
                                           ("speed_ratio", 0.01 * (1 + 0.1 * rng.random()), "<= 0.05")):
                    metrics.append({"run_id": i, "name": name, "value": value})
                    verdicts.append({"run_id": i, "metric": name, "value": value, "passed": True, "bound": bound,
                                     "source": "synthetic", "reported": False, "overridden": False})
            conn.execute(insert(Blob.__table__), blobs)
            conn.execute(insert(Run.__table__), runs)
            conn.execute(insert(Metric.__table__), metrics)
            conn.execute(insert(Verdict.__table__), verdicts)
