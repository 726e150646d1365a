"""nlgeo.sdf_grid against `nlgeo sdf` on the same mesh and voxel: the same band nodes, the same
values (bit for bit where the CLI stores doubles) and the same report; fields handed over
without a copy; the band's distances equal to signed_distance at its nodes."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import nlgeo

DATA = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2])) / "data" / "meshes"
CLI = os.environ.get("NLGEO_BINARY", "nlgeo")
FIELDS = ["sdf", "normal", "closest", "layer", "phase", "region", "curvature"]


def read_vtp(path):
    from vtk import vtkXMLPolyDataReader
    from vtk.util.numpy_support import vtk_to_numpy

    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    data = reader.GetOutput()
    pd = data.GetPointData()
    arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
    return vtk_to_numpy(data.GetPoints().GetData()), arrays


@pytest.mark.parametrize("name,voxel,extra", [("sphereWithHole.stl", 0.08, []), ("bob_small.ply", 0.05, ["--epsilon", "0.12"])])
def test_sdf_grid_equals_cli(tmp_path, name, voxel, extra):
    out, report = tmp_path / "band.vtp", tmp_path / "report.json"
    cmd = [CLI, "sdf", str(DATA / name), "--voxel", str(voxel), "--fields", ",".join(FIELDS), "--out", str(out), "--report", str(report)]
    subprocess.run(cmd + extra + ["--quiet"], check=True)
    points, arrays = read_vtp(out)
    expected = json.loads(report.read_text())

    options = {"epsilon": 0.12} if extra else {}
    r = nlgeo.sdf_grid(nlgeo.load_mesh(DATA / name), voxel, fields=FIELDS, **options)
    np.testing.assert_array_equal(r.points, points)
    assert set(r.fields) == set(arrays)
    for f, values in r.fields.items():
        if arrays[f].dtype == np.float32:  # single-precision fields in the file: compare as stored
            np.testing.assert_array_equal(values.astype(np.float32), arrays[f])
        else:
            np.testing.assert_array_equal(values, arrays[f])
    for key in ["grid", "area_identity", "field_quality", "mesh", "parameters", "preparation", "repairs", "warnings", "file"]:
        assert r.report[key] == expected[key], key
    grid = expected["grid"]
    assert r.dims == tuple(grid["dims"]) and r.spacing == grid["spacing"] and r.origin == tuple(grid["origin"])
    ijk = np.stack(np.unravel_index(r.nodes, r.dims, order="F"), axis=1)
    np.testing.assert_allclose(r.points, np.array(r.origin) + r.spacing * ijk, rtol=0, atol=1e-12)
    assert r.warnings == expected["warnings"]


def test_fields_are_not_copied_and_match_signed_distance():
    mesh = nlgeo.load_mesh(DATA / "sphereWithHole.stl")
    r = nlgeo.sdf_grid(mesh, 0.1, fields=["sdf", "closest"])
    sdf = r.fields["sdf"]
    assert type(sdf.base).__name__ == "PyCapsule"  # NumPy owns the C++ buffer
    assert sdf.flags.c_contiguous and sdf.dtype == np.float64 and r.fields["closest_point"].shape == (len(r.points), 3)
    s, _, closest, _ = nlgeo.signed_distance(mesh, r.points)
    np.testing.assert_allclose(sdf, s, rtol=0, atol=1e-12)  # exact backend, winding sign: the same field
    np.testing.assert_allclose(r.fields["closest_point"], closest, rtol=0, atol=1e-12)
    assert r.report["parameters"]["backend"] == "exact"


def test_default_fields_and_options():
    mesh = nlgeo.load_mesh(DATA / "l_bracket.obj")
    r = nlgeo.sdf_grid(mesh, 0.1, band=0.5, threads=1)
    assert sorted(r.fields) == ["layer", "normal", "phase", "region", "sdf"]
    assert r.report["parameters"]["band_half_width"] == 0.5 and np.abs(r.fields["sdf"]).max() < 0.5 + 0.1 * 1.01
    with pytest.raises(nlgeo.ParameterError, match="backend: 'fast' is not one of exact, vdb"):
        nlgeo.sdf_grid(mesh, 0.1, backend="fast")
    with pytest.raises(nlgeo.ParameterError, match="unknown option 'voxels'"):
        nlgeo.sdf_grid(mesh, 0.1, voxels=3)
