"""``sphbench history`` and ``compare`` on results of real low-resolution runs made by two
states of one solver (two code identities; the second applies gravity 5 % too strong)."""

import importlib
import sys
import xml.etree.ElementTree as ET

import pytest

from sphbench import case as case_mod, cli, history, results
from sphbench.identity import PACKAGE
from sphbench.runner import run_case

SOLVER = '''
import dataclasses
from toy_solver import ToySolver


class S(ToySolver):
    def version(self):
        return "{version}"

    def start(self, scene):
        p = scene.physics
        super().start(dataclasses.replace(scene, physics=dataclasses.replace(p, gravity=p.gravity * {factor})))
'''
QUICK = ["resolution.particles_across=20", "time.end=0.2", "time.outputs=2"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Two results folders, A (version 1, right) and B (version 2, wrong), and one folder
    holding both under two made-up sphbench commits."""
    root = tmp_path_factory.mktemp("history")
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(root))
    mp.syspath_prepend(str(PACKAGE.parent / "tests" / "plugins" / "toy_solver"))
    for name, version, factor, commit in (("a", "1", 1.0, "aaaa1111"), ("b", "2", 1.05, "bbbb2222")):
        (root / "mysolver.py").write_text(SOLVER.format(version=version, factor=factor))
        sys.modules.pop("mysolver", None)
        importlib.invalidate_caches()
        mp.setattr(results, "git_commit", lambda c=commit: (c, False, f"2026-12-0{1 if c[0] == 'a' else 2}T00:00:00Z"))
        for out in (root / name, root / "both"):
            run_case(case_mod.load("hydrostatic", QUICK), "mysolver:S", out, progress=False)
    mp.undo()
    sys.modules.pop("mysolver", None)
    return root


def test_identical_folders_compare_equal(folders, capsys):
    assert cli.main(["compare", str(folders / "a"), str(folders / "a")]) == 0
    assert "0 worse" in capsys.readouterr().out


def test_a_worse_metric_exits_1_with_junit(folders, capsys):
    code = cli.main(["compare", str(folders / "a"), str(folders / "b"), "--junit", str(folders / "j.xml")])
    out = capsys.readouterr().out
    assert code == 1 and "worse" in out
    failure = ET.parse(folders / "j.xml").getroot().find(".//testcase[@name='pressure_rel_l2']/failure")
    assert failure is not None
    assert cli.main(["compare", str(folders / "b"), str(folders / "a")]) == 0  # the other way it got better


def test_two_commits_within_one_folder(folders, capsys):
    assert cli.main(["compare", "aaaa", "bbbb", "--in", str(folders / "both")]) == 1
    assert cli.main(["compare", "aaaa", "cccc", "--in", str(folders / "both")]) == 3


def test_history_orders_runs_by_commit_date(folders, capsys):
    assert cli.main(["history", "--from", str(folders / "both")]) == 0
    out = capsys.readouterr().out
    assert out.index("aaaa1111") < out.index("bbbb2222") and "pressure_rel_l2" in out
    (line, pts), = history.lines(history.points([folders / "both"])).items()
    assert [p.attrs["solver_version"] for p in pts] == ["1", "2"]
    assert pts[1].metrics["pressure_rel_l2"] > 0.03 > pts[0].metrics["pressure_rel_l2"]


def test_speed_noise_needs_disjoint_spreads():
    class Stored:
        attrs = {"machine_id": "m", "threads": 2}

    def pt(speed):
        return history.Point(Stored(), {history.SPEED: speed}, {})

    slow_but_noisy = history._judge_speed([pt(100), pt(80)], [pt(70), pt(85)], 0.10)
    assert slow_but_noisy.verdict == "same"  # 77.5 is 13 % slower, but the spreads overlap
    assert history._judge_speed([pt(100), pt(98)], [pt(70), pt(72)], 0.10).verdict == "worse"
    assert history._judge_speed([pt(100)], [pt(80)], 0.10).verdict == "worse"
    assert history._judge_speed([pt(100)], [pt(95)], 0.10).verdict == "same"


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert cli.main(["compare", str(tmp_path / "nope"), str(tmp_path)]) == 2
    assert cli.main(["compare", str(tmp_path), str(tmp_path), "--max-slowdown", "fast"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 2
