"""Our scene as a SPlisHSPlasH scene file (JSON), shared by the in-process adapter
(``solvers.splishsplash``) and the program driver (``solvers.splishsplash_cli``). It reads
the fields of ``scene.json`` (``scenefile.scene_dict``), so both see the same mapping, and it
needs no SPlisHSPlasH import.

Mapping (measured choices; where they differ from common practice, the numbers say why):
- tank: the shipped ``models/UnitBox.obj`` scaled to the container plus WALL_GAP r on every
  side (r = dx/2), ``isWall``, inverted, with Akinci 2012 boundary particles
  (``boundaryHandlingMethod`` 0; the default volume maps made fluid next to walls ~2x
  over-dense and blew up). Akinci particles sit on the mesh surface, (1 + WALL_GAP) r from
  the first fluid layer. At a gap of r (our first wall layer's place) the single boundary
  layer over-counts at edges and corners: rho 1.13 rho0 at the start of the 3D dam break,
  which kicked it to 3.7 m/s in the first step; at 1.15 r 1.024 and 0.07 m/s; at 1.2 r
  1.000 and 0.002 m/s. The tank is then 0.2 dx wider per axis;
- fluid: one block that reproduces the scene's lattice particle for particle (radius dx/2;
  a block placed 2.15 radii from the walls leaves ~20 % less fluid than the scene:
  3249 against 4000 particles, the column then 19 % lower);
- EOS: WCSPH's Tait form with stiffness rho0 c0^2 / gamma and exponent gamma; IISPH (Ihmsen
  et al. 2014, IEEE TVCG 20:426) and DFSPH (Bender & Koschier 2017, IEEE TVCG 23:1193) are
  incompressible solvers and ignore c0;
- viscosity: its "Standard" (explicit) viscosity with the scene's nu, or for artificial
  viscosity its shear equivalent nu = alpha c0 h_s / (2 (d + 2)) (Monaghan 2005, Rep. Prog.
  Phys. 68:1703, sec. 5.4; h_s the smoothing length, half the support radius, as in alpha);
  a fixed 0.01 m^2/s is 8x the 3D dam break's equivalent and explicit-unstable at DFSPH's
  steps (that dam break expanded to 0.66 rho0);
- time step: WCSPH a fixed acoustic step cfl h_s / c0 (its own CFL ignores the sound speed);
  IISPH and DFSPH their CFL (factor 0.5); both at most the explicit viscous limit viscous_cfl h_s^2 / nu
  (Morris et al. 1997 eq. 12).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# SPlisHSPlasH's SimulationMethods; not PBF (2), whose constraint multipliers are no pressure
METHODS = {"wcsph": 0, "iisph": 3, "dfsph": 4}
WALL_GAP = 1.2  # boundary-particle surface this many radii outside the wall (module doc)
DFSPH_MAX_DT = 0.005  # s, SPlisHSPlasH's own default cflMaxTimeStepSize


def shear_viscosity(scene: dict, override: float | None = None) -> float:
    """m^2/s for its Standard viscosity: ``override``, the scene's nu, or alpha's equivalent."""
    if override is not None:
        return float(override)
    v = scene["viscosity"]
    if v is None or v["kind"] == "none":
        return 0.0
    if v["kind"] == "artificial":  # Monaghan 2005 sec. 5.4: nu = alpha c h_s / (2 (d + 2))
        return v["alpha"] * scene["eos"]["sound_speed"] * scene["smoothing_length"] / (2 * (scene["dimension"] + 2))
    return float(v["nu"])


def viscous_dt(scene: dict, nu: float) -> float:
    """s: the explicit viscous limit viscous_cfl h_s^2 / nu (Morris et al. 1997 eq. 12)."""
    return scene["viscous_cfl"] * scene["smoothing_length"]**2 / nu if nu > 0 else np.inf


def splash_scene(scene: dict, fluid_lo, fluid_hi, data_dir: Path, method: str = "wcsph",
                 viscosity: float | None = None) -> dict:
    """The SPlisHSPlasH scene for ``scene`` (a ``scene.json`` dict) whose fluid particles span
    [fluid_lo, fluid_hi]; ``data_dir`` holds SPlisHSPlasH's ``models/``."""
    r = 0.5 * scene["spacing"]
    lo_box, hi_box = np.asarray(scene["container"]["lo"]), np.asarray(scene["container"]["hi"])
    eos = scene["eos"]
    g = scene["gravity"] if scene["gravity"] is not None else [0.0, 0.0, 0.0]
    # a block [start, end] is filled from start + 2r to end - 2r at spacing 2r: this one
    # reproduces the scene's own lattice, particle for particle
    lo = np.asarray(fluid_lo, float) - 2 * r
    hi = np.asarray(fluid_hi, float) + 2 * r
    conf = {"particleRadius": r, "simulationMethod": METHODS[method], "gravitation": [float(c) for c in g],
            "boundaryHandlingMethod": 0, "enableVTKExport": False, "enableZSort": False,
            "particleAttributes": "density;velocity"}
    nu = shear_viscosity(scene, viscosity)
    limit = viscous_dt(scene, nu)
    dt = float(min(scene["cfl"] * scene["smoothing_length"] / eos["sound_speed"], limit))
    if method == "wcsph":
        conf.update(timeStepSize=dt, cflMethod=0,
                    WCSPH={"stiffness": scene["rho0"] * eos["sound_speed"]**2 / eos["exponent"], "exponent": eos["exponent"]})
    else:
        conf.update(timeStepSize=dt, cflMethod=1, cflFactor=0.5, cflMaxTimeStepSize=float(min(DFSPH_MAX_DT, limit)))
    return {
        "Configuration": conf,
        "Materials": [{"id": "Fluid", "density0": scene["rho0"], "viscosityMethod": 1,
                       "Standard viscosity": {"viscosity": nu}}],
        "RigidBodies": [{"geometryFile": str(Path(data_dir) / "models" / "UnitBox.obj"),
                         "translation": [float(c) for c in 0.5 * (lo_box + hi_box)],
                         "scale": [float(c) for c in hi_box - lo_box + 2 * WALL_GAP * r], "isDynamic": False,
                         "isWall": True, "mapInvert": True, "mapThickness": 0.0, "mapResolution": [20, 20, 20]}],
        "FluidBlocks": [{"denseMode": 0, "start": [float(c) for c in lo], "end": [float(c) for c in hi]}],
    }
