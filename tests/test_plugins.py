"""A solver and a validation kind we did not write, installed through their own entry points:
discovery, runs through the same validation, capability refusal, declared options, and broken
plugins listed with their errors, each losing only itself."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PLUGIN = Path(__file__).parent / "plugins" / "toy_solver"


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    source = tmp_path_factory.mktemp("src") / "toy_solver"
    shutil.copytree(PLUGIN, source)  # build a copy: pip leaves build/ and egg-info beside the sources
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--target", str(target), str(source)], check=True, capture_output=True)
    return {**os.environ, "PYTHONPATH": str(target)}


def sphbench(env, *args):
    return subprocess.run([sys.executable, "-m", "sphbench.cli", *args], env=env, capture_output=True, text=True)


def test_discovery_and_broken_plugin_listed(env):
    out = sphbench(env, "list", "solvers")
    assert out.returncode == 0
    lines = out.stdout.replace("\n", " ")
    assert "toy" in lines and "0.0.1" in lines
    assert "broken" in lines and "unavailable" in lines and "ModuleNotFoundError" in lines


def test_the_toy_runs_the_same_validation(env, tmp_path):
    out = sphbench(env, "run", "hydrostatic", "--solver", "toy", "--quiet", "--out", str(tmp_path),
                   "--set", "resolution.particles_across=10", "--set", "time.end=0.5", "--set", "time.outputs=2")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "hydrostatic on toy: completed" in out.stdout and list(tmp_path.glob("runs/hydrostatic/toy/*/results.nc"))


def test_capability_refusal_names_what_is_missing(env, tmp_path):
    out = sphbench(env, "run", "poiseuille", "--solver", "toy", "--quiet", "--out", str(tmp_path))
    assert out.returncode == 2
    assert "cannot run case 'poiseuille'" in out.stderr and "periodic" in out.stderr and "body force" in out.stderr
    assert not (tmp_path / "runs").exists()


def test_broken_plugin_refused_with_its_error(env, tmp_path):
    out = sphbench(env, "run", "hydrostatic", "--solver", "broken", "--quiet", "--out", str(tmp_path))
    assert out.returncode == 2 and "cannot be loaded" in out.stderr and "toy_solver.missing" in out.stderr


def test_a_crashing_plugin_ends_the_run_as_failed_and_keeps_what_was_written(env, tmp_path):
    out = sphbench(env, "run", "hydrostatic", "--solver", "toy", "--quiet", "--out", str(tmp_path),
                   "--set", "resolution.particles_across=10", "--set", "time.end=0.5", "--set", "time.outputs=5",
                   "--set", "solver.crash_at=0.25")
    assert out.returncode == 2 and "Traceback" not in out.stdout + out.stderr
    assert "failed: solver 'toy' raised ZeroDivisionError: toy crash" in out.stdout
    run = next(tmp_path.glob("runs/hydrostatic/toy/*"))
    assert "ZeroDivisionError" in (run / "solver-traceback.txt").read_text()
    import xarray as xr
    with xr.open_dataset(run / "results.nc") as ds:
        assert ds.attrs["status"].startswith("failed: solver 'toy' raised") and float(ds.time[-1]) == 0.2
    assert len(list((run / "vtk").glob("*.vtu"))) == 3  # t = 0, 0.1, 0.2


def test_declared_options_are_listed_and_checked(env, tmp_path):
    out = sphbench(env, "list", "options", "toy")
    assert out.returncode == 0 and "crash_at" in out.stdout and "float" in out.stdout
    for bad, words in [("solver.crash_at=\"soon\"", "expected float"), ("solver.crash_at=-1", ">= 0"),
                       ("solver.speed=2", "has no option 'speed'")]:
        out = sphbench(env, "run", "hydrostatic", "--solver", "toy", "--quiet", "--out", str(tmp_path), "--set", bad)
        assert out.returncode == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_plugin_kind_runs_and_gates_like_a_built_in_one(env, tmp_path):
    out = sphbench(env, "list", "kinds")
    assert "still_water" in out.stdout and "broken_kind" in out.stdout and "ModuleNotFoundError" in out.stdout
    out = sphbench(env, "list", "cases")
    assert "still_water" in out.stdout and "toy_solver" in out.stdout and "standard" in out.stdout
    out = sphbench(env, "run", "still_water", "--solver", "toy", "--quiet", "--out", str(tmp_path))
    assert out.returncode == 0 and "probe_pressure_error" in out.stdout, out.stdout + out.stderr
    out = sphbench(env, "gate", "still_water", "--quiet", "--out", str(tmp_path), "--junit", str(tmp_path / "j.xml"))
    line = next(ln for ln in out.stdout.splitlines() if "probe_pressure_error" in ln)
    assert out.returncode in (0, 1) and ("PASS" in line) == (out.returncode == 0)
    assert "still_water.reference" in (tmp_path / "j.xml").read_text()


def test_a_reference_run_imports_no_other_solver_plugin(env, tmp_path):
    """Listing solvers imports them all; running one imports that one alone (SPlisHSPlasH
    loads a GL library at import)."""
    import importlib.util

    if importlib.util.find_spec("pysplishsplash") is None:
        pytest.skip("the splishsplash extra is not installed: nothing heavy to keep out")
    code = ("import sys; from sphbench import cli; "
            f"cli.main(['run', 'hydrostatic', '--quiet', '--out', {str(tmp_path)!r}, '--set', "
            "'resolution.particles_across=10', '--set', 'time.end=0.05', '--set', 'time.outputs=1']); "
            "print('pysplishsplash' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip().splitlines()[-1] == "False", out.stdout + out.stderr
