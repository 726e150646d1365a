"""nlgeo.solve against `nlgeo solve` on the same small scene (the manufactured torus with a coarse
h): the same report (errors, fluxes, balance, iterations) and the same solution values as
solution.vti, from a file, a TOML string and a dict."""

import json
import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

import nlgeo

SOURCE = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CLI = os.environ.get("NLGEO_BINARY", "nlgeo")
SAME = ["errors", "flux", "balance", "solver", "points", "layer_sum", "neumann_c", "mass", "warnings"]


def coarse_torus(tmp_path, h="0.07"):
    text = (SOURCE / "data" / "scenes" / "manufactured_torus.toml").read_text()
    text = text.replace('"../meshes/torus.obj"', json.dumps(str(SOURCE / "data" / "meshes" / "torus.obj")))
    assert "h = 0.04\n" in text
    scene = tmp_path / "torus.toml"
    scene.write_text(text.replace("h = 0.04\n", f"h = {h}\n"))
    return scene


def read_vti(path, name):
    from vtk import vtkXMLImageDataReader
    from vtk.util.numpy_support import vtk_to_numpy

    reader = vtkXMLImageDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    image = reader.GetOutput()
    return image.GetDimensions(), image.GetOrigin(), vtk_to_numpy(image.GetPointData().GetArray(name))


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    scene = coarse_torus(tmp)
    subprocess.run([CLI, "solve", str(scene), "--out", str(tmp / "out"), "--quiet"], check=True)
    return scene, json.loads((tmp / "out" / "report.json").read_text()), read_vti(tmp / "out" / "solution.vti", "solution")


def assert_same_run(r, report, vti):
    for key in SAME:
        assert r.report[key] == report[key], key
    assert r.report["outputs"]["grid"] == report["outputs"]["grid"]
    dims, origin, values = vti
    assert r.dims == dims and r.grid_solution.shape == dims
    np.testing.assert_allclose(r.origin, origin, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.grid_solution.ravel(order="F"), values)  # NaN off the points, as in the file
    assert np.array_equal(r.grid_solution.ravel(order="F")[r.nodes], r.solution)
    assert r.solution.shape == (report["points"] if "points" in report else len(r.nodes),) and r.points.shape == (len(r.solution), 3)
    ijk = np.stack(np.unravel_index(r.nodes, r.dims, order="F"), axis=1)
    np.testing.assert_allclose(r.points, np.array(r.origin) + r.spacing * ijk, rtol=0, atol=1e-12)


def test_scene_file_equals_cli(cli_run, tmp_path):
    scene, report, vti = cli_run
    r = nlgeo.solve(scene, out=tmp_path / "py", progress=False)
    assert_same_run(r, report, vti)
    assert r.report["parameters"] == report["parameters"]
    assert r.out == tmp_path / "py" and r.files == ["solution.vti", "report.json"]
    assert json.loads((tmp_path / "py" / "report.json").read_text())["errors"] == report["errors"]
    assert type(r.solution.base).__name__ == "PyCapsule" and type(r.grid_solution.base).__name__ == "PyCapsule"


def test_toml_string_and_dict_equal_cli(cli_run, tmp_path):
    scene, report, vti = cli_run
    text = scene.read_text()
    before = set(Path.cwd().iterdir())
    r_text = nlgeo.solve(text, progress=False)
    assert r_text.out is None and set(Path.cwd().iterdir()) == before  # a temporary directory, removed
    assert_same_run(r_text, report, vti)
    r_dict = nlgeo.solve(tomllib.loads(text), progress=False)
    assert_same_run(r_dict, report, vti)
    for key in ["discretization", "geometry", "problem", "time"]:
        assert r_dict.report["parameters"][key] == report["parameters"][key] == r_text.report["parameters"][key]
    assert r_dict.report["scene"] == "<dict>" and r_text.report["scene"] == "<string>"


def test_overrides_as_set(cli_run, tmp_path):
    """The scene at the file's h = 0.04, brought to the CLI run's h by --set."""
    _, report, vti = cli_run
    fine = coarse_torus(tmp_path, h="0.04")
    r = nlgeo.solve(str(fine), set=["discretization.h=0.07"], progress=False)
    assert_same_run(r, report, vti)
    assert r.report["parameters"]["discretization"] == report["parameters"]["discretization"]


def test_geometry_only_scene_has_no_solution(tmp_path):
    scene = {"geometry": {"shape": "ball", "radius": 0.5}, "discretization": {"h": 0.1}, "output": {"fields": ["sdf"]}}
    r = nlgeo.solve(scene, out=tmp_path / "g", progress=False)
    assert r.solution is None and r.files == ["geometry.vti", "report.json"]
    assert (tmp_path / "g" / "geometry.vti").exists()
