"""sphbench as a solver project's CI uses it: built as a wheel, installed into a fresh virtual
environment outside this checkout, run from a temporary folder, and the toy plugin project's
own pytest (the ``sphbench_case`` fixture) run against that installation. The wheel also
installs and runs on every other Python among 3.11, 3.12 and 3.13 that this machine has."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from service_support import real_run  # noqa: F401  (a fixture)

REPO = Path(__file__).resolve().parent.parent
VERSIONS = ("3.11", "3.12", "3.13")  # what requires-python admits and the dependencies ship wheels for
pytestmark = pytest.mark.slow


def _run(*cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def interpreter(version: str) -> str | None:
    """A working ``python<version>``: pyenv's installed versions first (their shims fail for a
    version pyenv has not selected), then PATH."""
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    candidates = [*sorted(root.glob(f"{version}.*/bin/python{version}"), reverse=True), shutil.which(f"python{version}")]
    for exe in filter(None, candidates):
        probe = subprocess.run([str(exe), "-c", "import sys, venv; print('%d.%d' % sys.version_info[:2])"],
                               capture_output=True, text=True)
        if probe.returncode == 0 and probe.stdout.strip() == version:
            return str(exe)
    return None


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    dist = tmp_path_factory.mktemp("dist")
    try:
        _run(sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", str(dist), str(REPO))
    except subprocess.CalledProcessError as e:
        pytest.fail(f"{' '.join(e.cmd)} failed:\n{e.stdout}\n{e.stderr}")
    whl, = dist.glob("sphbench-*.whl")
    return whl


def install(python: str, wheel: Path, work: Path, *extra: str) -> Path:
    """A fresh virtual environment of ``python`` in ``work`` with the wheel installed; its bin folder."""
    try:
        _run(python, "-m", "venv", str(work / "venv"))
        bin_ = work / "venv" / "bin"
        _run(str(bin_ / "python"), "-m", "pip", "install", "--quiet", str(wheel), *extra)
    except subprocess.CalledProcessError as e:
        pytest.fail(f"{' '.join(e.cmd)} failed:\n{e.stdout}\n{e.stderr}")
    return bin_


@pytest.fixture(scope="module")
def installed(tmp_path_factory, wheel):
    """(venv bin folder, work folder, toy project copy), on the Python running the tests."""
    work = tmp_path_factory.mktemp("wheel")
    bin_ = install(sys.executable, wheel, work, "pytest")
    toy = work / "toy"
    shutil.copytree(REPO / "tests" / "plugins" / "toy_solver", toy)
    try:
        _run(str(bin_ / "python"), "-m", "pip", "install", "--quiet", "--no-deps", str(toy))
    except subprocess.CalledProcessError as e:
        pytest.fail(f"{' '.join(e.cmd)} failed:\n{e.stdout}\n{e.stderr}")
    shutil.rmtree(toy / "build", ignore_errors=True)
    return bin_, work, toy


def sphbench(installed, *args, cwd=None):
    bin_, work, _ = installed
    return subprocess.run([str(bin_ / "sphbench"), *args], capture_output=True, text=True, cwd=cwd or work)


def test_the_wheel_carries_every_standard_case(installed):
    out = sphbench(installed, "list", "cases")
    assert out.returncode == 0, out.stderr
    for path in (REPO / "cases").glob("*.toml"):
        assert path.stem in out.stdout
    assert "standard" in out.stdout and str(REPO) not in out.stdout


def test_the_wheel_carries_the_shipped_program_description(installed):
    """``splishsplash-cli`` is in the wheel; without the extra (not installed here) it is listed
    as unavailable, with the way to install what it needs; so is the PySPH adapter."""
    bin_, work, _ = installed
    # not the checkout's own environment, whose extras put a `splash` on PATH once activated
    path = os.pathsep.join(d for d in os.environ.get("PATH", "").split(os.pathsep)
                           if d and Path(d).resolve() != Path(sys.executable).parent.resolve())
    if shutil.which("splash", path=path):
        pytest.skip("a `splash` program is on PATH outside this checkout's environment")
    out = subprocess.run([str(bin_ / "sphbench"), "list", "solvers"], capture_output=True, text=True, cwd=work,
                         env={**os.environ, "PATH": path, "COLUMNS": "1000"})  # one table row per line
    assert out.returncode == 0, out.stderr
    line, = (row for row in out.stdout.splitlines() if "splishsplash-cli" in row)
    assert "splishsplash-cli" in line and "needs program 'splash'" in line and "sphbench[splishsplash]" in line
    line, = (row for row in out.stdout.splitlines() if row.split()[1:2] == ["pysph"])
    assert "unavailable" in line and "sphbench[pysph]" in line


def test_the_plain_wheel_uploads_to_a_results_service(installed, real_run, tmp_path):
    """Without the server extra, ``sphbench upload`` (standard-library HTTP) stores a run on a
    service running from this checkout, ``sphbench server`` names the extra it needs, and the
    service's migrations are in the wheel for when it is installed."""
    from service_support import Server, clone

    bin_, work, _ = installed
    assert subprocess.run([str(bin_ / "python"), "-c", "import sqlalchemy"], capture_output=True).returncode != 0
    shipped = subprocess.run([str(bin_ / "python"), "-c", "import pathlib, sphbench.service as s; "
                              "m = pathlib.Path(s.__file__).parent / 'migrations'; "
                              "print((m / 'env.py').is_file(), len(list((m / 'versions').glob('0*.py'))))"],
                             capture_output=True, text=True)
    from sphbench.service.schema import MIGRATIONS

    revisions = len(list((MIGRATIONS / "versions").glob("0*.py")))  # every revision of the checkout
    assert revisions >= 3 and shipped.stdout.split() == ["True", str(revisions)], shipped.stderr
    clone(real_run, tmp_path / "r")
    server = Server(f"sqlite:///{tmp_path / 'service.db'}")
    try:
        token = server.token("p")
        out = subprocess.run([str(bin_ / "sphbench"), "upload", str(tmp_path / "r"), "--to", server.url, "--project",
                              "p", "--branch", "main"], capture_output=True, text=True, cwd=work,
                             env={**os.environ, "SPHBENCH_TOKEN": token})
        assert out.returncode == 0 and out.stdout.strip().endswith(": stored"), out.stdout + out.stderr
        assert server.count("run") == 1
    finally:
        server.stop()
    refused = sphbench(installed, "server", "token", "list")
    assert refused.returncode == 2 and "pip install 'sphbench[server]'" in refused.stderr, refused.stderr


def test_runs_from_a_temporary_folder(installed, tmp_path):
    assert sphbench(installed, "run", "kernels", "--quiet", "--out", "out", cwd=tmp_path).returncode == 0
    out = sphbench(installed, "run", "hydrostatic", "--set", "resolution.particles_across=10", "--set", "time.end=0.3",
                   "--quiet", "--out", "out", cwd=tmp_path)
    assert out.returncode in (0, 1), out.stdout + out.stderr  # 1: the coarse column misses its gate
    results, = (tmp_path / "out" / "runs" / "hydrostatic" / "reference").glob("*/results.nc")
    with xr.open_dataset(results) as ds:
        assert ds.attrs["status"] == "completed" and ds.attrs["git_commit"] == "none"
        assert "site-packages" in ds.attrs["case_file"]


def test_a_copied_case_in_a_cases_folder_runs_by_its_name(installed, tmp_path):
    (tmp_path / "mine").mkdir()
    shutil.copy(REPO / "cases" / "hydrostatic.toml", tmp_path / "mine" / "my_column.toml")
    out = sphbench(installed, "run", "my_column", "--cases", "mine", "--set", "resolution.particles_across=10",
                   "--set", "time.end=0.1", "--quiet", "--out", "out", cwd=tmp_path)
    assert out.returncode in (0, 1) and "my_column on reference: completed" in out.stdout, out.stdout + out.stderr
    shutil.copy(REPO / "cases" / "hydrostatic.toml", tmp_path / "mine" / "dam_break.toml")
    out = sphbench(installed, "list", "cases", "--cases", "mine", cwd=tmp_path)
    assert out.returncode == 2 and "two cases are named 'dam_break'" in out.stderr


def test_the_toy_projects_own_accuracy_tests_pass(installed):
    bin_, _, toy = installed
    out = subprocess.run([str(bin_ / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                         cwd=toy, capture_output=True, text=True)
    assert out.returncode == 0 and "2 passed" in out.stdout, out.stdout + out.stderr


@pytest.mark.parametrize("version", VERSIONS)
def test_the_wheel_installs_and_runs_on(version, wheel, request, tmp_path):
    """``sphbench list cases`` and a tiny run from the wheel installed on each Python 3.11-3.13
    this machine has (the running one reuses ``installed``)."""
    if version == "%d.%d" % sys.version_info[:2]:
        bin_ = request.getfixturevalue("installed")[0]
    else:
        python = interpreter(version)
        if python is None:
            pytest.skip(f"no python{version} on this machine")
        bin_ = install(python, wheel, tmp_path)
    listed = subprocess.run([str(bin_ / "sphbench"), "list", "cases"], capture_output=True, text=True, cwd=tmp_path)
    assert listed.returncode == 0 and "hydrostatic" in listed.stdout, listed.stdout + listed.stderr
    out = subprocess.run([str(bin_ / "sphbench"), "run", "hydrostatic", "--set", "resolution.particles_across=10",
                          "--set", "time.end=0.1", "--quiet", "--out", "out"], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode in (0, 1) and "hydrostatic on reference: completed" in out.stdout, out.stdout + out.stderr
    py = subprocess.run([str(bin_ / "python"), "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                        capture_output=True, text=True)
    assert py.stdout.strip() == version
