"""Bad input raises the exception class of the CLI's exit code with the CLI's one-line message and
writes nothing; Ctrl-C stops a job cleanly as KeyboardInterrupt and leaves Python's handler in place."""

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import nlgeo

SOURCE = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DATA = SOURCE / "data" / "meshes"
CLI = os.environ.get("NLGEO_BINARY", "nlgeo")
# The CLI's exit codes (docs/usage.md, "Exit codes and bad input"): input 1, parameter 3, output 4.
EXIT = {nlgeo.InputError: 1, nlgeo.ParameterError: 3, nlgeo.SceneError: 3, nlgeo.OutputError: 4}


def cli_error(*args):
    run = subprocess.run([CLI, *map(str, args), "--quiet"], capture_output=True, text=True)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nlgeo: error: "), run.stderr
    return run.returncode, lines[0].removeprefix("nlgeo: error: ")


def assert_same_error(kind, call, *cli_args):
    code, message = cli_error(*cli_args)
    with pytest.raises(kind) as info:
        call()
    assert str(info.value) == message
    assert EXIT[kind] == code


def test_missing_mesh():
    assert_same_error(nlgeo.InputError, lambda: nlgeo.load_mesh("/nonexistent/part.stl"), "sdf", "/nonexistent/part.stl", "--voxel", 1)


def test_mesh_that_encloses_nothing():
    mesh = nlgeo.load_mesh(DATA / "moebius.obj")
    assert_same_error(nlgeo.InputError, lambda: nlgeo.sdf_grid(mesh, 0.1), "sdf", DATA / "moebius.obj", "--voxel", 0.1)


def test_bad_voxel_and_band():
    mesh = nlgeo.load_mesh(DATA / "l_bracket.obj")
    assert_same_error(nlgeo.ParameterError, lambda: nlgeo.sdf_grid(mesh, -1), "sdf", DATA / "l_bracket.obj", "--voxel", -1)
    assert_same_error(nlgeo.ParameterError, lambda: nlgeo.sdf_grid(mesh, 0.1, epsilon=0.3, band=0.1), "sdf", DATA / "l_bracket.obj",
                      "--voxel", 0.1, "--epsilon", 0.3, "--band", 0.1)


def test_bad_scene_writes_nothing(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text('[geometry]\nshape = "ball"\nradius = 0.5\n\n[discretization]\nh = 0.1\nkernal = "quintic"\n')
    out = tmp_path / "out"
    assert_same_error(nlgeo.SceneError, lambda: nlgeo.solve(scene, out=out, progress=False), "solve", scene, "--out", out)
    assert not out.exists()
    with pytest.raises(nlgeo.SceneError, match="kernal"):
        nlgeo.solve({"geometry": {"shape": "ball", "radius": 0.5}, "discretization": {"h": 0.1, "kernal": "quintic"}}, out=out)
    with pytest.raises(nlgeo.SceneError, match=r"<dict>: geometry.radius: a Python object is not a TOML value"):
        nlgeo.solve({"geometry": {"shape": "ball", "radius": object()}}, out=out)
    assert not out.exists()


def test_unwritable_output(tmp_path):
    scene = tmp_path / "ball.toml"
    scene.write_text('[geometry]\nshape = "ball"\nradius = 0.5\n\n[discretization]\nh = 0.1\n')
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    out = blocker / "out"
    assert_same_error(nlgeo.OutputError, lambda: nlgeo.solve(scene, out=out, progress=False), "solve", scene, "--out", out)
    assert blocker.read_text() == "not a directory"


def interrupt_after(seconds):
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


def stopped_by_the_job(info):
    """The job itself stopped (its message is a note on the KeyboardInterrupt), not Python after it
    returned: a deterministic check, where a wall-clock bound would flake on a loaded machine."""
    notes = getattr(info.value, "__notes__", []) + [str(info.value)]
    return any("interrupted by Ctrl-C (SIGINT) during" in n for n in notes)


def assert_python_handles_ctrl_c_again():
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(2)


def test_ctrl_c_stops_signed_distance():
    mesh = nlgeo.load_mesh(DATA / "spot.obj")
    points = np.random.default_rng(0).uniform(-1, 1, (600_000, 3))  # about 3 s uninterrupted
    nlgeo.signed_distance(mesh, points[:1])  # the search structures, built once per mesh
    timer, start = interrupt_after(0.3), time.monotonic()
    with pytest.raises(KeyboardInterrupt) as info:
        nlgeo.signed_distance(mesh, points)
    timer.join()
    assert stopped_by_the_job(info), info.value
    assert time.monotonic() - start < 60  # a hang guard only
    assert_python_handles_ctrl_c_again()


def test_ctrl_c_stops_sdf_grid():
    """Polled where the CLI polls: between stages and in the exact distances (OpenVDB's band, the
    first 2 s of this run, is not interruptible)."""
    mesh = nlgeo.load_mesh(DATA / "spot.obj")
    timer, start = interrupt_after(0.4), time.monotonic()
    with pytest.raises(KeyboardInterrupt) as info:
        nlgeo.sdf_grid(mesh, 0.005, self_intersections=False)  # about 6 s uninterrupted
    timer.join()
    assert stopped_by_the_job(info), info.value
    assert time.monotonic() - start < 60  # a hang guard only
    assert_python_handles_ctrl_c_again()


def test_ctrl_c_stops_solve_and_writes_nothing(tmp_path):
    scene = SOURCE / "data" / "scenes" / "spot_cooling.toml"
    out = tmp_path / "out"
    timer, start = interrupt_after(0.6), time.monotonic()
    with pytest.raises(KeyboardInterrupt) as info:
        nlgeo.solve(scene, set=["discretization.h=0.02"], out=out, progress=False)
    timer.join()
    assert stopped_by_the_job(info), info.value
    assert any("; no results were written" in n for n in info.value.__notes__)
    assert time.monotonic() - start < 60  # a hang guard only
    assert not out.exists()
    assert_python_handles_ctrl_c_again()
    # Nothing of the interruption is left: the next run is not interrupted.
    r = nlgeo.solve({"geometry": {"shape": "ball", "radius": 0.5}, "discretization": {"h": 0.1}}, progress=False)
    assert r.files == ["geometry.vti", "report.json"]
