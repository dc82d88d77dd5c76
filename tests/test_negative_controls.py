"""Every gate of a ``ci`` case fails for a deliberately wrong solver, run at settings where the
right solver passes it: a gate that cannot tell them apart has not earned its place.

(The ``kernels`` gates have theirs in ``test_kernels_case.py``: a kernel normalised 5 % off.)
"""

import pytest

from sphbench import case as case_mod
from sphbench.identity import PACKAGE
from sphbench.runner import run_case

WRONG = '''
import dataclasses

import numpy as np
from toy_solver import ToySolver

from sphbench.solvers.reference import ReferenceSolver


def _scaled(scene, gravity=1.0, nu=1.0):
    p = scene.physics
    visc = p.viscosity if p.viscosity is None or p.viscosity.nu is None else \\
        dataclasses.replace(p.viscosity, nu=p.viscosity.nu * nu)
    g = None if p.gravity is None else p.gravity * gravity
    return dataclasses.replace(scene, physics=dataclasses.replace(p, gravity=g, viscosity=visc))


class HeavyGravity(ReferenceSolver):
    """Applies gravity 5 % too strong."""
    def start(self, scene):
        super().start(_scaled(scene, gravity=1.05))


class HalfViscosity(ReferenceSolver):
    """Uses half the kinematic viscosity it is given."""
    def start(self, scene):
        super().start(_scaled(scene, nu=0.5))


class Frozen(ReferenceSolver):
    """Never moves a particle: every frame is the initial state at the time asked for."""
    def advance(self, t, monitor=None):
        f = self.frame()
        f.time = t
        return f


class HeavyToy(ToySolver):
    """The analytic column with 5 % too much gravity."""
    def start(self, scene):
        super().start(_scaled(scene, gravity=1.05))
'''


@pytest.fixture(scope="module")
def wrong(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wrong")
    (folder / "wrong_solvers.py").write_text(WRONG)
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(folder))
    mp.syspath_prepend(str(PACKAGE.parent / "tests" / "plugins" / "toy_solver"))
    yield "wrong_solvers"
    mp.undo()


def verdicts(name, overrides, solver, out):
    outcome = run_case(case_mod.load(name, overrides), solver, out, progress=False)
    assert outcome.completed, outcome.status
    return {g.metric: g.passed for g in outcome.gates}


def test_every_ci_gate_has_a_control_here_or_in_the_kernels_tests():
    ci = {n: list(case_mod.load(n)["gates"]) for n in case_mod.case_names() if "ci" in case_mod.load(n).tags}
    assert set(ci) == {"hydrostatic", "kernels", "poiseuille"}, "a new ci case needs its negative controls"
    assert ci["hydrostatic"] == ["pressure_rel_l2"]
    assert set(ci["poiseuille"]) == {"velocity_rel_l2_steady", "velocity_rel_l2_max"}


COLUMN = ["resolution.particles_across=30", "time.end=2.0"]


@pytest.mark.parametrize("solver,passes", [("reference", True), ("wrong_solvers:HeavyGravity", False)])
def test_hydrostatic_gate_catches_gravity_5_percent_off(wrong, tmp_path, solver, passes):
    assert verdicts("hydrostatic", COLUMN, solver, tmp_path) == {"pressure_rel_l2": passes}


@pytest.mark.parametrize("solver,passes", [("toy", True), ("wrong_solvers:HeavyToy", False)])
def test_hydrostatic_gate_catches_an_analytic_column_5_percent_off(wrong, tmp_path, solver, passes):
    if solver == "toy":
        solver = "toy_solver:ToySolver"
    got = verdicts("hydrostatic", ["resolution.particles_across=20", "time.end=0.2", "time.outputs=2"], solver,
                   tmp_path)
    assert got == {"pressure_rel_l2": passes}


CHANNEL = ["resolution.particles_across=20"]


@pytest.mark.parametrize("solver,passes", [
    ("reference", {"velocity_rel_l2_steady": True, "velocity_rel_l2_max": True}),
    ("wrong_solvers:HalfViscosity", {"velocity_rel_l2_steady": False, "velocity_rel_l2_max": False}),
    ("wrong_solvers:Frozen", {"velocity_rel_l2_steady": False, "velocity_rel_l2_max": False}),
])
def test_poiseuille_gates_catch_half_the_viscosity_and_a_frozen_flow(wrong, tmp_path, solver, passes):
    assert verdicts("poiseuille", CHANNEL, solver, tmp_path) == passes
