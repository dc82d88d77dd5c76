"""sphbench gate: every exit status from a real situation, JUnit XML, baseline gates."""

import xml.etree.ElementTree as ET

import pytest
import xarray as xr

from sphbench import case as case_mod, cli, gates
from sphbench.case import CaseError

QUICK = ["--set", "resolution.particles_across=10", "--set", "time.end=0.2", "--set", "time.outputs=2",
         "--set", "physics.gravity_ramp=0.1"]


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    out = tmp_path_factory.mktemp("ci")
    code = cli.main(["gate", "hydrostatic", "kernels", "--quiet", "--out", str(out), "--junit", str(out / "j.xml"),
                     *QUICK, "--set", "gates.pressure_rel_l2.max=10"])
    return out, code


def test_all_gates_hold_exit_0_and_junit_counts(ran):
    out, code = ran
    assert code == 0
    root = ET.parse(out / "j.xml").getroot()
    suites = {s.get("name"): s for s in root}
    assert set(suites) == {"hydrostatic.reference", "kernels.none"}
    assert suites["hydrostatic.reference"].get("tests") == "1" and suites["kernels.none"].get("tests") == "7"
    assert all(s.get("failures") == "0" for s in root)


def test_breached_gate_exit_1_with_message(tmp_path, capsys):
    code = cli.main(["gate", "hydrostatic", "--quiet", "--out", str(tmp_path), "--junit", str(tmp_path / "j.xml"),
                     *QUICK, "--set", "gates.pressure_rel_l2.max=1e-9"])
    assert code == 1
    assert "hydrostatic" in capsys.readouterr().out
    failure = ET.parse(tmp_path / "j.xml").getroot().find(".//failure")
    assert failure is not None and "pressure_rel_l2" in failure.get("message") and "FAIL" in failure.get("message")


def test_unstable_run_exit_2(tmp_path, capsys):
    """A stiff EOS at a time step far beyond the acoustic limit blows up."""
    code = cli.main(["gate", "hydrostatic", "--quiet", "--out", str(tmp_path), *QUICK, "--set", "time.cfl=8.0"])
    assert code == 2
    assert "unstable" in capsys.readouterr().out
    path, = tmp_path.glob("runs/hydrostatic/reference/*/results.nc")
    assert xr.open_dataset(path).attrs["status"].startswith("unstable: ")


def test_nothing_to_evaluate_exit_3(tmp_path, capsys):
    assert cli.main(["gate", "--from", str(tmp_path)]) == 3
    assert "nothing to evaluate" in capsys.readouterr().out


def test_from_judges_results_on_disk(ran, capsys):
    out, _ = ran
    assert cli.main(["gate", "--from", str(out), "hydrostatic"]) == 0
    assert "pressure_rel_l2" in capsys.readouterr().out


def test_baseline_gates_on_a_synthetic_baseline():
    spec = {"pressure_rel_l2": "+10%", "particle_steps_per_s": "-25%"}
    base = {"pressure_rel_l2": 0.02, "particle_steps_per_s": 1e6}
    ok = gates.evaluate_relative(spec, {"pressure_rel_l2": 0.0215, "particle_steps_per_s": 8e5}, base)
    assert all(g.passed for g in ok)
    bad = gates.evaluate_relative(spec, {"pressure_rel_l2": 0.0225, "particle_steps_per_s": 7e5}, base)
    assert [g.passed for g in bad] == [False, False] and bad[0].margin < 0


def test_baseline_in_case_file_is_validated():
    c = case_mod.load("hydrostatic", ["gates.baseline.particle_steps_per_s=-25%"])
    assert c["gates"]["baseline"] == {"particle_steps_per_s": "-25%"}
    with pytest.raises(CaseError, match="gates.baseline.pressure_rel_l2"):
        case_mod.load("hydrostatic", ["gates.baseline.pressure_rel_l2=10"])


def test_missing_baseline_is_reported_not_a_crash(ran, tmp_path, capsys):
    out, _ = ran
    p, = out.glob("runs/hydrostatic/reference/*/results.nc")
    from sphbench import ci
    v = ci.verdict(p, baseline=tmp_path)
    assert v.notes == [] or "baseline" in v.notes[0]  # no baseline gates in this case: nothing to skip
    c = case_mod.load("hydrostatic", ["gates.baseline.wall_time_s=+50%", *[q for q in QUICK if q != "--set"]])
    from sphbench.runner import run_case
    run = run_case(c, "reference", tmp_path / "new", progress=False)
    v = ci.verdict(run.results_path, baseline=tmp_path / "empty")
    assert v.notes and "no completed baseline run" in v.notes[0]
    v = ci.verdict(run.results_path, baseline=tmp_path / "new")
    assert any(g.metric == "wall_time_s vs baseline" and g.passed for g in v.gates)


def test_pytest_fixture_passes_and_fails_with_the_gate_table(sphbench_case):
    sphbench_case("kernels").assert_gates()
    run = sphbench_case("hydrostatic", overrides=[*[q for q in QUICK if q != "--set"], "gates.pressure_rel_l2.max=1e-9"])
    with pytest.raises(pytest.fail.Exception) as e:
        run.assert_gates()
    assert "FAIL  pressure_rel_l2" in str(e.value) and "bound <= 1e-09" in str(e.value)
