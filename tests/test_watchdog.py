"""Each watchdog trigger fires on a synthetic frame; a healthy frame passes."""

import dataclasses

import numpy as np
import pytest

from sphbench import case as case_mod
from sphbench.watchdog import KineticEnergyWatch, velocity_scale, watchdog
from sphbench.solvers import Frame
from sphbench.validations import hydrostatic


@pytest.fixture
def scene():
    return hydrostatic.build_scene(case_mod.load("hydrostatic", ["resolution.particles_across=10"]))


def frame(scene, **change):
    n = scene.n_particles
    f = Frame(0.1, scene.positions.copy(), np.zeros((n, 2)), np.full(n, 1000.0), np.zeros(n))
    for k, v in change.items():
        getattr(f, k)[0] = v
    return f


def test_healthy_frame_passes(scene):
    assert watchdog(frame(scene), scene) is None


@pytest.mark.parametrize("change,words", [
    ({"pressure": np.nan}, "non-finite"),
    ({"velocities": [np.inf, 0.0]}, "non-finite"),
    ({"positions": [-0.5, 0.5]}, "left the domain"),
    ({"density": 2500.0}, "density ratio"),
])
def test_each_trigger_fires(scene, change, words):
    assert words in watchdog(frame(scene, **change), scene)


def test_a_particle_just_outside_within_one_support_is_tolerated(scene):
    assert watchdog(frame(scene, positions=[-0.5 * scene.support_radius, 0.5]), scene) is None


def test_one_dilute_spray_particle_is_tolerated_a_dilute_bulk_is_not(scene):
    assert watchdog(frame(scene, density=250.0), scene) is None
    f = frame(scene)
    f.density[: scene.n_particles // 10] = 400.0
    assert "density ratio" in watchdog(f, scene)


def resting_scene(scene, after=1.0):
    return dataclasses.replace(scene, at_rest_after=after, ke_growth=10.0, end_time=3.0)  # window 1.0..1.5 s


def moving(scene, t, speed):
    f = frame(scene)
    f.time = t
    f.velocities[:, 0] = speed
    return f


def test_kinetic_energy_growing_in_a_resting_flow_trips(scene):
    watch = KineticEnergyWatch(resting_scene(scene))
    u = velocity_scale(scene)
    assert watch(moving(scene, 0.5, 1.0 * u)) is None       # before at_rest_after: not watched
    assert watch(moving(scene, 1.1, 0.02 * u)) is None      # the reference window: its largest value
    assert watch(moving(scene, 1.3, 0.01 * u)) is None
    assert watch(moving(scene, 1.6, 0.06 * u)) is None      # 9x: within the growth factor
    assert "kinetic energy" in watch(moving(scene, 1.7, 0.07 * u))  # 12x


def test_a_decaying_slosh_through_zero_is_not_growth(scene):
    """Kinetic energy of an oscillation passes near zero; growth is measured from the window's peak."""
    watch = KineticEnergyWatch(resting_scene(scene))
    u = velocity_scale(scene)
    for t, amp in [(1.1, 0.2), (1.2, 1e-3), (1.4, 0.15), (1.6, 1e-4), (1.8, 0.12), (2.5, 0.1)]:
        assert watch(moving(scene, t, amp * u)) is None


def test_a_still_flow_that_starts_moving_trips(scene):
    watch = KineticEnergyWatch(resting_scene(scene))
    assert watch(moving(scene, 1.1, 0.0)) is None
    assert "kinetic energy" in watch(moving(scene, 1.6, 0.1 * velocity_scale(scene)))


def test_kinetic_energy_growth_below_the_rest_floor_is_jitter(scene):
    watch = KineticEnergyWatch(resting_scene(scene))
    u = velocity_scale(scene)
    assert watch(moving(scene, 1.1, 1e-4 * u)) is None
    assert watch(moving(scene, 1.6, 0.9e-2 * u)) is None     # 8100x, but still below the floor


def test_a_case_not_declared_at_rest_is_not_watched(scene):
    watch = KineticEnergyWatch(scene)
    assert watch(moving(scene, 1.1, 0.0)) is None
    assert watch(moving(scene, 2.9, velocity_scale(scene))) is None


def test_the_hydrostatic_case_declares_rest_after_its_gravity_ramp():
    c = case_mod.load("hydrostatic")
    assert c["stability.at_rest_after"] >= c["physics.gravity_ramp"]


@pytest.mark.parametrize("dim", [2, 3])
def test_squared_norms_are_numpys_sums_bit_for_bit(dim):
    """The watchdog, the observers and the metrics share one |u|^2; speeding it up must not
    move a reported number by a bit."""
    from sphbench.metrics import squared_norms

    rng = np.random.default_rng(dim)
    u = rng.standard_normal((5000, dim)) * 10.0 ** rng.uniform(-6, 6, (5000, 1))
    np.testing.assert_array_equal(squared_norms(u), np.sum(u**2, axis=1))
