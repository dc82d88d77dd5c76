"""The hydrostatic case end to end on the reference solver (coarse, short)."""

import meshio
import numpy as np
import pytest
import xarray as xr

from sphbench import analytic, case as case_mod, cli
from sphbench.runner import run_case
from sphbench.solvers import Frame
from sphbench.validations import hydrostatic

SHORT = ["resolution.particles_across=20", "time.end=1.5", "physics.gravity_ramp=0.5", "time.outputs=15"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    c = case_mod.load("hydrostatic", SHORT)
    return run_case(c, "reference", out, progress=False)


def test_short_run_is_hydrostatic(short_run):
    m = short_run.evaluation.metrics
    assert short_run.completed
    assert m["pressure_rel_l2"] < 0.06      # measured 0.040 at 20 across; the default case is gated at 0.03
    assert m["max_speed"] < 0.05            # m/s; sqrt(gH) = 3.1 m/s
    assert abs(m["column_height_error"]) < 0.01


def test_results_file_reads_back(short_run):
    ds = xr.open_dataset(short_run.results_path)
    assert ds.attrs["status"] == "completed" and ds.attrs["solver"] == "reference"
    assert ds.attrs["case"] == "hydrostatic" and "particles_across = 20" in ds.attrs["parameters"]
    assert ds["pressure_rel_l2"].item() == pytest.approx(short_run.evaluation.metrics["pressure_rel_l2"])
    assert ds.attrs["steps"] > 100 and ds.attrs["particle_steps_per_s"] > 0 and ds["dt"].size == ds.attrs["steps"]
    assert ds["pressure_rel_l2_series"].sizes["time"] == 16
    assert {"pressure_sim", "pressure_ref"} <= set(ds.data_vars) and "gate_passed" in ds
    # the deep half of the stored profile (the free surface biases the top bins high; measured
    # sim/ref 1.02 there at 20 across) lies on rho0 g (H - y)
    deep = ds.sel(y=slice(0.2, 0.5))
    np.testing.assert_allclose(deep["pressure_sim"], deep["pressure_ref"], rtol=0.05)


def test_vtk_series_reads_back(short_run):
    vtk = short_run.run_dir / "vtk"
    frames = sorted(vtk.glob("frame_*.vtu"))
    assert len(frames) == 16 and (vtk / "series.pvd").read_text().count("<DataSet") == 16
    mesh = meshio.read(frames[-1])
    assert mesh.points.shape[1] == 3 and np.all(mesh.points[:, 2] == 0)
    assert mesh.point_data["velocity"].shape == (mesh.points.shape[0], 3)
    assert {"velocity", "density", "pressure"} <= set(mesh.point_data)
    assert mesh.point_data["pressure"].max() > 0.5 * 1000 * 9.81 * 1.0
    # and VTK's own reader (ParaView's) sees the same points and fields
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(frames[-1]))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == mesh.points.shape[0]
    np.testing.assert_array_equal(vtk_to_numpy(grid.GetPoints().GetData()), mesh.points)
    np.testing.assert_array_equal(vtk_to_numpy(grid.GetPointData().GetArray("pressure")), mesh.point_data["pressure"])
    assert grid.GetFieldData().GetArray("TimeValue").GetValue(0) == 1.5  # its time (time.end), without the .pvd


@pytest.mark.parametrize("over", [[], ["geometry.fluid_height=0.6"], ["physics.gravity=[0, -3.7]"],
                                  ["physics.eos.rho0=800"], ["geometry.tank=[2.0, 1.0]", "geometry.fluid_height=0.5"]])
def test_reference_moves_with_the_case(over):
    """A frame holding the exact hydrostatic pressure scores ~0 whatever H, g, rho0 or tank."""
    c = case_mod.load("hydrostatic", over)
    scene = hydrostatic.build_scene(c)
    g = -scene.physics.gravity[1]
    p = analytic.hydrostatic_pressure(scene.positions[:, 1], scene.physics.eos.rho0, g, hydrostatic.fill_height(scene))
    frame = Frame(scene.end_time, scene.positions, np.zeros_like(scene.positions), np.full(len(p), 1000.0), p)
    obs = hydrostatic.Observer(c, scene)
    obs.observe(frame)
    assert obs.result().metrics["pressure_rel_l2"] < 1e-12
    frame.pressure = p * 1.1
    obs = hydrostatic.Observer(c, scene)
    obs.observe(frame)
    assert obs.result().metrics["pressure_rel_l2"] == pytest.approx(0.1)


def test_reference_is_the_column_the_particles_fill():
    """66 whole columns of 0.015 m fill 0.99 m of the 1 m tank: the settled column is 1 % lower than
    H, and the reference follows it; where the lattice tiles the tank, the two are the same."""
    wide = hydrostatic.build_scene(case_mod.load("hydrostatic", ["geometry.fluid_height=0.6"]))
    assert hydrostatic.fill_height(wide) == pytest.approx(0.6 * 0.99)
    assert hydrostatic.fill_height(hydrostatic.build_scene(case_mod.load("hydrostatic"))) == pytest.approx(1.0)
    three = hydrostatic.build_scene(case_mod.load("hydrostatic", ["dimension=3", "geometry.depth=0.51"]))
    assert hydrostatic.fill_height(three) == pytest.approx(1.0 * 0.5 / 0.51)   # 8 rows of 1/16 m fill 0.5 m


def test_variant_in_a_tank_the_lattice_does_not_tile_passes(tmp_path):
    """H = 0.6 m under g = 5 m/s^2 in the 1 m tank, the case's defaults otherwise (measured 0.0227
    interior, 0.0240 whole fluid; 0.031 against the nominal H, which fails)."""
    code = cli.main(["run", "hydrostatic", "--quiet", "--out", str(tmp_path),
                     "--set", "geometry.fluid_height=0.6", "--set", "physics.gravity=[0.0,-5.0]"])
    assert code == 0
    ds = xr.open_dataset(next(tmp_path.glob("runs/hydrostatic/reference/*/results.nc")))
    assert abs(ds["column_height_error"].item()) < 0.01


def test_cli_run_prints_summary_and_writes(tmp_path, capsys):
    code = cli.main(["run", "hydrostatic", "--quiet", "--out", str(tmp_path),
                     "--set", "resolution.particles_across=10", "--set", "time.end=0.3", "--set", "time.outputs=2",
                     "--set", "gates.pressure_rel_l2.max=1e-9"])
    out = capsys.readouterr().out
    assert code == 1, "an impossible gate must give exit status 1"
    assert "pressure_rel_l2" in out and "FAIL" in out and "particle-steps/s" in out
    assert "scheme: viscosity artificial, boundary wall_particles (no_slip)" in out
    assert list(tmp_path.glob("runs/hydrostatic/reference/*/results.nc"))


def test_3d_column_runs(tmp_path):
    c = case_mod.load("hydrostatic", ["dimension=3", "resolution.particles_across=8", "resolution.support_ratio=2.5",
                                      "geometry.depth=0.8", "time.end=0.4", "physics.gravity_ramp=0.2", "time.outputs=4"])
    out = run_case(c, "reference", tmp_path, progress=False)
    assert out.completed and np.isfinite(out.evaluation.metrics["pressure_rel_l2"])
    assert out.evaluation.metrics["pressure_rel_l2"] < 0.5   # coarse and short: a sanity bound only
    mesh = meshio.read(sorted((out.run_dir / "vtk").glob("frame_*.vtu"))[-1])
    assert np.ptp(mesh.points[:, 2]) > 0.5
