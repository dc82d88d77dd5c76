"""A solver that is a program, described by a TOML file: it runs through the same validation,
its failures are verdicts with one line, a blow-up stops it, a case it cannot model is refused."""

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sphbench import cli, store

PROGRAM = Path(__file__).parent / "plugins" / "external" / "still_column.py"
COLUMN = ["--set", "resolution.particles_across=10", "--set", "time.end=0.5", "--set", "time.outputs=5"]


def describe(tmp_path, mode="right", **extra):
    lines = ['name = "still"', 'version = "0.1"',
             f'command = [{sys.executable!r}, {str(PROGRAM)!r}, "{{scene}}", "{{outdir}}", "{mode}"]',
             *[f"{k} = {v}" for k, v in extra.items()],
             "[capabilities]", "dimension = [2]", 'eos = ["tait"]', 'boundary = ["wall_particles"]',
             'viscosity = ["artificial"]', 'pressure_gradient = ["symmetric"]', "gravity_ramp = true"]
    path = tmp_path / f"still-{mode}.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def run(tmp_path, solver, capsys, *more):
    code = cli.main(["run", "hydrostatic", "--quiet", "--solver", solver, "--out", str(tmp_path / "out"), *COLUMN,
                     *more])
    out = capsys.readouterr()
    assert "Traceback" not in out.out + out.err
    return code, out.out + out.err


def test_a_described_program_runs_the_same_validation(tmp_path, capsys):
    code, out = run(tmp_path, describe(tmp_path), capsys)
    assert code == 0, out
    r, = store.runs(tmp_path / "out")
    assert r.solver == "still" and r.dir.parent.name == "still" and r.attrs["solver_version"].startswith("0.1+desc.")
    with xr.open_dataset(r.results) as ds:
        assert float(ds["pressure_rel_l2"]) < 1e-3 and ds["time"].size == 6
        assert int(ds.attrs["steps"]) == 0 and np.isnan(float(ds.attrs["particle_steps_per_s"]))  # its own steps: unknown


def test_each_frame_is_read_once(tmp_path):
    """However often the folder is looked at, a long run is not reread."""
    from sphbench import case as case_mod
    from sphbench.solvers.external import solver_class
    from sphbench.validations import hydrostatic

    scene = hydrostatic.build_scene(case_mod.load("hydrostatic", [s for s in COLUMN if s != "--set"]))
    solver = solver_class(describe(tmp_path))()
    solver.start(scene)
    try:
        for t in scene.observation_times()[0]:
            assert solver.advance(float(t)).time == pytest.approx(t)
    finally:
        solver.close()
    assert len(solver.frames) == 1 + len(scene.observation_times()[0])


def test_its_identity_follows_the_description(tmp_path):
    from sphbench.solvers.external import solver_class

    path = Path(describe(tmp_path))
    before = solver_class(path)().version()
    path.write_text(path.read_text().replace("[capabilities]", "timeout = 99\n[capabilities]"))
    assert solver_class(path)().version() != before


def test_a_program_it_needs_is_named(tmp_path, capsys):
    path = Path(describe(tmp_path))
    path.write_text('needs = { no-such-program = "build it first" }\n' + path.read_text())
    code, out = run(tmp_path, str(path), capsys)
    assert code == 2 and "needs program 'no-such-program', not found (build it first)" in out


@pytest.mark.parametrize("mode,extra,words", [
    ("crash", {}, "exited with status 3 (stderr: still_column: out of luck"),
    ("hang", {"timeout": 3}, "timed out after 3 s"),
])
def test_a_failing_program_is_a_failed_verdict(tmp_path, capsys, mode, extra, words):
    code, out = run(tmp_path, describe(tmp_path, mode, **extra), capsys)
    assert code == 2 and words in out
    r, = store.runs(tmp_path / "out")
    assert r.status.startswith("failed: solver 'still'")
    if mode == "crash":
        assert "out of luck" in (r.dir / "solver-stderr.txt").read_text()


def test_a_missing_program_is_one_line(tmp_path, capsys):
    desc = tmp_path / "gone.toml"
    desc.write_text('command = ["no-such-solver-program", "{scene}"]\n[capabilities]\ndimension = [2]\n'
                    'eos = ["tait"]\nboundary = ["wall_particles"]\nviscosity = ["artificial"]\n'
                    'pressure_gradient = ["symmetric"]\ngravity_ramp = true\n')
    code, out = run(tmp_path, str(desc), capsys)
    assert code == 2 and "program 'no-such-solver-program' not found" in out


def test_a_blow_up_stops_the_program(tmp_path, capsys):
    import subprocess

    code, out = run(tmp_path, describe(tmp_path, "blowup"), capsys)
    assert code == 2 and "unstable: speed" in out
    alive = subprocess.run(["pgrep", "-f", f"{PROGRAM} .* blowup"], capture_output=True, text=True).stdout
    assert not alive.strip(), f"the program still runs: {alive}"


def test_a_case_it_cannot_model_is_refused_before_starting(tmp_path, capsys):
    code = cli.main(["run", "poiseuille", "--quiet", "--solver", describe(tmp_path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot run case 'poiseuille'" in err and not (tmp_path / "out" / "runs").exists()


def test_a_program_exporting_at_a_fixed_rate_is_refused_frames_at_uneven_times(tmp_path, capsys):
    fixed = describe(tmp_path, mode="right")
    Path(fixed).write_text(Path(fixed).read_text() + "uneven_frame_times = false\n")
    uneven = ["--set", "time.outputs=[0.1, 0.2, 0.5]"]  # frames at 0, 0.1, 0.2, 0.5 s
    code, text = run(tmp_path, fixed, capsys, *uneven)
    assert code == 2 and "uneven frame times is not supported" in text and not (tmp_path / "out" / "runs").exists()
    code, text = run(tmp_path, fixed, capsys, "--set", "time.outputs=[0.25, 0.5]")  # evenly spaced: it runs
    assert code == 0, text


def test_a_broken_description_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('command = "not a list"\n')
    assert cli.main(["run", "hydrostatic", "--quiet", "--solver", str(bad), "--out", str(tmp_path)]) == 2
    assert "command must be a non-empty array" in capsys.readouterr().err


def test_a_program_whose_density_is_in_other_units_is_told_so(tmp_path, capsys):
    """Its frames converted by a wrong `scales` (g/cm^3 read as kg/m^3): a one-line units
    failure, not a blow-up; the same check evaluate makes."""
    code, out = run(tmp_path, describe(tmp_path, scales="{ density = 0.001 }"), capsys)
    assert code == 2, out
    assert "wrong units?" in out and "unstable" not in out, out
