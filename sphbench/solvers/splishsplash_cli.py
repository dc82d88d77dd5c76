"""Drive SPlisHSPlasH's own ``splash`` program on an exported scene: the program behind the
shipped external solver ``splishsplash-cli`` (``described/splishsplash-cli.toml``).

    python -m sphbench.solvers.splishsplash_cli SCENE_JSON INITIAL_VTU OUTDIR

It translates ``scene.json`` into a SPlisHSPlasH scene with the in-process adapter's mapping
(``splishsplash_scene``), runs ``splash --no-gui --stopAt T --output-dir DIR`` with VTK export
at one frame per observation interval, and keeps ``OUTDIR/series.pvd`` naming the frames
written so far, so sphbench reads them while the program runs.

Time mapping: SPlisHSPlasH writes its frame k (files ``ParticleData_Fluid_<k>.vtk``, k from
1) after the first step that reaches (k - 1) / fps; it does not shorten steps, so the frame
holds the state up to one time step after its nominal time, which is the time the .pvd
gives. The in-process adapter's ``advance(t)`` stops at the same step. ``splash`` has no
time-dependent gravity, so a gravity ramp cannot be run (the description declares it).
WCSPH only: its VTK export carries pressure in Pa; DFSPH's export has no pressure field.
Exit status: the program's, or 2 with one line on stderr for a scene it cannot run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np

from ..vtk import write_pvd
from ..scene import evenly_spaced
from .splishsplash_scene import splash_scene

POLL = 0.1  # s between looks for new frames


class SceneRefused(Exception):
    """A scene this driver cannot run; the message is one line."""


def frame_rate(frame_times: list[float]) -> float:
    """Frames per second when ``frame_times`` are 0, dt, 2 dt, ...: SPlisHSPlasH exports at a
    fixed rate only."""
    t = np.asarray(frame_times, float)
    if len(t) < 2 or t[0] != 0.0:
        raise SceneRefused("frame_times must start at 0 and hold at least two times")
    if t[1] <= 0 or not evenly_spaced(t):
        raise SceneRefused("frame_times are not evenly spaced: splash exports at a fixed rate only")
    return 1.0 / t[1]


def translate(scene: dict, initial: Path, data_dir: Path) -> tuple[dict, float]:
    """The SPlisHSPlasH scene with VTK export, and the frame step in s."""
    if scene.get("schema_version") != 2:
        raise SceneRefused(f"scene.json schema_version {scene.get('schema_version')!r}: this driver reads 2")
    if scene["dimension"] != 3:
        raise SceneRefused(f"dimension {scene['dimension']}: SPlisHSPlasH runs 3D scenes only")
    if scene.get("gravity_ramp"):
        raise SceneRefused("a gravity ramp: splash has no time-dependent gravity")
    mesh = meshio.read(initial)
    fluid = np.asarray(mesh.point_data["kind"]).ravel() == 0
    pts = np.asarray(mesh.points, float)[fluid]
    fps = frame_rate(scene["frame_times"])
    out = splash_scene(scene, pts.min(axis=0), pts.max(axis=0), data_dir, "wcsph")
    out["Configuration"].update(enableVTKExport=True, dataExportFPS=fps,
                                particleAttributes="velocity;density;pressure")
    return out, 1.0 / fps


def _splash() -> str:
    here = Path(sys.executable).parent / "splash"
    found = str(here) if here.is_file() else shutil.which("splash")
    if found is None:
        raise SceneRefused("program 'splash' not found: pip install 'sphbench[splishsplash]'")
    return found


def _publish(vtk_dir: Path, pvd: Path, step: float, n_frames: int, finished: bool, published: int) -> int:
    """Name in the .pvd every frame file SPlisHSPlasH has finished; returns how many."""
    def exists(k):
        return (vtk_dir / f"ParticleData_Fluid_{k}.vtk").is_file()

    k = published
    # file k is complete once file k + 1 exists, or once the program has ended
    while k < n_frames and exists(k + 1) and (finished or exists(k + 2)):
        k += 1
    if k > published:
        write_pvd(pvd, [(i * step, os.path.relpath(vtk_dir / f"ParticleData_Fluid_{i + 1}.vtk", pvd.parent))
                        for i in range(k)])
    return k


def run(scene_json: Path, initial: Path, outdir: Path) -> int:
    scene = json.loads(Path(scene_json).read_text())
    program = _splash()
    work = Path(outdir) / "splash"
    work.mkdir(parents=True, exist_ok=True)
    conf, step = translate(scene, initial, Path(program).parent / "data")
    (work / "scene.json").write_text(json.dumps(conf, indent=1))
    n_frames = len(scene["frame_times"])
    # half a frame past the end, so the last frame is written whatever the rounding of its time
    stop = scene["frame_times"][-1] + 0.5 * step
    env = {**os.environ, "LD_PRELOAD": "libGLdispatch.so.0"}  # or it segfaults in __glDispatchInit
    cmd = [program, "--no-gui", "--no-initial-pause", "--stopAt", f"{stop:.17g}",
           "--output-dir", str(work), str(work / "scene.json")]
    with open(work / "splash-log.txt", "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=sys.stderr)
        signal.signal(signal.SIGTERM, lambda *_: (proc.terminate(), sys.exit(143)))
        published = 0
        while True:
            code = proc.poll()
            published = _publish(work / "vtk", Path(outdir) / "series.pvd", step, n_frames, code is not None, published)
            if code is not None:
                break
            time.sleep(POLL)
    if code == 0 and published < n_frames:
        print(f"splash wrote {published} of {n_frames} frames", file=sys.stderr)
        return 2
    return code if code >= 0 else 128 - code


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("initial", type=Path)
    ap.add_argument("outdir", type=Path)
    args = ap.parse_args(argv)
    try:
        return run(args.scene, args.initial, args.outdir)
    except (SceneRefused, OSError, KeyError, ValueError) as e:
        print(f"splishsplash-cli: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
