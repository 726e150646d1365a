"""nlgeo.signed_distance against brute force in NumPy: every point against every triangle (the
exact region test of Ericson, Real-Time Collision Detection 5.1.5) and, for the sign, the
generalised winding number summed over all triangles (van Oosterom & Strackee's solid angle)."""

import os
from pathlib import Path

import numpy as np
import pytest

import nlgeo

DATA = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2])) / "data" / "meshes"


def closest_on_triangles(p, a, b, c):
    """Closest points of every point p (n, 3) on every triangle (a, b, c) (m, 3): (n, m, 3)."""
    p = p[:, None, :]
    ab, ac, ap = b - a, c - a, p - a
    bp, cp = p - b, p - c
    dot = lambda u, v: np.einsum("...k,...k->...", u, v)  # noqa: E731
    d1, d2, d3, d4, d5, d6 = dot(ab, ap), dot(ac, ap), dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    vc, vb, va = d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4
    with np.errstate(divide="ignore", invalid="ignore"):
        on_ab = a + (d1 / (d1 - d3))[..., None] * ab
        on_ac = a + (d2 / (d2 - d6))[..., None] * ac
        on_bc = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[..., None] * (c - b)
        denom = 1.0 / (va + vb + vc)
        inside = a + (vb * denom)[..., None] * ab + (vc * denom)[..., None] * ac
    regions = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (d6 >= 0) & (d5 <= d6),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
    ]
    choices = [np.broadcast_to(a, inside.shape), np.broadcast_to(b, inside.shape), on_ab, np.broadcast_to(c, inside.shape), on_ac, on_bc]
    out = inside
    for region, choice in reversed(list(zip(regions, choices))):  # the first region that holds wins
        out = np.where(region[..., None], choice, out)
    return out


def winding_number(p, a, b, c):
    """Generalised winding number of the triangles at each point (sum of solid angles / 4 pi)."""
    x, y, z = a - p[:, None], b - p[:, None], c - p[:, None]
    lx, ly, lz = (np.linalg.norm(v, axis=-1) for v in (x, y, z))
    det = np.einsum("...k,...k->...", x, np.cross(y, z))
    dot = lambda u, v: np.einsum("...k,...k->...", u, v)  # noqa: E731
    den = lx * ly * lz + dot(x, y) * lz + dot(y, z) * lx + dot(z, x) * ly
    return (2.0 * np.arctan2(det, den)).sum(axis=1) / (4.0 * np.pi)


def brute_force(mesh, points, triangles=None):
    tri = mesh.vertices[mesh.triangles if triangles is None else triangles]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    q = closest_on_triangles(points, a, b, c)
    d = np.linalg.norm(points[:, None] - q, axis=-1)
    best = d.argmin(axis=1)
    return d.min(axis=1), q[np.arange(len(points)), best], d, winding_number(points, a, b, c)


def random_points(mesh, n, seed, margin=0.3):
    lo, hi = mesh.vertices.min(0), mesh.vertices.max(0)
    pad = margin * (hi - lo)
    return np.random.default_rng(seed).uniform(lo - pad, hi + pad, (n, 3))


@pytest.mark.parametrize("name", ["sphereWithHole.stl", "l_bracket.obj"])
def test_distance_closest_point_and_triangle_are_exact(name):
    mesh = nlgeo.load_mesh(DATA / name)
    p = random_points(mesh, 400, seed=1)
    # Points near the surface too, where the closest feature changes fastest.
    centroids = mesh.vertices[mesh.triangles].mean(axis=1)
    near = centroids[np.arange(100) % len(centroids)] + np.random.default_rng(2).normal(0, 1e-3, (100, 3))
    p = np.vstack([p, near])
    s, normals, closest, tri = nlgeo.signed_distance(mesh, p)
    dist, q, d_all, _ = brute_force(mesh, p)
    np.testing.assert_allclose(np.abs(s), dist, rtol=0, atol=1e-12)
    np.testing.assert_allclose(closest, q, rtol=0, atol=1e-12)
    # The triangle named is a closest one (ties between neighbours are both right).
    np.testing.assert_allclose(d_all[np.arange(len(p)), tri], dist, rtol=0, atol=1e-12)
    # n = (x - p) / |x - p| oriented by the sign, so x = p + s n.
    np.testing.assert_allclose(closest + s[:, None] * normals, p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-12)


def test_sign_on_an_open_mesh_is_the_winding_number():
    mesh = nlgeo.load_mesh(DATA / "sphereWithHole.stl")
    assert not mesh.check()["closed"]
    p = random_points(mesh, 1500, seed=3, margin=0.05)
    s, _, _, _ = nlgeo.signed_distance(mesh, p)
    w = brute_force(mesh, p)[3]
    clear = np.abs(w - 0.5) > 0.05  # away from the hole, where w is near 1/2 and the sign a judgement
    assert clear.sum() > 1200 and (w > 0.5).sum() > 100  # both sides are sampled
    assert np.array_equal(s[clear] < 0, w[clear] > 0.5)


def test_sign_ignores_misoriented_triangles():
    """Flip a third of the triangles of the open mesh: a pseudo-normal or per-triangle sign would
    flip whole regions; nlgeo orients the mesh first, so distances and signs are unchanged."""
    mesh = nlgeo.load_mesh(DATA / "sphereWithHole.stl")
    f = mesh.triangles.copy()
    flip = np.random.default_rng(4).random(len(f)) < 1 / 3
    f[flip] = f[flip][:, [0, 2, 1]]
    bad = nlgeo.Mesh(mesh.vertices, f)
    assert not bad.check()["consistently_oriented"]
    p = random_points(mesh, 2000, seed=5)
    s_good, _, c_good, t_good = nlgeo.signed_distance(mesh, p)
    s_bad, _, c_bad, t_bad = nlgeo.signed_distance(bad, p)
    np.testing.assert_array_equal(s_bad, s_good)
    np.testing.assert_array_equal(c_bad, c_good)
    # The naive winding number of the misoriented triangles would get many of them wrong.
    w_bad = brute_force(bad, p)[3]
    assert ((w_bad > 0.5) != (s_good < 0)).sum() > 50


def test_sign_of_a_closed_mesh_is_inside():
    mesh = nlgeo.load_mesh(DATA / "l_bracket.obj")
    p = random_points(mesh, 1000, seed=6)
    s, _, _, _ = nlgeo.signed_distance(mesh, p)
    w = brute_force(mesh, p)[3]
    np.testing.assert_allclose(w, np.round(w), atol=1e-9)  # closed: w is 0 or 1
    assert np.array_equal(s < 0, w > 0.5) and (w > 0.5).any()


def test_shapes_and_dtypes():
    mesh = nlgeo.load_mesh(DATA / "l_bracket.obj")
    p = random_points(mesh, 24, seed=7)
    s, n, c, t = nlgeo.signed_distance(mesh, p)
    assert s.shape == (24,) and n.shape == c.shape == (24, 3) and t.shape == (24,) and t.dtype == np.int32
    s4, n4, _, t4 = nlgeo.signed_distance(mesh, p.reshape(2, 3, 4, 3))  # any leading shape
    assert s4.shape == (2, 3, 4) and n4.shape == (2, 3, 4, 3)
    np.testing.assert_array_equal(s4.ravel(), s)
    np.testing.assert_array_equal(nlgeo.signed_distance(mesh, p[0])[0], s[0])  # a single point
    np.testing.assert_array_equal(nlgeo.signed_distance(mesh, np.asfortranarray(p))[0], s)  # converted
    np.testing.assert_array_equal(nlgeo.signed_distance(mesh, p[::2])[0], s[::2])  # strided
    np.testing.assert_array_equal(nlgeo.signed_distance(mesh, p.tolist(), threads=1)[0], s)
    assert nlgeo.signed_distance(mesh, np.zeros((0, 3)))[0].shape == (0,)
    with pytest.raises(nlgeo.ParameterError, match=r"shape \(\.\.\., 3\)"):
        nlgeo.signed_distance(mesh, np.zeros((5, 2)))
