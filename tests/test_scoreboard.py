"""``sphbench scoreboard``: the time to a gate's bound on synthetic error-cost curves, and a
small scoreboard (two cases, the reference solver and a toy plugin, two low resolutions)
whose table, JSON and page are read back, and published."""

import json
import math
import re

import pytest

from sphbench import case as case_mod, cli, scoreboard
from sphbench.identity import PACKAGE
from sphbench.scoreboard import AT_COARSEST, NOT_REACHED, REACHED, time_to_bound
from sphbench.sweep import SweepRun

TOY = str(PACKAGE.parent / "tests" / "plugins" / "toy_solver")
CASES = PACKAGE.parent / "cases"


def test_a_bound_inside_the_curve_is_met_where_the_power_law_crosses_it():
    # error = 0.4 / cost^2: straight on log-log axes, so the interpolation is exact
    reach = time_to_bound([1.0, 2.0, 4.0], [0.4, 0.1, 0.025], {"max": 0.05})
    assert reach.state == REACHED and reach.cost == pytest.approx(math.sqrt(8.0), rel=1e-12)


def test_a_curve_that_never_meets_its_bound_is_not_reached():
    assert time_to_bound([1.0, 2.0, 4.0], [0.4, 0.2, 0.1], {"max": 0.05}).state == NOT_REACHED
    assert math.isnan(time_to_bound([1.0, 2.0], [0.4, 0.2], {"max": 0.05}).cost)


def test_a_curve_below_its_bound_everywhere_is_met_at_or_below_the_cheapest_run():
    reach = time_to_bound([3.0, 1.0, 2.0], [0.01, 0.03, 0.02], {"max": 0.05})  # any order of runs
    assert reach == scoreboard.Reach(1.0, AT_COARSEST) and reach.text() == "<= 1 s"


def test_a_non_monotone_curve_counts_from_its_last_failure():
    """Passing, then failing, then passing: the bound is met where the curve last crosses it."""
    reach = time_to_bound([1.0, 2.0, 4.0], [0.04, 0.08, 0.03], {"max": 0.05})
    g0, g1 = math.log(0.08 / 0.05), math.log(0.03 / 0.05)
    assert reach.state == REACHED
    assert reach.cost == pytest.approx(math.exp(math.log(2.0) + math.log(2.0) * g0 / (g0 - g1)), rel=1e-12)
    assert 2.0 < reach.cost < 4.0


def test_an_interval_gate_is_interpolated_on_the_value():
    reach = time_to_bound([1.0, 2.0, 4.0], [-0.3, -0.1, 0.02], {"within": [-0.05, 0.05]})
    assert reach.cost == pytest.approx(math.exp(math.log(2.0) * (1 + 0.05 / 0.08)), rel=1e-12)


def test_the_finest_run_decides_whatever_the_costs():
    """A coarse run that cost most (its compiling included) does not make a bound unreached;
    a finest run whose task died (no cost) does."""
    reach = time_to_bound([5.0, 2.0, 4.0], [0.5, 0.05, 0.02], {"max": 0.1}, resolutions=[10, 20, 40])
    assert reach.state == REACHED and 2.0 < reach.cost < 5.0
    assert time_to_bound([1.0, 2.0, math.nan], [0.5, 0.05, 0.5], {"max": 0.1}, [10, 20, 40]).state == NOT_REACHED


def test_a_zero_cost_is_no_point_on_the_curve_and_a_solver_without_stepping_times_says_so(monkeypatch):
    assert time_to_bound([0.5, 0.0], [0.1, 0.01], {"max": 0.05}, [10, 20]).state == NOT_REACHED
    monkeypatch.setattr(scoreboard, "metric_gates", lambda _: {"e": {"max": 0.05}})
    monkeypatch.setattr(case_mod, "load", lambda name: {"gates": {}})
    entry = scoreboard.entry_from_runs("c", "s", [_run(10, 1.0, 0.0, 0.1), _run(20, 2.0, 0.0, 0.01)])
    assert entry.time_to_pass.state == REACHED and entry.stepping_to_pass.text() == "not reported"


def test_a_run_without_a_value_fails_at_its_cost_and_the_next_passing_run_meets_the_bound():
    reach = time_to_bound([1.0, 2.0, 4.0], [0.01, math.nan, 0.02], {"max": 0.05})
    assert reach == scoreboard.Reach(4.0, REACHED)


def test_time_to_pass_is_the_slowest_gated_metric_and_none_when_every_gate_is_reported():
    e = scoreboard.Entry("c", "s", [], reach={"a": scoreboard.Reach(2.0, REACHED), "b": scoreboard.Reach(5.0, REACHED),
                                              "r": scoreboard.Reach(math.nan, NOT_REACHED)}, reported=("r",))
    assert e.time_to_pass == scoreboard.Reach(5.0, REACHED)  # a reported gate does not hold it back
    e.reported = ("a", "b", "r")
    assert e.time_to_pass.state == scoreboard.NO_GATE and e.time_to_pass.text() == "no gated metric"


def test_a_scheme_that_needs_its_own_settings_carries_them(monkeypatch):
    plain = scoreboard.contender("reference")
    assert plain.spec == plain.label == "reference"

    class Schemed:
        scene_overrides = {"tvf": {"physics.density.kind": "summation", "physics.density.delta": 0.0}}

    monkeypatch.setattr(scoreboard.solvers, "get", lambda name: Schemed)
    tvf, other = scoreboard.contender('peer[scheme="tvf"]'), scoreboard.contender('peer[scheme="edac"]')
    mine = scoreboard.contender('peer[scheme="tvf"; physics.density.kind="continuity"]')
    assert scoreboard.split_solvers(mine.spec)[0].overrides()["physics.density.kind"] == "continuity"  # the user's win
    assert tvf.label == 'peer[scheme="tvf"]' and other.spec == other.label
    (spec,) = scoreboard.split_solvers(tvf.spec)
    assert spec.overrides() == {"solver.scheme": "tvf", "physics.density.kind": "summation",
                                "physics.density.delta": 0.0}
    assert scoreboard.resolutions_for("hydrostatic") == [10, 20, 40]  # its convergence study
    assert scoreboard.resolutions_for("dam_break") == [15, 22, 30]  # half, three quarters, all of 30


def _run(across, wall, stepping, value, status="completed"):
    return SweepRun({"resolution.particles_across": across}, 1.0 / across, status, {"e": value, "d": value},
                    wall, False, None, cost={"stepping_s": stepping})


def test_repeated_runs_take_the_median_time_and_keep_the_spread_and_the_first_numbers():
    first = [_run(10, 3.0, 2.0, 0.1), _run(20, 9.0, 8.0, 0.02)]
    again = [_run(10, 1.0, 0.5, 0.1), _run(20, 7.0, 6.0, 0.02)]
    third = [_run(10, 2.0, 1.5, 0.1), _run(20, math.nan, math.nan, math.nan, "failed: worker died")]
    runs = scoreboard.median_runs([first, again, third])
    assert [r.wall_time_s for r in runs] == [2.0, 8.0]  # a repetition without a time is left out
    assert [r.cost["stepping_s"] for r in runs] == [1.5, 7.0]
    assert [r.cost["wall_time_spread_s"] for r in runs] == [2.0, 2.0]
    assert runs[1].metrics == first[1].metrics and runs[1].status == "completed"
    with pytest.raises(ValueError):  # repetitions of different lengths are a bug, not a median
        scoreboard.median_runs([first, again[:1]])


def test_the_time_to_pass_leaves_compiling_out(monkeypatch):
    """A coarse run that found a cold cache (20 s of compile before 1 s of stepping) costs its
    run time, 1.5 s: the curve does not run backwards and the bound is met between the runs."""
    monkeypatch.setattr(scoreboard, "metric_gates", lambda _: {"e": {"max": 0.05}})
    monkeypatch.setattr(case_mod, "load", lambda name: {"gates": {}})
    cold = _run(10, 21.5, 1.0, 0.1)
    cold.cost["compile_s"] = 20.0
    entry = scoreboard.entry_from_runs("c", "s", [cold, _run(20, 6.0, 5.5, 0.01)])
    assert scoreboard.run_time(cold) == 1.5
    assert entry.time_to_pass.state == REACHED and 1.5 < entry.time_to_pass.cost < 6.0


def test_orders_are_fitted_for_errors_bounded_above_only(monkeypatch):
    gates = {"e": {"max": 0.05}, "d": {"within": [-0.1, 0.1]}}
    monkeypatch.setattr(scoreboard, "metric_gates", lambda _: gates)
    monkeypatch.setattr(case_mod, "load", lambda name: {"gates": {}})
    entry = scoreboard.entry_from_runs("c", "s", [_run(20, 4.0, 3.0, 0.025), _run(10, 1.0, 0.5, 0.1)])
    assert entry.orders == {"e": pytest.approx(2.0)}  # an interval is no error falling to zero


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """Two tiny cases, short runs of the standard ones, in a folder of their own."""
    folder = tmp_path_factory.mktemp("cases")
    column = (CASES / "hydrostatic.toml").read_text()
    column = re.sub(r"(?m)^end = .*$", "end = 0.3", column)
    column = re.sub(r"(?m)^gravity_ramp = .*$", "gravity_ramp = 0.1", column)
    column = re.sub(r"(?m)^outputs = .*$", "outputs = 3", column)
    (folder / "board_column.toml").write_text(column.replace('tags = ["ci", "standard"]', 'tags = ["tiny"]'))
    channel = (CASES / "poiseuille.toml").read_text()
    channel = re.sub(r"(?m)^end = .*$", "end = 0.3", channel)
    channel = re.sub(r"(?m)^outputs = .*$", "outputs = [0.1, 0.3]", channel)
    (folder / "board_channel.toml").write_text(channel)
    return folder


def test_a_small_scoreboard_reads_back_as_table_json_and_page(board, tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(TOY)
    monkeypatch.setattr(case_mod, "_FOLDERS", [])  # --cases adds the folder for this test alone
    argv = ["scoreboard", "board_column", "board_channel", "--cases", str(board), "--solvers",
            "reference,toy_solver:ToySolver", "--resolutions", "8,12", "--out", str(tmp_path), "--quiet"]
    assert cli.main(argv + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    got = {(e["case"], e["solver"]): e for e in doc["entries"]}
    assert set(got) == {(c, s) for c in ("board_column", "board_channel") for s in ("reference", "toy_solver:ToySolver")}
    toy_column = got[("board_column", "toy_solver:ToySolver")]
    # the toy's column carries the exact hydrostatic pressure: it passes at the cheaper resolution
    assert toy_column["time_to_pass_s"]["state"] == AT_COARSEST and toy_column["verdict"] == "pass"
    assert [r["particles_across"] for r in toy_column["runs"]] == [8, 12]
    assert got[("board_channel", "toy_solver:ToySolver")]["refused"]  # no body force: a row saying why
    ref = got[("board_column", "reference")]
    assert all(r["status"] == "completed" and r["wall_time_s"] > 0 for r in ref["runs"])
    assert set(ref["time_to_bound_s"]) >= {"pressure_rel_l2", "max_speed_ratio"}
    page = (tmp_path / "scoreboard.html").read_text()
    assert page.count("<svg") >= 2 and "refused" in page and "toy_solver:ToySolver" in page
    assert 'href="#board_channel"' in page and " thread" in page

    table = tmp_path / "board.md"
    assert cli.main(argv + ["--markdown", str(table)]) == 0  # again: every run reused, the table still made
    text = capsys.readouterr().out
    assert "scoreboard" in text and "refused" in text and "<= " in text
    md = table.read_text()
    assert md.startswith("# Scoreboard\n\nMade by `sphbench scoreboard board_column board_channel --solvers")
    assert "--markdown" in md
    matrix = [line for line in md.splitlines() if line.startswith("| `board_")]
    assert len(matrix) == 2 and all(line.count(" | ") == 2 for line in matrix)  # a row per case, a column per solver
    column_row = next(line for line in matrix if "board_column" in line)
    assert "**<= " in column_row and "(stepping not reported)" in column_row  # the toy passes at the coarser resolution
    assert "### `board_channel`" in md and "refused: " in md and "`pressure_rel_l2` <= " in md
    assert len(list(tmp_path.glob("runs/*/*/*/results.nc"))) == 6  # 2 x 2 x 2 runs, less the toy's refused channel
    site = tmp_path / "site"
    assert cli.main(["publish", "--from", str(tmp_path), "--out", str(site)]) == 0
    assert 'href="scoreboard.html"' in (site / "index.html").read_text()
    assert (site / "scoreboard.html").read_text() == (tmp_path / "scoreboard.html").read_text()  # the newest


def test_bad_resolutions_are_one_line(tmp_path, capsys):
    assert cli.main(["scoreboard", "hydrostatic", "--resolutions", "8,x", "--out", str(tmp_path)]) == 2
    assert "--resolutions" in capsys.readouterr().err


def test_a_case_that_runs_no_solver_is_refused_and_left_out_by_default(tmp_path, capsys):
    assert cli.main(["scoreboard", "kernels", "--out", str(tmp_path)]) == 2
    assert "no place on a scoreboard" in capsys.readouterr().err
    assert "kernels" not in scoreboard.standard_cases() and "taylor_green" in scoreboard.standard_cases()


def test_the_page_draws_an_interval_gate_as_signed_values_between_its_two_bounds(monkeypatch):
    from sphbench import scoreboard_page

    drawn = {}
    monkeypatch.setattr(scoreboard_page, "_svg", lambda fig: drawn.setdefault("fig", fig) and "<svg/>")
    entry = scoreboard.Entry("c", "s", [_run(10, 1.0, 0.5, -0.3), _run(20, 4.0, 3.0, 0.05)])
    scoreboard_page._plot("c", "d", {"within": [-0.1, 0.2]}, [entry])
    ax = drawn["fig"].axes[0]
    curve, *bounds = ax.get_lines()
    assert ax.get_yscale() == "linear" and list(curve.get_ydata()) == [-0.3, 0.05]
    assert sorted(line.get_ydata()[0] for line in bounds) == [-0.1, 0.2]
    assert scoreboard_page._threads(float("nan")) == "threads not recorded" and scoreboard_page._threads(2) == "2 threads"
