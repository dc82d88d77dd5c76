"""Poiseuille flow: the series solution, the observer, a short run, and sweep reuse."""

import numpy as np
import pytest

from sphbench import analytic, case as case_mod, cli
from sphbench.runner import run_case
from sphbench.solvers import Frame
from sphbench.sweep import fit_order, split_values
from sphbench.validations import poiseuille

SERIES = [  # t, u(L/2)/v0, u(L/4)/v0: Morris, Fox & Zhu (1997)'s series evaluated independently of sphbench
    (0.0225, 0.17862, 0.16192), (0.045, 0.33877, 0.28144), (0.1125, 0.65999, 0.50958),
    (0.225, 0.88798, 0.67079), (1.0, 0.99995, 0.74996)]


@pytest.mark.parametrize("t,mid,quarter", SERIES)
def test_series_matches_an_independent_table(t, mid, quarter):
    L, nu, F = 1e-3, 1e-6, 1e-4
    v0 = analytic.poiseuille_peak(F, nu, L)
    assert analytic.poiseuille_velocity(L / 2, t, F, nu, L) / v0 == pytest.approx(mid, abs=6e-6)
    assert analytic.poiseuille_velocity(L / 4, t, F, nu, L) / v0 == pytest.approx(quarter, abs=6e-6)


def test_series_starts_from_rest_and_scales_with_F_nu_L():
    y = np.linspace(0, 2e-3, 9)
    assert np.abs(analytic.poiseuille_velocity(y, 0.0, 1e-4, 1e-6, 2e-3)).max() < 1e-12 * analytic.poiseuille_peak(1e-4, 1e-6, 2e-3)
    # u(y, t; F, nu, L) = (F L^2/nu) f(y/L, nu t/L^2)
    a = analytic.poiseuille_velocity(0.3e-3, 0.05, 1e-4, 1e-6, 1e-3)
    b = analytic.poiseuille_velocity(0.6e-3, 0.05 * 4 / 2, 3e-4, 2e-6, 2e-3)
    assert b == pytest.approx(a * 3 * 4 / 2, rel=1e-10)


def test_series_at_early_times_is_free_acceleration_away_from_the_plates():
    # before viscosity has diffused sqrt(nu t) from the plates the fluid accelerates freely,
    # u = F t: at nu t / L^2 = 1e-4 the sum takes 58 terms, which cancel to the series'
    # truncation (1e-12 of the peak v0)
    L, nu, F, t = 1e-3, 1e-6, 1e-4, 1e-4
    y = np.linspace(0.2 * L, 0.8 * L, 40001)  # more points than one block of the sum (2^20 / 58)
    u = analytic.poiseuille_velocity(y, t, F, nu, L)
    assert np.abs(u - F * t).max() < 1e-12 * analytic.poiseuille_peak(F, nu, L)
    assert u[30000] == pytest.approx(analytic.poiseuille_velocity(y[30000:30001], t, F, nu, L)[0], rel=1e-12)


@pytest.mark.parametrize("over", [[], ["physics.body_force=[5e-4, 0]"], ["physics.viscosity.nu=3e-6"],
                                  ["geometry.width=2e-3", "geometry.length=2e-3"]])
def test_observer_moves_with_F_nu_L(over):
    c = case_mod.load("poiseuille", over + ["resolution.particles_across=10"])
    scene = poiseuille.build_scene(c)
    F, nu, L = scene.physics.body_force[0], scene.physics.viscosity.nu, c["geometry.width"]
    obs = poiseuille.Observer(c, scene)
    for t in (0.05, 0.2):
        u = analytic.poiseuille_velocity(scene.positions[:, 1], t, F, nu, L)
        vel = np.stack([u, np.zeros_like(u)], axis=1)
        obs.observe(Frame(t, scene.positions, vel, np.full(len(u), 1000.0), np.zeros(len(u))))
    m = obs.result().metrics
    assert m["velocity_rel_l2_max"] < 1e-12 and m["max_transverse_speed"] == 0


def test_short_coarse_run_within_bound(tmp_path):
    c = case_mod.load("poiseuille", ["resolution.particles_across=10", "time.end=0.1125",
                                     "time.outputs=[0.0225, 0.045, 0.1125]"])
    out = run_case(c, "reference", tmp_path, progress=False)
    m = out.evaluation.metrics
    assert out.completed and m["velocity_rel_l2_max"] < 0.06   # measured 0.05 at 10 across over 1 s
    assert m["max_transverse_speed"] < 1e-3


def test_poiseuille_needs_no_slip_walls():
    with pytest.raises(case_mod.CaseError, match="physics.boundary: Poiseuille flow needs no-slip"):
        case_mod.load("poiseuille", ["physics.boundary.kind=penalty"])


def test_sweep_values_and_order():
    assert split_values("geometry.tank=[1.0, 2.0],[3.0, 4.0]") == ("geometry.tank", [[1.0, 2.0], [3.0, 4.0]])
    assert split_values("physics.viscosity.kind=mueller2003,morris")[1] == ["mueller2003", "morris"]
    dx = np.array([0.1, 0.05, 0.025])
    assert fit_order(dx, 3 * dx**2)[0] == pytest.approx(2.0)
    assert np.isnan(fit_order([0.1], [1.0])[0])


def test_sweep_reuses_identical_runs(tmp_path, capsys):
    argv = ["sweep", "poiseuille", "--quiet", "--out", str(tmp_path), "--set", "resolution.particles_across=8,10",
            "--set", "time.end=0.02", "--set", "time.outputs=2"]
    assert cli.main(argv) == 0
    first = capsys.readouterr().out
    assert first.count(" ran ") == 2 and "order" in first
    assert cli.main(argv) == 0
    again = capsys.readouterr().out
    assert again.count("│ reused │") == 2 and again.count("(same run key; --force reruns)") == 2
    assert len(list(tmp_path.glob("runs/poiseuille/reference/*/results.nc"))) == 2
