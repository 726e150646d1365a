#!/usr/bin/python3
"""Exact signed distance of random points to an open mesh, and a slice of the field as a picture.

    PYTHONPATH=build/apps/python /usr/bin/python3 examples/distance_slice.py slice.png

The mesh, data/meshes/sphereWithHole.stl, is a coarse sphere with a hole: open, so "inside" is
not defined by the triangles alone. nlgeo's sign is the generalised winding number (inside where
it exceeds 1/2), which stays right away from the hole, and the magnitude is the exact distance to
the triangles. The picture is the plane y = 1.5 through the centre and the hole (at the bottom,
z = 0): the signed distance, its zero contour and the random points near the plane, coloured by
their sign. The zero contour is the surface, plus the winding number's closure across the hole.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import nlgeo  # noqa: E402

MESH = Path(__file__).resolve().parent.parent / "data" / "meshes" / "sphereWithHole.stl"


def main(out):
    mesh = nlgeo.load_mesh(MESH)
    report = mesh.check()
    print(f"{MESH.name}: {report['triangles']} triangles, closed: {report['closed']}, boundary edges: {report['boundary_edges']}")

    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    pad = 0.2 * (hi - lo)
    points = np.random.default_rng(0).uniform(lo - pad, hi + pad, (20000, 3))
    s, normals, closest, triangle = nlgeo.signed_distance(mesh, points)
    print(f"{len(points)} random points: {np.count_nonzero(s < 0)} inside, distance from {s.min():.4f} to {s.max():.4f}")
    # What the arrays mean: x = p + s n, with p on triangle `triangle`.
    assert np.allclose(closest + s[:, None] * normals, points)

    y = 0.5 * (lo[1] + hi[1])
    x, z = np.meshgrid(np.linspace(lo[0] - pad[0], hi[0] + pad[0], 240), np.linspace(lo[2] - pad[2], hi[2] + pad[2], 240))
    grid = np.stack([x, np.full_like(x, y), z], axis=-1)  # (240, 240, 3): any leading shape works
    d = nlgeo.signed_distance(mesh, grid)[0]

    fig, ax = plt.subplots(figsize=(6, 5))
    limit = np.abs(d).max()
    image = ax.contourf(x, z, d, levels=np.linspace(-limit, limit, 41), cmap="RdBu_r")
    ax.contour(x, z, d, levels=[0.0], colors="k", linewidths=1.5)
    near = np.abs(points[:, 1] - y) < 0.02 * (hi[1] - lo[1])
    ax.scatter(points[near, 0], points[near, 2], c=s[near] < 0, cmap="coolwarm", s=6, edgecolors="none")
    fig.colorbar(image, ax=ax, label="signed distance (negative inside)")
    ax.set(title=f"{MESH.name} (open), slice y = {y:g}", xlabel="x", ylabel="z", aspect="equal")
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: distance_slice.py OUT.png")
    main(sys.argv[1])
