"""nlgeo.load_mesh, nlgeo.Mesh(V, F) and Mesh.check() against `nlgeo check` on the same files."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import nlgeo

DATA = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2])) / "data" / "meshes"
CLI = os.environ.get("NLGEO_BINARY", "nlgeo")


def cli_check(path):
    run = subprocess.run([CLI, "check", str(path)], capture_output=True, text=True)
    return run.returncode, json.loads(run.stdout)["mesh"] if run.stdout else None, run.stderr


@pytest.mark.parametrize("name", ["sphereWithHole.stl", "l_bracket.obj", "bob_small.ply", "moebius.obj"])
def test_check_equals_cli(name):
    code, expected, _ = cli_check(DATA / name)
    mesh = nlgeo.load_mesh(DATA / name)
    report = mesh.check()
    assert report == expected
    assert (code == 0) == report["usable_for_signed_distance"]
    assert mesh.vertices.shape == (expected["vertices"], 3)
    assert mesh.triangles.shape == (expected["triangles"], 3)


def test_mesh_from_arrays_is_the_loaded_mesh():
    loaded = nlgeo.load_mesh(DATA / "sphereWithHole.stl")
    mesh = nlgeo.Mesh(loaded.vertices, loaded.triangles, region_names=loaded.region_names)
    assert np.array_equal(mesh.vertices, loaded.vertices)
    assert np.array_equal(mesh.triangles, loaded.triangles)
    assert mesh.check() == loaded.check()


def test_unwelded_soup_is_welded_like_a_file():
    loaded = nlgeo.load_mesh(DATA / "l_bracket.obj")
    soup = loaded.vertices[loaded.triangles].reshape(-1, 3)  # one vertex per corner, as STL stores them
    faces = np.arange(len(soup)).reshape(-1, 3)
    welded = nlgeo.Mesh(soup, faces)
    assert len(welded.vertices) == len(loaded.vertices)
    assert welded.check()["closed"] and not nlgeo.Mesh(soup, faces, weld=False).check()["closed"]


def test_arrays_are_read_only_views_of_the_mesh():
    mesh = nlgeo.load_mesh(DATA / "l_bracket.obj")
    v = mesh.vertices
    assert not v.flags.writeable and v.dtype == np.float64 and v.flags.c_contiguous
    assert np.shares_memory(v, mesh.vertices)  # a view of the C++ vertices, not a copy
    with pytest.raises(ValueError):
        v[0, 0] = 1.0
    del mesh
    assert np.isfinite(v).all()  # the view keeps the mesh alive
    assert nlgeo.load_mesh(DATA / "l_bracket.obj").regions.shape == (20,)


def test_regions_from_arrays():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    mesh = nlgeo.Mesh(v, f, regions=[0, 0, 1, 1], region_names=["a", "b"])
    assert mesh.check()["closed"] and mesh.check()["outward"]
    assert [r["name"] for r in mesh.check()["regions"]] == ["a", "b"]
    assert list(mesh.regions) == [0, 0, 1, 1]


def test_bad_arrays_raise():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    with pytest.raises(nlgeo.ParameterError, match=r"vertices must be an \(n, 3\) array"):
        nlgeo.Mesh(v[:, :2], [[0, 1, 2]])
    with pytest.raises(nlgeo.InputError, match="triangle 0 has vertex index 3, outside 0..2"):
        nlgeo.Mesh(v, [[0, 1, 3]])
    bad = v.copy()
    bad[1, 2] = np.nan
    with pytest.raises(nlgeo.InputError, match="vertex 1 has a non-finite coordinate"):
        nlgeo.Mesh(bad, [[0, 1, 2]])
    with pytest.raises(nlgeo.ParameterError, match="region index 1 has no name"):
        nlgeo.Mesh(v, [[0, 1, 2]], regions=[1])
    assert issubclass(nlgeo.InputError, nlgeo.Error) and issubclass(nlgeo.Error, RuntimeError)
