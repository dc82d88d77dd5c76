"""The file protocol: ``export`` a scene, write frames as another program would (here with
meshio, particles at rest with the hydrostatic pressure), ``evaluate`` them."""

import json

import meshio
import numpy as np
import pytest
import xarray as xr

from sphbench import cli

# tanks the lattice tiles (9 rows of 1/12 m fill 0.75 m), so a column standing where it was
# placed is the equilibrium the reference describes
COLUMN = {2: ["resolution.particles_across=20", "time.end=0.5"],
          3: ["dimension=3", "resolution.particles_across=12", "geometry.depth=0.75", "time.end=0.5"]}


def write_frames(scene_dir, frames_dir, scale=1.0, times=(0.0, 0.25, 0.5), drop=None, pvd=True):
    """A stand-in solver in a dozen lines: keep the fluid at rest, pressure rho0 g (H - y)."""
    scene = json.loads((scene_dir / "scene.json").read_text())
    mesh = meshio.read(scene_dir / "initial.vtu")
    fluid = mesh.point_data["kind"] == 0
    pts = mesh.points[fluid]
    y, g, rho0 = pts[:, 1], -scene["gravity"][1], scene["rho0"]
    H = y.max() + 0.5 * scene["spacing"]
    data = {"velocity": np.zeros((len(pts), 3)), "density": np.full(len(pts), rho0),
            "pressure": scale * rho0 * g * (H - y)}
    if drop:
        data.pop(drop)
    frames_dir.mkdir()
    rows = []
    for k, t in enumerate(times):
        name = f"step_{k:03d}.vtu"
        meshio.Mesh(pts, [("vertex", np.arange(len(pts)).reshape(-1, 1))], point_data=data).write(frames_dir / name)
        rows.append(f'<DataSet timestep="{t}" file="{name}"/>')
    if pvd:
        (frames_dir / "out.pvd").write_text(f'<VTKFile type="Collection"><Collection>{"".join(rows)}</Collection></VTKFile>')
    return frames_dir / "out.pvd" if pvd else frames_dir


@pytest.fixture(params=[2, 3], ids=["2d", "3d"])
def exported(request, tmp_path):
    d = request.param
    sets = sum((["--set", s] for s in COLUMN[d]), [])
    assert cli.main(["export", "hydrostatic", *sets, "--out", str(tmp_path / "scene")]) == 0
    return d, sets, tmp_path


def test_the_scene_files_hold_what_a_solver_needs(exported):
    d, _, tmp = exported
    scene = json.loads((tmp / "scene" / "scene.json").read_text())
    assert scene["schema_version"] == 1 and scene["dimension"] == d and scene["rho0"] == 1000.0
    assert scene["boundary"]["kind"] == "wall_particles" and scene["end_time"] == 0.5
    mesh = meshio.read(tmp / "scene" / "initial.vtu")
    kinds = mesh.point_data["kind"]
    assert (kinds == 0).sum() == scene["n_fluid"] and (kinds == 1).sum() > 0
    assert mesh.point_data["velocity"].shape[1] == 3 and np.all(mesh.point_data["mass"] == scene["mass"])


def test_right_frames_pass_and_scaled_pressure_fails(exported, capsys):
    d, sets, tmp = exported
    good = write_frames(tmp / "scene", tmp / "good")
    out = tmp / "results"
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(good), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["metrics"]["pressure_rel_l2"] < 1e-3 and summary["solver"] == "external"
    with xr.open_dataset(summary["results"]) as ds:
        assert ds.attrs["status"] == "completed" and ds.attrs["solver_version"].startswith("frames ")
    bad = write_frames(tmp / "scene", tmp / "bad", scale=1.2)
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(bad), "--out", str(out),
                     "--solver-name", "mine"]) == 1


def test_time_from_file_names_and_renamed_fields(tmp_path, capsys):
    sets = sum((["--set", s] for s in COLUMN[2]), [])
    cli.main(["export", "hydrostatic", *sets, "--out", str(tmp_path / "scene")])
    folder = write_frames(tmp_path / "scene", tmp_path / "f", pvd=False)
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(folder), "--out", str(tmp_path)]) == 2
    assert "give --dt" in capsys.readouterr().out
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(folder), "--dt", "0.25",
                     "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    for f in folder.glob("*.vtu"):
        m = meshio.read(f)
        m.point_data["p"] = m.point_data.pop("pressure")
        m.write(f)
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(folder), "--dt", "0.25",
                     "--out", str(tmp_path)]) == 2
    assert "no point data 'pressure'" in capsys.readouterr().out
    assert cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(folder), "--dt", "0.25", "--field",
                     "pressure=p", "--out", str(tmp_path)]) == 0


@pytest.mark.parametrize("problem,words", [("count", "fluid particles; the scene has"),
                                           ("empty", "no frames"), ("nan", "non-finite")])
def test_unusable_frames_are_failed_verdicts_exit_2(tmp_path, capsys, problem, words):
    sets = sum((["--set", s] for s in COLUMN[2]), [])
    cli.main(["export", "hydrostatic", *sets, "--out", str(tmp_path / "scene")])
    frames = write_frames(tmp_path / "scene", tmp_path / "f")
    for f in (tmp_path / "f").glob("*.vtu"):
        m = meshio.read(f)
        if problem == "count":
            m = meshio.Mesh(m.points[:-3], [("vertex", np.arange(len(m.points) - 3).reshape(-1, 1))],
                            point_data={k: v[:-3] for k, v in m.point_data.items()})
        elif problem == "nan":
            m.point_data["pressure"][0] = np.nan
        else:
            f.unlink()
            continue
        m.write(f)
    if problem == "empty":
        frames = tmp_path / "f"
        (frames / "out.pvd").unlink()
    code = cli.main(["evaluate", "hydrostatic", *sets, "--frames", str(frames), "--out", str(tmp_path / "r")])
    out = capsys.readouterr()
    assert code == 2 and words in out.out + out.err and "Traceback" not in out.out + out.err
