"""Nothing written is lost: SIGINT and SIGTERM end a run as interrupted with results.nc
written; a run killed outright is shown as incomplete, never skipped."""

import os
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

from sphbench import cli, store, vtk

LONG = ["run", "hydrostatic", "--quiet", "--set", "resolution.particles_across=10", "--set", "time.end=1000",
        "--set", "time.outputs=20000"]


def start_long_run(out):
    # as from a terminal: a shell's background job (as CI may be) would start with SIGINT ignored
    proc = subprocess.Popen([sys.executable, "-m", "sphbench.cli", *LONG, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120  # includes a cold numba compile on a fresh machine
    while time.monotonic() < deadline:
        if len(list(out.glob("runs/hydrostatic/reference/*/vtk/frame_*.vtu"))) >= 3:  # stepping, outputs written
            return proc
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    proc.kill()
    pytest.fail("the run did not start stepping within 120 s")


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_the_run_with_its_results_written(tmp_path, sig, code):
    proc = start_long_run(tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    run, = store.runs(tmp_path)
    with xr.open_dataset(run.results) as ds:
        status = ds.attrs["status"]
        assert status.startswith(f"interrupted by {sig.name} at t = ")
        assert ds["time"].size >= 3 and "pressure_rel_l2_series" in ds and int(ds.attrs["steps"]) > 0
    t = float(status.split("t = ")[1].split()[0])
    assert 0 < t < 1000
    frames = sorted(f.name for f in (run.dir / "vtk").glob("frame_*.vtu"))
    assert len(frames) >= 3
    # the collection is written as the run ends, interrupted too: it names every frame written
    assert [f.name for _, f in vtk.series_files(run.dir / "vtk" / "series.pvd")] == frames
    assert err.strip().endswith(str(run.results)) and status in err and len(err.strip().splitlines()) == 1


def test_interrupted_and_killed_runs_are_shown_as_such(tmp_path, capsys):
    proc = start_long_run(tmp_path / "a")
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    proc = start_long_run(tmp_path / "b")
    proc.kill()  # SIGKILL: no chance to write anything
    proc.communicate(timeout=60)
    assert cli.main(["gate", "--from", str(tmp_path / "a"), "hydrostatic"]) == 2
    assert "interrupted by SIGTERM" in capsys.readouterr().out
    assert cli.main(["gate", "--from", str(tmp_path / "b"), "hydrostatic"]) == 2
    # killed outright, the run leaves no collection, and its frames still read as a folder
    killed, = store.runs(tmp_path / "b")
    assert not (killed.dir / "vtk" / "series.pvd").exists()
    times = [t for t, _, _ in vtk.read_series(killed.dir / "vtk")]  # from each frame's own TimeValue
    assert len(times) >= 3 and times[0] == 0.0 and len(set(times)) == len(times)
    assert "incomplete: no results.nc" in capsys.readouterr().out
    cli.main(["report", "--out", str(tmp_path / "b")])
    page = (tmp_path / "b" / "index.html").read_text()
    assert "incomplete: no results.nc" in page


def test_two_processes_share_one_out_folder(tmp_path):
    """Run folders are made with an exclusive mkdir: two writers never share one."""
    cmd = [sys.executable, "-m", "sphbench.cli", "run", "kernels", "--quiet", "--out", str(tmp_path)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.DEVNULL) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    runs = store.runs(tmp_path)
    assert len(runs) == 2 and all(r.status == "completed" for r in runs) and runs[0].dir != runs[1].dir
    assert runs[0].run_key == runs[1].run_key


def test_a_run_in_progress_is_running_not_incomplete(tmp_path):
    d = store.new_run(tmp_path, "hydrostatic", "reference", "k" * 20, {"tags": []})
    assert store.read(d).status.startswith(f"running (pid {os.getpid()}")


def test_a_signal_surfacing_in_compiled_code_outside_the_solver_still_ends_the_run_as_interrupted(tmp_path,
                                                                                                monkeypatch):
    """A signal landing while numba loads a function from its cache (the watchdog's distance
    function) comes back as ``SystemError: ... returned a result with an exception set``: the
    run ends as interrupted with its results written, not as an internal error."""
    from sphbench import case as case_mod, runner

    seen = []

    def watchdog(frame, scene, scale=None):
        seen.append(frame.time)
        if len(seen) == 2:
            try:
                raise runner.Interrupted(signal.SIGTERM)
            except runner.Interrupted as e:
                raise SystemError("CPUDispatcher(<function _box_phi_many>) returned a result with an exception set") from e
        return None

    monkeypatch.setattr(runner, "watchdog", watchdog)
    case = case_mod.load("hydrostatic", ["resolution.particles_across=10", "time.end=0.2", "time.outputs=4"])
    with pytest.raises(runner.Interrupted) as caught:
        runner.run_case(case, out=tmp_path, progress=False)
    outcome = caught.value.outcome
    assert caught.value.signum == signal.SIGTERM and outcome.status.startswith("interrupted by SIGTERM at t = ")
    with xr.open_dataset(outcome.results_path) as ds:
        assert ds.attrs["status"] == outcome.status
