"""The service's scoreboard, against the real server on SQLite and PostgreSQL: the runs of a tiny
scoreboard (one short hydrostatic column on the reference solver and the toy plugin, at 8 and 12
particles across, and once more with bounds between the reference's two runs) uploaded, the
service's times to each bound and to pass are those ``sphbench scoreboard`` computes from the
same results folder; a case with runs at one resolution only has no curve and says so; the page
shows the matrix and the error-cost figures."""

import contextlib
import io
import json
import math
import re

import pytest

from service_support import clone, db_url, postgres, server  # noqa: F401  (fixtures)
from sphbench import case as case_mod, cli, store
from sphbench.identity import PACKAGE
from sphbench.service import client
from test_service_dashboard import fetch

TOY = str(PACKAGE.parent / "tests" / "plugins" / "toy_solver")
SOLVERS = ("reference", "toy_solver:ToySolver")


def _scoreboard(argv: list[str]) -> dict:
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert cli.main([*argv, "--quiet", "--json"]) == 0
    return json.loads(text.getvalue())


def _crossing(doc: dict) -> dict[str, float]:
    """Bounds that the reference's column misses at 8 across and meets at 12 where its error
    falls (three digits: the bound a run stores is the case's own), loose elsewhere."""
    (ref,) = [e for e in doc["entries"] if e["solver"] == "reference"]
    coarse, fine = (r["metrics"] for r in ref["runs"])
    out = {}
    for metric in ref["time_to_bound_s"]:
        bound = float(f"{math.sqrt(coarse[metric] * fine[metric]):.3g}")
        out[metric] = bound if fine[metric] < bound < coarse[metric] else float(f"{10 * coarse[metric]:.3g}")
    return out


@pytest.fixture(scope="module")
def local_board(tmp_path_factory):
    """(results folder, ``sphbench scoreboard --json`` of it): the column at 8 and 12 across on
    both solvers, and the same column with bounds between the reference's two runs
    (``board_cross``) on the reference: six runs."""
    folder = tmp_path_factory.mktemp("cases")
    column = (PACKAGE.parent / "cases" / "hydrostatic.toml").read_text()
    for key, value in (("end", "0.3"), ("gravity_ramp", "0.1"), ("outputs", "3")):
        column = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", column)
    column = column.replace('tags = ["ci", "standard"]', 'tags = ["tiny"]')
    (folder / "board_column.toml").write_text(column)
    out = tmp_path_factory.mktemp("board")
    common = ["--cases", str(folder), "--resolutions", "8,12", "--out", str(out)]
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(TOY)
        mp.setattr(case_mod, "_FOLDERS", [])
        doc = _scoreboard(["scoreboard", "board_column", "--solvers", ",".join(SOLVERS), *common])
        for metric, bound in _crossing(doc).items():
            column, n = re.subn(rf"(\[gates\.{metric}\][^\n]*\nmax = )[^\n]*", rf"\g<1>{bound!r}", column)
            assert n == 1
        (folder / "board_cross.toml").write_text(column)
        doc["entries"] += _scoreboard(["scoreboard", "board_cross", "--solvers", "reference", *common])["entries"]
    return out, doc


def _same(served, local) -> bool:
    """A time as the service and ``--json`` write it: both none (not reached), or equal to the
    bounds' six printed digits."""
    return served is None if local is None or local != local else served == pytest.approx(local, rel=1e-6)


def _upload(server, out, tmp_path) -> None:
    token = server.token("p")
    runs = store.runs(out)
    assert len(runs) == 6
    for run in runs:
        assert client.post(server.url, "p", token, run.results.read_bytes(), "main", "abc12345").kind == "stored"
    # one run of another case at one resolution only: no curve
    coarse = next(r for r in runs if r.solver == "reference" and '= 8' in r.attrs.get("overrides", ""))
    lonely = clone(coarse.results, tmp_path / "lonely", attrs={"case": "lonely"})
    assert client.post(server.url, "p", token, lonely.read_bytes(), "main", "abc12345").kind == "stored"


def test_the_service_scoreboard_is_the_one_sphbench_scoreboard_computes(server, local_board, tmp_path):
    out, doc = local_board
    _upload(server, out, tmp_path)
    status, kind, body = fetch(f"{server.url}/api/v1/projects/p/scoreboard?branch=main")
    assert (status, kind) == (200, "application/json")
    served = json.loads(body)
    assert served["commit"] == "abc12345" and served["cases"] == ["board_column", "board_cross", "lonely"]
    got = {(e["case"], e["solver"]): e for e in served["entries"]}
    local = {(e["case"], e["solver"]): e for e in doc["entries"]}
    assert set(got) == set(local) == {*(("board_column", s) for s in SOLVERS), ("board_cross", "reference")}
    for key, mine in local.items():
        theirs = got[key]
        assert theirs["time_to_pass_s"]["state"] == mine["time_to_pass_s"]["state"], key
        assert _same(theirs["time_to_pass_s"]["cost"], mine["time_to_pass_s"]["cost"]), key
        assert theirs["verdict"] == mine["verdict"]
        assert set(theirs["time_to_bound_s"]) == set(mine["time_to_bound_s"])
        for metric, reach in mine["time_to_bound_s"].items():
            assert theirs["time_to_bound_s"][metric]["state"] == reach["state"], (key, metric)
            assert _same(theirs["time_to_bound_s"][metric]["cost"], reach["cost"]), (key, metric)
            assert theirs["time_to_bound_s"][metric]["reported"] == reach["reported"]
        assert [r["wall_time_s"] for r in theirs["runs"]] == [r["wall_time_s"] for r in mine["runs"]]
        assert [r["particles_across"] for r in theirs["runs"]] == [8, 12]
        assert all(r["run"].startswith("/api/v1/projects/p/runs/") for r in theirs["runs"])
    # between the reference's two runs: the bound met where the log-log curve crosses it
    assert got[("board_cross", "reference")]["time_to_pass_s"]["state"] == "reached"
    # the toy's column carries the exact hydrostatic pressure: it passes at the cheaper resolution
    assert got[("board_column", "toy_solver:ToySolver")]["time_to_pass_s"]["state"] == "at or below the coarsest run"
    assert served["one_resolution"] == [{"case": "lonely", "solver": "reference", "particles_across": 8}]

    status, kind, page = fetch(f"{server.url}/projects/p/scoreboard?branch=main")
    assert (status, kind) == (200, "text/html")
    matrix = page.split("<table>")[1]
    assert all(f"<th>{s}</th>" in matrix for s in SOLVERS) and 'href="#board_column"' in matrix
    assert "pass: &lt;= " in matrix and "one resolution (8 across): no curve" in matrix
    section = page.split('<h2 id="board_column">')[1].split("<h2")[0]
    titles = re.findall(r"<svg[^>]*><title>([^<]+)</title>", section)
    gated = sorted(m for m, r in local[("board_column", "reference")]["time_to_bound_s"].items() if not r["reported"])
    assert titles == [f"board_column: |{m}| against run time" for m in gated]
    assert section.count('class="bound"') >= len(gated) and section.count("<circle") >= 2 * len(gated)
    assert "no error-cost curve" in page.split('<h2 id="lonely">')[1]
    assert 'href="/projects/p/scoreboard?branch=main"' in fetch(f"{server.url}/projects/p")[2]
    assert fetch(f"{server.url}/api/v1/projects/p/scoreboard?branch=nope")[0] == 404
    assert fetch(f"{server.url}/api/v1/projects/p/scoreboard?commit=zz")[0] == 400
    assert json.loads(fetch(f"{server.url}/api/v1/projects/p/scoreboard?commit=abc1")[2])["commit"] == "abc12345"


def test_a_stored_run_names_its_resolution_and_contender_from_its_overrides_else_its_label():
    from types import SimpleNamespace

    from sphbench.service import board

    def run(overrides, label="column 2D 20 across"):
        return SimpleNamespace(overrides=overrides, label=label, solver=SimpleNamespace(name="pysph"))

    schemed = '[set]\n"resolution.particles_across" = 12\n"solver.scheme" = "edac"\n'
    assert board.settings(run(schemed)) == (12, 'pysph[scheme="edac"]', ())
    assert board.settings(run("")) == (20, "pysph", ())  # at the case's own resolution: the label says it
    shorter = '[set]\n"time.end" = 0.2\n'
    assert board.settings(run(shorter, "column 2D 16 across, time.end=0.2")) == (16, "pysph (time.end=0.2)",
                                                                                 (("time.end", "0.2"),))
    assert board.settings(run("", "column"))[0] is None  # no resolution known: left out, and counted
