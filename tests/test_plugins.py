"""A solver we did not write, installed through its own entry point: discovery, a run through
the same validation, capability refusal, and a broken plugin listed with its error."""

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
