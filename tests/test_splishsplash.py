"""The SPlisHSPlasH adapter, where the extra is installed (.ci/run installs it)."""

import importlib.util

import numpy as np
import pytest

from sphbench import case as case_mod, solvers
from sphbench.runner import run_case
from sphbench.sweep import run_sweep
from sphbench.solvers import SolverError

pytestmark = pytest.mark.skipif(importlib.util.find_spec("pysplishsplash") is None,
                                reason="the splishsplash extra is not installed: pip install -e '.[splishsplash]'")

COLUMN = ["dimension=3", "resolution.particles_across=10", "geometry.depth=0.8", "time.end=1.0",
          "physics.gravity_ramp=0.5", "time.outputs=5", "solver.method=dfsph"]


def test_registered_through_our_entry_point():
    entry = {e.name: e for e in solvers.available()}["splishsplash"]
    assert entry.error is None and entry.target == "sphbench.solvers.splishsplash:SplishSplashSolver"


@pytest.mark.parametrize("method", ["dfsph", "iisph"])
def test_short_3d_column_is_roughly_hydrostatic(tmp_path, method):
    """Each method's pressure in Pa (IISPH stores it over rho0, DFSPH as p / rho^2 scaled by
    its warm start): a unit off would read a relative error near 1."""
    column = [c for c in COLUMN if not c.startswith("solver.")] + [f"solver.method={method}"]
    out = run_case(case_mod.load("hydrostatic", column), "splishsplash", tmp_path, progress=False)
    m = out.evaluation.metrics
    assert out.completed and out.cost["n_particles"] == 10 * 10 * 8  # the scene's own lattice
    assert m["pressure_rel_l2"] < 0.3, m            # loose: 10 particles over the column, 1 s
    assert abs(m["column_height_error"]) < 0.15   # 1.5 particle spacings at 10 across (max y sees one particle)


@pytest.mark.parametrize("over,words", [(["dimension=2"], "dimension 2"),
                                        (["physics.boundary.kind=penalty", "dimension=3"], "boundary 'penalty'"),
                                        (["physics.density.kind=continuity", "dimension=3"], "density 'continuity'")])
def test_refuses_what_it_cannot_model(over, words, tmp_path):
    with pytest.raises(SolverError, match=words):
        run_case(case_mod.load("hydrostatic", over), "splishsplash", tmp_path, progress=False)


def test_refuses_periodic_body_force_case(tmp_path):
    with pytest.raises(SolverError, match="periodic") as e:
        run_case(case_mod.load("poiseuille", ["dimension=3"]), "splishsplash", tmp_path, progress=False)
    assert "body force" in str(e.value)


def test_unknown_method_is_refused():
    from sphbench.solvers.splishsplash import SplishSplashSolver
    with pytest.raises(SolverError, match="option 'method': expected one of 'wcsph', 'iisph', 'dfsph'"):
        SplishSplashSolver({"method": "sph"})


@pytest.mark.parametrize("bad", ["abc", -0.01, True])
def test_bad_viscosity_option_is_refused(bad):
    from sphbench.solvers.splishsplash import SplishSplashSolver
    with pytest.raises(SolverError, match="option 'viscosity': (expected float|must be >= 0)"):
        SplishSplashSolver({"viscosity": bad})


def test_two_simulations_in_one_process(tmp_path):
    """SPlisHSPlasH holds one simulation per process; the second run must start from t = 0."""
    short = [c for c in COLUMN if not c.startswith("time.")] + ["time.end=0.2", "time.outputs=2"]
    for method in ("wcsph", "dfsph"):
        out = run_case(case_mod.load("hydrostatic", short + [f"solver.method={method}"]), "splishsplash", tmp_path,
                       progress=False)
        assert out.completed and out.cost["steps"] > 10 and out.evaluation.times[-1] == pytest.approx(0.2, abs=0.01)


@pytest.mark.parametrize("method", ["wcsph", "dfsph"])
def test_walls_do_not_kick_a_fluid_at_rest(method):
    """The boundary-particle surface sits WALL_GAP radii out: after the set-up step the 3D dam
    break's column is at most 1 % over-dense and still (at a gap of one radius: 1.13 rho0 and
    3.7 m/s with DFSPH, 0.6 m/s with WCSPH)."""
    from sphbench.solvers.splishsplash import SplishSplashSolver
    from sphbench.validations import dam_break
    c = case_mod.load("dam_break", ["dimension=3", "resolution.particles_across=8", "resolution.support_ratio=2",
                                    f"solver.method={method}"])
    scene = dam_break.build_scene(c)
    s = SplishSplashSolver(c["solver"])
    s.start(scene)
    f = s.advance(0.0)
    assert f.density.max() < 1.01 * scene.physics.eos.rho0
    assert np.abs(f.velocities).max() < 0.02  # m/s; g dt of the set-up step is ~5e-4


def test_viscosity_follows_the_scene():
    """Artificial alpha maps to its shear equivalent alpha c0 h_s / (2 (d + 2)) (Monaghan 2005;
    h_s the smoothing length, half the support radius);
    a physical nu passes through; the option overrides both."""
    from sphbench.solvers.splishsplash import SplishSplashSolver
    from sphbench.validations import dam_break, hydrostatic
    c = case_mod.load("dam_break", ["dimension=3", "resolution.particles_across=8"])
    scene = dam_break.build_scene(c)
    expected = c["physics.viscosity.alpha"] * c["physics.eos.sound_speed"] * scene.support_radius / 2 / 10  # d = 3
    assert SplishSplashSolver().shear_viscosity(scene) == pytest.approx(expected)
    assert SplishSplashSolver({"viscosity": 0.003}).shear_viscosity(scene) == 0.003
    col = hydrostatic.build_scene(case_mod.load("hydrostatic", ["dimension=3", "physics.viscosity.kind=mueller2003",
                                                                "physics.viscosity.nu=1e-3"]))
    assert SplishSplashSolver().shear_viscosity(col) == pytest.approx(1e-3)


SIDE_BY_SIDE = "reference,splishsplash[method='wcsph'],splishsplash[method='dfsph'],splishsplash-cli"


def test_side_by_side_runs_every_solver_through_the_same_validation(tmp_path):
    """``sweep --solver reference,splishsplash[...],...`` at small sizes, as docs/known-results.md's 3D table
    (h/dx = 2 for every solver): seven runs and one refusal (splash cannot ramp gravity in), one
    after the other, the same metric from the same validation for each, errors within loose bounds."""
    same = ["dimension=3", "resolution.support_ratio=2.0"]
    for name, across, metric, bound in (("hydrostatic", 10, "pressure_rel_l2", 0.3),
                                        ("dam_break", 6, "front_rel_error_mm", 0.2)):
        runs = run_sweep(name, same + [f"resolution.particles_across={across}"], SIDE_BY_SIDE, tmp_path,
                         progress=False)
        assert [r.solver for r in runs] == split_labels(SIDE_BY_SIDE)
        for r in runs:
            if (name, r.solver) == ("hydrostatic", "splishsplash-cli"):
                assert r.status.startswith("refused") and "gravity ramp" in r.status
                continue
            assert r.status == "completed", (name, r.solver, r.status)
            assert r.metrics[metric] < bound, (name, r.solver, r.metrics[metric])
            assert r.cost["n_particles"] == runs[0].cost["n_particles"]  # the same scene
            assert r.cost["steps"] > 0 or r.solver == "splishsplash-cli"


def split_labels(text):
    from sphbench.sweep import split_solvers

    return [s.label for s in split_solvers(text)]


DAM = ["dimension=3", "resolution.particles_across=8"]


def test_its_own_program_agrees_with_the_in_process_adapter(tmp_path):
    """The shipped external solver ``splishsplash-cli`` runs SPlisHSPlasH's ``splash`` program on
    the exported scene: the same dam break gives the same metrics within 2 % (its frames hold
    the state one step later than the adapter's, after the adapter's hidden set-up step)."""
    inproc, cli = (run_case(case_mod.load("dam_break", DAM), s, tmp_path, progress=False)
                   for s in ("splishsplash", "splishsplash-cli"))
    assert inproc.completed and cli.completed, (inproc.status, cli.status)
    a, b = inproc.evaluation.metrics, cli.evaluation.metrics
    assert a.keys() == b.keys()
    for k in a:  # a speed error is relative to the data's speed: 2 % of the speed is 0.02 of it
        tolerance = 0.02 if k.startswith("front_speed_error") else 0.01 if k == "front_onset_delay" else 2e-3
        assert b[k] == pytest.approx(a[k], rel=0.02, abs=tolerance), k
    assert cli.cost["threads"] == inproc.cost["threads"] and cli.cost["steps"] == 0  # steps: the program's own


def test_its_program_refuses_a_gravity_ramp_before_starting(tmp_path):
    with pytest.raises(SolverError, match="gravity ramp"):
        run_case(case_mod.load("hydrostatic", ["dimension=3"]), "splishsplash-cli", tmp_path, progress=False)
    assert not (tmp_path / "runs").exists()


def test_its_program_driver_needs_evenly_spaced_frames():
    from sphbench.solvers.splishsplash_cli import SceneRefused, frame_rate
    assert frame_rate([0.0, 0.005, 0.01, 0.015]) == pytest.approx(200.0)
    with pytest.raises(SceneRefused, match="not evenly spaced"):
        frame_rate([0.0, 0.005, 0.02])


def test_json_output_is_one_document_although_the_library_logs_to_stdout(tmp_path):
    """SPlisHSPlasH's C++ logger writes to file descriptor 1; ``--json`` must still print one
    parseable document there (its lines go to stderr)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    out = subprocess.run([str(Path(sys.executable).parent / "sphbench"), "run", "dam_break", "--set", "dimension=3", "--set",
                          "resolution.particles_across=6", "--set", "time.end=0.02", "--solver", "splishsplash",
                          "--out", str(tmp_path), "--json"], capture_output=True, text=True)
    assert json.loads(out.stdout)["status"] == "completed", out.stdout[:300]
    assert "SPlisHSPlasH version" in out.stderr
