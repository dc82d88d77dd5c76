"""Lid-driven cavity: the scene it builds, the sampler on known fields, the metrics on frames
made to measure, a short run, and a solver with ten times the viscosity caught by the gates."""

import dataclasses
import json

import meshio
import numpy as np
import pytest

from sphbench import case as case_mod, kernels, refdata, scenefile
from sphbench.case import CaseError
from sphbench.gates import evaluate
from sphbench.runner import run_case
from sphbench.scene import lattice
from sphbench.solvers import Frame
from sphbench.solvers.reference import ReferenceSolver
from sphbench.validations import lid_driven_cavity as ldc

COARSE = ["resolution.particles_across=20"]


def test_the_scene_has_a_sliding_lid_and_the_reynolds_number_of_ghia():
    c = case_mod.load("lid_driven_cavity", COARSE)
    scene = ldc.build_scene(c)
    L, U = c["geometry.length"], c["geometry.speed"]
    assert scene.n_particles == 20 * 20 and np.all(scene.velocities == 0)
    assert np.all((scene.positions > 0) & (scene.positions < L))  # the lattice fills the box
    assert U * L / scene.physics.viscosity.nu == pytest.approx(100.0, rel=1e-12)
    assert list(scene.physics.boundary.lid_velocity) == [U, 0.0]
    assert scene.requirements()["moving_lid"] and scene.requirements()["shifting"] == "sun2019"


def test_the_exported_lid_carries_its_velocity_and_the_other_walls_are_at_rest(tmp_path):
    c = case_mod.load("lid_driven_cavity", COARSE)
    scene = ldc.build_scene(c)
    scenefile.write_scene(scene, tmp_path)
    doc = json.loads((tmp_path / "scene.json").read_text())
    assert doc["boundary"]["lid_velocity"] == [1.0, 0.0]
    assert doc["shifting"] == {"kind": "sun2019", "speed": 1.0} and doc["density"]["kind"] == "continuity"
    mesh = meshio.read(tmp_path / "initial.vtu")
    wall = mesh.point_data["kind"] == 1
    y, vel = mesh.points[wall, 1], mesh.point_data["velocity"][wall]
    above = y > c["geometry.length"]
    assert above.sum() >= 3 * 20  # three layers over the whole lid (R = 3 dx)
    assert np.all(vel[above] == [1.0, 0.0, 0.0]) and np.all(vel[~above] == 0)
    assert np.all(mesh.point_data["velocity"][~wall] == 0)  # the fluid starts at rest


@pytest.mark.parametrize("over,key", [
    (["physics.viscosity.nu=0.002"], "physics.viscosity.nu"),              # Re = 500: no Ghia column
    (["physics.boundary.lid_velocity=[2.0, 0.0]"], "physics.boundary.lid_velocity"),   # not geometry.speed
    (["physics.boundary.slip=\"free_slip\""], "physics.boundary"),
    (["dimension=3"], "dimension"),
    (["time.samples=0", "time.outputs=4"], "time.samples"),               # one observation in the last fifth
])
def test_what_it_cannot_judge_is_refused(over, key):
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        case_mod.load("lid_driven_cavity", over)


def jittered_particles(n=30, jitter=0.3, seed=4):
    dx = 1.0 / n
    pos = lattice(np.zeros(2), np.ones(2), dx)
    return pos + jitter * dx * np.random.default_rng(seed).uniform(-1, 1, pos.shape), dx


def ghia_stations():
    y = refdata.load(ldc.U_LINE)["y"][1:-1]
    x = refdata.load(ldc.V_LINE)["x"][1:-1]
    return np.vstack([np.stack([np.full_like(y, 0.5), y], 1), np.stack([x, np.full_like(x, 0.5)], 1)])


def test_the_sampler_reproduces_a_linear_shear_to_round_off_even_beside_a_wall():
    """On a disordered set, at every station (the one 0.0234 L below the lid included, whose
    neighbours lie on one side): the linear fit is exact for a linear field."""
    pos, dx = jittered_particles()
    pts = ghia_stations()
    f = lambda x: 0.3 + 2.0 * x[:, 1] - 0.7 * x[:, 0]
    assert np.abs(ldc.sample(pts, pos, f(pos), 3 * dx) - f(pts)).max() < 1e-12


def test_a_plain_shepard_average_would_miss_the_shear_at_the_lid_by_what_the_docstring_says():
    """Why the sampler fits a plane: Shepard's average reads u = y at the W-weighted centroid of
    the neighbours, which the lid pulls 0.0021 L below Ghia's station y = 0.9766 L (50 across)."""
    pos, dx = lattice(np.zeros(2), np.ones(2), 1 / 50), 1 / 50
    station = np.array([[0.5, 0.9766]])
    r = np.linalg.norm(pos - station, axis=1)
    w = kernels.get("wendland_c2", 2).w(r, 3 * dx)
    shepard = float(w @ pos[:, 1] / w.sum())
    assert station[0, 1] - shepard == pytest.approx(0.0021, abs=5e-5)
    assert ldc.sample(station, pos, pos[:, 1], 3 * dx)[0] == pytest.approx(station[0, 1], abs=1e-12)


def test_a_station_with_too_few_particles_reads_nan():
    pos = np.array([[0.1, 0.1], [0.12, 0.1]])
    assert np.isnan(ldc.sample(np.array([[0.1, 0.1]]), pos, np.ones(2), 0.06))[0]


def test_stations_with_none_few_and_enough_neighbours_read_every_column_in_one_call():
    pos, dx = jittered_particles()
    lonely = np.array([[0.0, 0.0], [0.01, 0.0]])  # two particles far from the others
    pos = np.vstack([pos[np.all(pos > 0.3, axis=1)], lonely])
    pts = np.array([[5.0, 5.0], [0.6, 0.6], [0.005, 0.0], [0.8, 0.5]])  # none, enough, two, enough
    fields = np.stack([1.0 + pos[:, 0], 2.0 - 3.0 * pos[:, 1]], axis=1)
    got = ldc.sample(pts, pos, fields, 3 * dx)
    assert got.shape == (4, 2) and np.isnan(got[[0, 2]]).all()
    want = np.stack([1.0 + pts[:, 0], 2.0 - 3.0 * pts[:, 1]], axis=1)
    assert np.abs(got[[1, 3]] - want[[1, 3]]).max() < 1e-12
    assert np.array_equal(ldc.sample(pts, pos, fields[:, 1], 3 * dx), got[:, 1], equal_nan=True)  # one column alike
    assert np.isnan(ldc.sample(pts, pos[:0], fields[:0], 3 * dx)).all()  # no particles at all


def uniform_frames(case, speeds):
    """Metrics of frames whose fluid moves at one uniform velocity (u, v) = (c, c), c =
    speeds(t), observed at the case's outputs and samples."""
    scene = ldc.build_scene(case)
    obs = ldc.Observer(case, scene)
    times = np.union1d(scene.output_times, scene.sample_times)
    for t in times:
        vel = np.full_like(scene.positions, speeds(t))
        obs.observe(Frame(t, scene.positions, vel, np.full(len(vel), 1000.0), np.zeros(len(vel))))
    return times, obs.result()


def test_the_metrics_compare_the_averaged_window_with_the_inner_stations_over_u():
    c = case_mod.load("lid_driven_cavity", COARSE + ["geometry.speed=2.0", "physics.boundary.lid_velocity=[2.0, 0.0]",
                                                     "physics.viscosity.nu=0.02", "physics.shifting.speed=2.0"])
    U = 2.0
    times, ev = uniform_frames(c, lambda t: 0.1 * t)
    window = times >= 0.8 * times[-1]
    mean_c = 0.1 * times[window].mean()
    u_ref, v_ref = refdata.load(ldc.U_LINE)["u_re100"][1:-1], refdata.load(ldc.V_LINE)["v_re100"][1:-1]
    m = ev.metrics
    assert m["u_rms"] == pytest.approx(np.sqrt(np.mean((mean_c / U - u_ref) ** 2)), rel=1e-9)
    assert m["u_max"] == pytest.approx(np.max(np.abs(mean_c / U - u_ref)), rel=1e-9)
    assert m["v_max"] == pytest.approx(np.max(np.abs(mean_c / U - v_ref)), rel=1e-9)
    late = times >= 0.9 * times[-1]
    drift = 0.1 * (times[late].mean() - times[window & ~late].mean()) / U
    assert m["profile_change"] == pytest.approx(drift, rel=1e-9) and drift > 0.01
    assert ev.profiles["u_sim"].size == 15 and ev.profiles.attrs["reynolds"] == pytest.approx(100.0)
    u_conv = refdata.load(ldc.U_CONVERGED)["u_re100"][1:-1]
    assert m["u_rms_converged"] == pytest.approx(np.sqrt(np.mean((mean_c / U - u_conv) ** 2)), rel=1e-9)
    assert m["u_rms_converged"] != pytest.approx(m["u_rms"], rel=1e-3)  # another reference, not Ghia's again


def test_the_re1000_variant_is_judged_against_the_re1000_columns():
    c = case_mod.load("lid_driven_cavity_re1000", COARSE)
    assert "hard" in c.tags and all(g.get("reported") for g in c["gates"].values())
    _, ev = uniform_frames(c, lambda t: 0.0)  # a fluid at rest: every error is the reference's own size
    for comp, line, conv in (("u", ldc.U_LINE, ldc.U_CONVERGED), ("v", ldc.V_LINE, ldc.V_CONVERGED)):
        ghia, fd = refdata.load(line)[f"{comp}_re1000"][1:-1], refdata.load(conv)[f"{comp}_re1000"][1:-1]
        assert ev.metrics[f"{comp}_rms"] == pytest.approx(np.sqrt(np.mean(ghia**2)), rel=1e-9)
        assert ev.metrics[f"{comp}_rms_converged"] == pytest.approx(np.sqrt(np.mean(fd**2)), rel=1e-9)
    assert ev.profiles.attrs["reynolds"] == pytest.approx(1000.0)


def test_a_steady_flow_shows_no_change():
    _, ev = uniform_frames(case_mod.load("lid_driven_cavity", COARSE), lambda t: 0.25)
    assert ev.metrics["profile_change"] < 1e-12


def test_a_short_coarse_run_completes_and_the_lid_drags_the_fluid(tmp_path):
    """2 s at 20 across (about 2 s of wall time): the fluid under the lid already runs with it,
    and the flow, far from steady, shows in profile_change."""
    c = case_mod.load("lid_driven_cavity", COARSE + ["time.end=2.0", "time.outputs=4", "time.samples=20"])
    out = run_case(c, "reference", tmp_path, progress=False)
    assert out.completed, out.status
    prof, m = out.evaluation.profiles, out.evaluation.metrics
    assert float(prof["u_sim"][-1]) > 0.5   # y = 0.9766 L; Ghia's steady value 0.84 U
    assert float(prof["u_sim"].min()) < -0.05   # the return flow below the vortex has started
    assert m["profile_change"] > 0.01 and all(np.isfinite(list(m.values())))


class Viscous(ReferenceSolver):
    """Ten times the viscosity it is given: the flow of Re = 10 in place of 100."""

    def start(self, scene):
        p = scene.physics
        visc = dataclasses.replace(p.viscosity, nu=10 * p.viscosity.nu)
        super().start(dataclasses.replace(scene, physics=dataclasses.replace(p, viscosity=visc)))


@pytest.mark.slow
@pytest.mark.parametrize("solver,within", [("reference", True), (f"{__name__}:Viscous", False)])
def test_ten_times_the_viscosity_moves_the_rms_errors_out_of_their_bounds(tmp_path, solver, within):
    """30 across to the case's end, about 15 s each: the right solver's RMS errors are 0.0062 (u)
    and 0.0058 (v) with symplectic Euler, 0.0056 and 0.0064 with velocity Verlet; the viscous
    one's 0.029 and 0.029 with either (its up- and downflows nearly symmetric, as in Stokes flow:
    v 0.065 off at x = 0.80 L)."""
    c = case_mod.load("lid_driven_cavity", ["resolution.particles_across=30"])
    out = run_case(c, solver, tmp_path, progress=False)
    assert out.completed, out.status
    verdicts = {g.metric: g.passed for g in evaluate(c["gates"], out.evaluation.metrics)}
    assert verdicts["u_rms"] is within and verdicts["v_rms"] is within
