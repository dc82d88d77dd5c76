"""Each watchdog trigger fires on a synthetic frame; a healthy frame passes."""

import numpy as np
import pytest

from sphbench import case as case_mod
from sphbench.runner import watchdog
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
