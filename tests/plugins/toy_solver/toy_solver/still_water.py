"""A toy validation kind for sphbench's plugin tests, shipped by a third party with its own
case (``cases/still_water.toml``) and reference file (``reference/still_water_probes.csv``):
water at rest in a box; the pressure at the probe depths the reference file lists must be
rho0 g depth."""

import csv
from pathlib import Path

import numpy as np

from sphbench import case as case_mod
from sphbench.case import Field
from sphbench.validations import common

HERE = Path(__file__).parent
CASES_DIR = HERE / "cases"
IDENTITY = "toy still_water 0.0.1"

GEOMETRY_SCHEMA = {
    "tank": Field(case_mod.vector(lengths=(2,), positive_entries=True), doc="tank extent [x, y], m"),
    "fluid_height": Field(case_mod.positive(), doc="water depth H, m"),
}
METRICS = {
    "probe_pressure_error": ("1", "largest |p - rho0 g d| / (rho0 g H) over the probes, last frame"),
    "max_speed": ("m/s", "largest particle speed, last frame"),
}


def check_case(case):
    common.check_physics(case)
    common.check_vertical_gravity(case, "still water")
    if case["dimension"] != 2:
        raise case.error("dimension", "still water is a 2D case")


def build_scene(case):
    tank = common.tank_extent(case)
    H = case["geometry.fluid_height"]
    return common.block_in_box_scene(case, np.array([tank[0], H]), H / case["resolution.particles_across"])


def probes() -> np.ndarray:
    with open(HERE / "reference" / "still_water_probes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["depth_over_H"]) for r in rows])


class Observer:
    def __init__(self, case, scene):
        self.scene, self.H = scene, case["geometry.fluid_height"]
        self.g = -float(scene.physics.gravity[1])
        self.times, self.last = [], None

    def observe(self, frame):
        self.times.append(frame.time)
        self.last = frame

    def result(self):
        f, dx, rho0 = self.last, self.scene.spacing, self.scene.physics.eos.rho0
        scale = rho0 * self.g * self.H
        errors = []
        for d in probes():
            near = np.abs(f.positions[:, 1] - (self.H - d * self.H)) < dx
            errors.append(abs(float(np.mean(f.pressure[near])) - rho0 * self.g * d * self.H) / scale)
        return common.Evaluation(
            metrics={"probe_pressure_error": max(errors),
                     "max_speed": float(np.sqrt(np.max(np.sum(f.velocities**2, axis=1))))},
            times=np.array(self.times), units={"probe_pressure_error": "1", "max_speed": "m/s"})
