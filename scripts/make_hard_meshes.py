#!/usr/bin/python3
"""Writes nlgeo's "hard" test meshes (degenerate, sliver, cracked, thin, holed, nearly touching,
open) as OBJ, and two ASCII STL cubes with unusual keyword case; largest extent about 2, centred
near the origin. Deterministic. Prints what each mesh got and the figures of check(), as written
and as read in single precision (nlgeo's loader). Needs Debian's python3 with numpy and python3-vtk9.
Usage: /usr/bin/python3 scripts/make_hard_meshes.py OUTDIR [--only NAME]"""
import argparse
import math
import os

import numpy as np

SPOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "meshes", "spot.obj")


def find(p, x):
    """Root of x in the union-find forest p (a list of parents)."""
    while p[x] != x:
        p[x] = p[p[x]]
        x = p[x]
    return x


def union(p, a, b):
    a, b = find(p, a), find(p, b)
    p[max(a, b)] = min(a, b)


def weld(V, F):
    """Merges bit-identical vertices (-0.0 counts as 0.0), as nlgeo's loader does."""
    V = np.ascontiguousarray(np.asarray(V, dtype=np.float64) + 0.0)
    keys = V.view(np.dtype((np.void, 24))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return V[first], inverse.ravel()[np.asarray(F)]


def analyse(V, F):
    """Topology of a welded mesh. Zero-area triangles (repeated corner or area not > 0) are no
    part of the surface. Returns figures plus per-triangle component labels and bad vertices."""
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    twice_area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    zero = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2]) | ~(twice_area > 0)
    good = np.flatnonzero(~zero)
    tiny = int(np.count_nonzero(~zero & (twice_area < 1e-6 * np.median(twice_area[good])))) if len(good) else 0
    E = F[good][:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # directed edges, 3 per good triangle
    owner, corner = np.repeat(good, 3), np.tile([0, 1, 2], len(good))
    key = np.minimum(E[:, 0], E[:, 1]) * len(V) + np.maximum(E[:, 0], E[:, 1])
    order = np.argsort(key, kind="stable")
    _, start, count = np.unique(key[order], return_index=True, return_counts=True)
    forward = E[:, 0] < E[:, 1]
    pairs = order[start[count == 2]], order[start[count == 2] + 1]
    conflicts = int(np.count_nonzero(forward[pairs[0]] == forward[pairs[1]]))
    tri_dsu, corner_dsu = list(range(len(F))), list(range(3 * len(F)))
    for i, j in zip(*pairs):  # manifold edge: join triangles, and the corners of each end
        ti, tj = owner[i], owner[j]
        union(tri_dsu, ti, tj)
        for v in E[i]:
            ki = corner[i] if F[ti, corner[i]] == v else (corner[i] + 1) % 3
            kj = corner[j] if F[tj, corner[j]] == v else (corner[j] + 1) % 3
            union(corner_dsu, 3 * ti + ki, 3 * tj + kj)
    for s, n in zip(start, count):  # non-manifold edges still join components
        for i in order[s + 1:s + n]:
            union(tri_dsu, owner[order[s]], owner[i])
    fans = {}
    for t in good:
        for k in range(3):
            fans.setdefault(int(F[t, k]), set()).add(find(corner_dsu, 3 * t + k))
    bad_vertices = sorted(v for v, roots in fans.items() if len(roots) > 1)
    boundary = E[order[start[count == 1]]]
    loop_dsu = list(range(len(V)))
    for u, w in boundary:
        union(loop_dsu, int(u), int(w))
    loops = len({find(loop_dsu, int(u)) for u in boundary[:, 0]})
    label = np.array([find(tri_dsu, int(t)) for t in range(len(F))])
    covered = np.isin(np.arange(len(V)), F[good])  # a zero-area triangle touching no surface is a component of its own
    lone = {int(label[t]) for t in np.flatnonzero(zero) if not covered[F[t]].any()}
    figures = dict(triangles=len(F), zero_area=int(zero.sum()), tiny=tiny, boundary_edges=int((count == 1).sum()),
                   boundary_loops=loops, non_manifold_edges=int((count > 2).sum()), non_manifold_vertices=len(bad_vertices),
                   orientation_conflicts=conflicts, components=len(set(label[good].tolist())) + len(lone),
                   signed_volume=float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0), extent=float((V.max(0) - V.min(0)).max()))
    return figures, label, bad_vertices


def check(mesh, single=False):
    """Figures of a mesh (V, F) after welding bit-identical vertices: zero_area as nlgeo counts it,
    tiny = other triangles of area below 1e-6 of the median, edges and components over the rest.
    single: first round the coordinates to float32, as nlgeo's loader (assimp, ai_real = float) does."""
    V, F = mesh
    return analyse(*weld(np.asarray(V, np.float32) if single else V, F))[0]


def write_obj(path, V, F, header):
    with open(path, "w") as f:
        for line in header.strip().splitlines():
            f.write("# " + line + "\n")
        for v in V:
            f.write("v %.17g %.17g %.17g\n" % tuple(v))
        for t in F:
            f.write("f %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1))


def compact(V, F):
    used, F = np.unique(np.asarray(F), return_inverse=True)
    return np.asarray(V)[used], F.reshape(-1, 3)


# ---- 1, 2: capsules --------------------------------------------------------------------------
R, L, SEG, NCAP, NCYL = 0.35, 1.3, 100, 12, 26  # 12 bands per cap, 26 on the cylinder: 50 bands


def capsule_grid():
    """Vertices of the UV grid, ring by ring from the bottom pole (z = -1) to the top pole: 51 rings
    of SEG vertices each; the pole rings are SEG bit-identical copies of the pole."""
    rings = [(R * math.sin(0.5 * math.pi * i / NCAP), -L / 2 - R * math.cos(0.5 * math.pi * i / NCAP)) for i in range(NCAP + 1)]
    rings[0], rings[NCAP] = (0.0, -1.0), (R, -L / 2)
    rings += [(R, -L / 2 + L * i / NCYL) for i in range(1, NCYL)]
    rings += [(r, -z) for r, z in reversed(rings[:NCAP + 1])]
    theta = 2 * math.pi * np.arange(SEG) / SEG
    V = np.array([(r * math.cos(t), r * math.sin(t), z) if r > 0 else (0.0, 0.0, z) for r, z in rings for t in theta])
    return V, len(rings) - 1


def quad(i, j):
    """Corners A, B, C, D of grid quad (band i, sector j), counter-clockwise seen from outside;
    its two triangles are (A, B, C) and (A, C, D), split along the diagonal AC."""
    n = lambda ii, jj: ii * SEG + jj % SEG
    return n(i, j), n(i, j + 1), n(i + 1, j + 1), n(i + 1, j)


def capsule_degenerate():
    V, bands = capsule_grid()
    F = [t for i in range(bands) for j in range(SEG) for A, B, C, D in [quad(i, j)] for t in ((A, B, C), (A, C, D))]
    print("  %d triangles; zero-area at the poles: %d + %d" % (len(F), SEG, SEG))
    return V, F, f"""capsule_degenerate: closed capsule, radius {R}, cylinder length {L} along z, hemispherical caps.
UV grid: {SEG} segments around, {bands} bands of quads, each quad split along a diagonal. The pole rings
are {SEG} bit-identical copies of the pole point (separate indices), so each pole band has {SEG}
zero-area triangles (two corners at the pole): {2 * SEG} in all. Written by scripts/make_hard_meshes.py."""


def capsule_slivers():
    V, bands = capsule_grid()
    V = V.astype(np.float32).astype(np.float64)  # grid exact in single precision: only the defects below are not
    rng = np.random.default_rng(7)
    cyl = [(i, j) for i in range(NCAP, NCAP + NCYL) for j in range(SEG)]
    used, needles, slivers, cracks = set(), {}, {}, []  # quad -> its extra vertex; crack vertices
    for k in rng.permutation(len(cyl)):  # quads and crack vertices sharing no vertex
        i, j = cyl[k]
        corners = set(quad(i, j))
        if np.abs(V[list(corners)]).min() < 1e-3:
            continue  # a coordinate near 0 would keep a 1e-14 offset even in float32: skip
        if len(needles) + len(slivers) < 120 and not corners & used:
            A, B, C, D = (V[q] for q in quad(i, j))
            if len(needles) < 100:  # on the diagonal AC at 1e-14 of its length from A
                needles[i, j] = A + 1e-14 * (C - A)
            else:  # 1e-9 |AC| off the midpoint of AC, toward D; ACM must keep its orientation in float32
                w = (D - A) - np.dot(D - A, C - A) / np.dot(C - A, C - A) * (C - A)
                M = 0.5 * (A + C) + 1e-9 * np.linalg.norm(C - A) * w / np.linalg.norm(w)
                if np.dot(np.cross(C - A, M.astype(np.float32) - A), np.cross(B - A, C - A)) <= 0:
                    continue
                slivers[i, j] = M
            used |= corners
        elif len(cracks) < 50 and i > NCAP:
            around = set().union(*(quad(ii, jj) for ii in (i - 1, i) for jj in (j - 1, j)))
            if not around & used:
                cracks.append(i * SEG + j)
                used |= around
    V, F = list(V), []
    for i in range(bands):
        for j in range(SEG):
            A, B, C, D = quad(i, j)
            if (i, j) in needles or (i, j) in slivers:  # needle: the fan ABM, MBC, MCD, AMD; sliver: ABC, ACM, MCD, AMD
                V.append(needles[i, j] if (i, j) in needles else slivers[i, j])
                M = len(V) - 1
                F += ([(A, B, M), (M, B, C)] if (i, j) in needles else [(A, B, C), (A, C, M)]) + [(M, C, D), (A, M, D)]
            elif i == 0:
                F.append((A, C, D))  # single pole vertex below: a fan
            elif i == bands - 1:
                F.append((A, B, C))
            else:
                F += [(A, B, C), (A, C, D)]
    for v in cracks:  # a copy of v, 1e-13 |v| outward, used by the 3 triangles of v's band above (no ring below)
        V.append(V[v] + 1e-13 * np.linalg.norm(V[v]) * np.array([V[v][0], V[v][1], 0.0]) / math.hypot(V[v][0], V[v][1]))
        F = [tuple(len(V) - 1 if u == v else u for u in t) if v in t and all(u // SEG != v // SEG - 1 for u in t) else t for t in F]
    top = bands * SEG  # one vertex per pole: its first copy
    F = [tuple(0 if u < SEG else top if top <= u < top + SEG else u for u in t) for t in F]
    V, F = compact(V, F)
    print("  needle quads %d (+%d needles, relative area ~1e-14), sliver quads %d (+%d slivers, ~3e-9), "
          "crack vertices %d (crack 1e-13 |v|, 4 boundary edges each)" % (len(needles), 2 * len(needles), len(slivers), len(slivers), len(cracks)))
    return V, F, f"""capsule_slivers: the capsule of capsule_degenerate (single pole vertices, grid rounded to float32
values so that only these defects are finer than single precision), with, at fixed seed 7:
- {len(needles)} cylinder quads ABCD split at a vertex M on the diagonal AC at 1e-14 of its length from
  A into the fan ABM, MBC, MCD, AMD: 2 needles (relative area ~1e-14) per quad, T-junction free;
- {len(slivers)} cylinder quads with M 1e-9 |AC| off the midpoint of AC (toward D), triangulated ABC,
  ACM, MCD, AMD: ACM is a sliver of relative area ~3e-9; closed and manifold;
- {len(cracks)} cylinder vertices copied as new indices, moved 1e-13 |v| outward; the 3 triangles of the
  band above use the copy: a crack of 1e-13 (4 boundary edges each, {4 * len(cracks)} in all).
Read in single precision, the needles collapse to {2 * len(needles)} zero-area triangles, the cracks close and the
slivers grow to ~1e-6 relative area (none collapses or turns over). Written by scripts/make_hard_meshes.py."""


# ---- 3: creature ------------------------------------------------------------------------------
def bezier(P, n=16):
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    P = np.asarray(P, dtype=float)
    return (1 - t) ** 3 * P[0] + 3 * (1 - t) ** 2 * t * P[1] + 3 * (1 - t) * t ** 2 * P[2] + t ** 3 * P[3]


def creature_tubes(legs=(0.05, 0.03), antennae=(0.02, 0.015)):
    """(points, radii) of the 6 legs and 2 antennae, each a tapered tube along a cubic Bezier curve."""
    tubes = []
    for s in (1.0, -1.0):
        for x, dx in ((-0.4, -0.15), (0.0, 0.0), (0.4, 0.15)):
            P = [(x, s * 0.25, 0.0), (x + 0.3 * dx, s * 0.62, 0.14), (x + 0.7 * dx, s * 0.86, 0.02), (x + dx, s * 0.93, -0.42)]
            tubes.append((bezier(P), np.linspace(legs[0], legs[1], 17)))
        P = [(0.6, s * 0.08, 0.12), (0.85, s * 0.12, 0.26), (1.0, s * 0.25, 0.3), (1.12, s * 0.38, 0.2)]
        tubes.append((bezier(P), np.linspace(antennae[0], antennae[1], 17)))
    return tubes


def creature_claws():
    """The creature with legs tapering to claws (radius 0.035 -> 0.012) and thin antennae, decimated
    to 8000 triangles, so that its limbs are faceted: crease edges along them."""
    return creature_thin(creature_tubes((0.035, 0.012), (0.014, 0.012)), 8000, "creature_claws")


def creature_thin(tubes=None, triangles=12000, name="creature_thin"):
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    axes, blend, h, cap = np.array([0.8, 0.45, 0.35]), 0.05, 0.006, 0.1
    tubes = tubes or creature_tubes()
    pts = np.vstack([p for p, _ in tubes] + [axes, -axes])
    lo, hi = pts.min(0) - 0.1, pts.max(0) + 0.1
    n = np.ceil((hi - lo) / h).astype(int) + 1
    x, y, z = (lo[k] + h * np.arange(n[k], dtype=np.float32) for k in range(3))
    X, Y, Z = x[None, None, :], y[None, :, None], z[:, None, None]  # field[k, j, i]: x fastest, as vtkImageData
    k0 = np.sqrt((X / axes[0]) ** 2 + (Y / axes[1]) ** 2 + (Z / axes[2]) ** 2)
    k1 = np.sqrt((X / axes[0] ** 2) ** 2 + (Y / axes[1] ** 2) ** 2 + (Z / axes[2] ** 2) ** 2)
    body = (k0 * (k0 - 1.0) / np.maximum(k1, 1e-9)).astype(np.float32)  # ellipsoid (approximate SDF)
    tube = np.full(body.shape, cap, np.float32)  # tube distance, capped at `cap` away from the tubes
    for P, r in tubes:
        for a, b, ra, rb in zip(P[:-1], P[1:], r[:-1], r[1:]):
            i0 = np.maximum(np.floor((np.minimum(a, b) - ra - cap - lo) / h).astype(int), 0)
            i1 = np.minimum(np.ceil((np.maximum(a, b) + ra + cap - lo) / h).astype(int) + 1, n)
            px, py, pz = x[i0[0]:i1[0]] - a[0], y[i0[1]:i1[1]] - a[1], z[i0[2]:i1[2]] - a[2]
            ba = b - a
            t = np.clip((px[None, None, :] * ba[0] + py[None, :, None] * ba[1] + pz[:, None, None] * ba[2]) / ba.dot(ba), 0, 1)
            d = np.sqrt((px[None, None, :] - t * ba[0]) ** 2 + (py[None, :, None] - t * ba[1]) ** 2 + (pz[:, None, None] - t * ba[2]) ** 2)
            sub = tube[i0[2]:i1[2], i0[1]:i1[1], i0[0]:i1[0]]
            np.minimum(sub, d - (ra + t * (rb - ra)), out=sub)
    mix = np.clip(0.5 + 0.5 * (tube - body) / blend, 0, 1)  # polynomial smooth minimum
    field = tube * (1 - mix) + body * mix - blend * mix * (1 - mix)
    image, surface, clean, decimate = vtk.vtkImageData(), vtk.vtkFlyingEdges3D(), vtk.vtkCleanPolyData(), vtk.vtkQuadricDecimation()
    image.SetDimensions(*n.tolist()), image.SetOrigin(*lo.tolist()), image.SetSpacing(h, h, h)
    image.GetPointData().SetScalars(numpy_to_vtk(np.ascontiguousarray(field, np.float32).ravel(), deep=1))
    surface.SetInputData(image)
    surface.SetValue(0, 0.0), surface.ComputeNormalsOff(), surface.ComputeGradientsOff()
    clean.SetInputConnection(surface.GetOutputPort())
    clean.Update()
    full = clean.GetOutput().GetNumberOfPolys()
    decimate.SetInputConnection(clean.GetOutputPort())
    decimate.SetTargetReduction(1.0 - triangles / full)  # quadric error keeps the thin, curved tubes fine
    decimate.Update()
    out = decimate.GetOutput()
    V = vtk_to_numpy(out.GetPoints().GetData()).astype(np.float64)
    F = vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    V, F = compact(V, F)
    f = check((V, F))  # the decimated surface must still be one closed, manifold, consistently wound part
    assert f["boundary_edges"] == f["non_manifold_edges"] == f["non_manifold_vertices"] == f["orientation_conflicts"] == 0, f
    assert f["components"] == 1 and f["zero_area"] == 0, f
    F = F if f["signed_volume"] > 0 else F[:, ::-1]
    centre, scale = 0.5 * (V.min(0) + V.max(0)), 2.0 / (V.max(0) - V.min(0)).max()
    V = (V - centre) * scale
    sections = [tube_sections(V, F, (P - centre) * scale, r[8] * scale) for P, r in tubes]
    print("  grid %s, cell %g (thinnest tube diameter %.1f cells); isosurface %d triangles, decimated to %d"
          % ("x".join(map(str, n)), h, 2 * 0.015 / h, full, len(F)))
    print("  sides around each tube at its coarsest cross-section (legs x6, antennae x2): %s" % sections)
    return V, F, f"""{name}: organic closed genus-0 surface: an ellipsoidal body (semi-axes 0.8, 0.45, 0.35) with
6 curved tapered legs (radius 0.05 -> 0.03, length ~0.75) and 2 antennae (radius 0.02 -> 0.015),
tubes along cubic Bezier curves, smooth-min blended into the body (blend radius {blend}).
Made by sampling the implicit function on a {'x'.join(map(str, n))} grid (cell {h}), vtkFlyingEdges3D
0-isosurface ({full} triangles), vtkCleanPolyData, vtkQuadricDecimation to
{len(F)} triangles, oriented outward, then centred and scaled by {scale:.6f} to largest extent 2.
Sides around each tube at its coarsest cross-section: {sections}. Written by scripts/make_hard_meshes.py."""


def tube_sections(V, F, P, r):
    """Coarsest cross-section of a tube: cut the mesh with the planes normal to its axis at curve
    points 4..12 of 16; for each, 2 pi / (widest angle between section corners seen from the axis)
    is the number of sides of a regular polygon as coarse as the section at its coarsest."""
    sides = []
    for k in range(4, 13):
        p, tangent = P[k], (P[k + 1] - P[k - 1]) / np.linalg.norm(P[k + 1] - P[k - 1])
        s = (V - p) @ tangent
        cuts = []
        for t in F[(s[F].min(1) < 0) & (s[F].max(1) > 0)]:
            cut = [V[u] + s[u] / (s[u] - s[w]) * (V[w] - V[u]) for u, w in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])) if (s[u] < 0) != (s[w] < 0)]
            if np.linalg.norm(np.mean(cut, axis=0) - p) < 2.5 * r:
                cuts += cut
        e1 = np.cross(tangent, [0.0, 0.0, 1.0] if abs(tangent[2]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        angle = np.sort(np.arctan2((np.array(cuts) - p) @ np.cross(tangent, e1), (np.array(cuts) - p) @ e1))
        sides.append(int(2 * math.pi / np.diff(np.append(angle, angle[0] + 2 * math.pi)).max()))
    return min(sides)


# ---- 4: spot with holes -----------------------------------------------------------------------
def spot_holes():
    lines = [w for w in (line.split() for line in open(SPOT)) if w and w[0] in ("v", "f")]  # f entries may be v/vt
    V = [[float(c) for c in w[1:4]] for w in lines if w[0] == "v"]
    V, F = weld(V, [[int(c.split("/")[0]) - 1 for c in w[1:]] for w in lines if w[0] == "f"])
    V = (V - 0.5 * (V.min(0) + V.max(0))) * (2.0 / (V.max(0) - V.min(0)).max())
    centroid = V[F].mean(1)
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    edges, neighbours = {}, [[] for _ in F]
    for t, tri in enumerate(F.tolist()):
        for k in range(3):
            edges.setdefault(frozenset((tri[k], tri[(k + 1) % 3])), []).append(t)
    for ts in edges.values():
        for t in ts:
            neighbours[t] += [u for u in ts if u != t]
    seeds, dist = [0], np.linalg.norm(centroid - centroid[0], axis=1)  # farthest-point sampling from triangle 0
    while len(seeds) < 12:
        seeds.append(int(np.argmax(dist)))
        dist = np.minimum(dist, np.linalg.norm(centroid - centroid[seeds[-1]], axis=1))
    kept, hole_of, report = np.ones(len(F), bool), np.full(len(F), -1), []
    for k, (seed, r) in enumerate(zip(seeds, np.linspace(0.02, 0.12, 12))):
        while True:
            removed, stack = {seed}, [seed]  # flood fill: edge-connected triangles with centroid within r
            while stack:
                for u in neighbours[stack.pop()]:
                    if u not in removed and kept[u] and np.linalg.norm(centroid[u] - centroid[seed]) < r:
                        removed.add(u)
                        stack.append(u)
            trial = kept.copy()
            trial[list(removed)] = False
            for _ in range(20):  # make the hole a disc: drop cut-off pieces, then triangles at pinched vertices
                figures, label, pinched = analyse(V, F[trial])
                live = np.flatnonzero(trial)
                main = np.bincount(label).argmax()
                extra = set(live[label != main].tolist())
                extra |= {int(t) for t in live if set(F[t].tolist()) & set(pinched)}
                if not extra:
                    break
                trial[list(extra)] = False
            lost = np.flatnonzero(kept & ~trial)
            near = np.isin(hole_of, range(k)) & np.isin(F, F[lost]).any(1)  # touches an earlier hole?
            if figures["boundary_loops"] == k + 1 and not pinched and not near.any():
                break
            r *= 0.9
        kept, hole_of[lost] = trial, k
        report.append((k, round(float(r), 4), len(lost), float(area[lost].sum())))
    for k, r, n, a in report:
        loop = analyse(V, F[hole_of != k])[0]["boundary_edges"]  # the mesh with only hole k
        print("  hole %2d: radius %.4f, %3d triangles removed, %3d boundary edges, area %.6f" % (k, r, n, loop, a))
    lines = "\n".join("hole %d: radius %.4f, %d triangles, area %.6f" % h for h in report)
    return (*compact(V, F[kept]), f"""spot_holes: Keenan Crane's spot (data/meshes/spot.obj), centred and scaled to largest extent 2, with
12 holes. Seeds: farthest-point sampling of triangle centroids from triangle 0; hole k removes the
edge-connected triangles around seed k whose centroid is within r_k (0.02..0.12, shrunk by 0.9 until
the hole is one simple loop apart from the others) of the seed's centroid; unused vertices dropped.
{lines}
Written by scripts/make_hard_meshes.py.""")


# ---- 5, 6, 7: boxes, triangle pairs, STL ------------------------------------------------------
def box_surface(lo, hi, n):
    """Closed surface of an axis-aligned box, each face an n[b] x n[c] grid of squares, 2 triangles
    per square, counter-clockwise seen from outside; vertices shared along the box's edges."""
    grid = [np.linspace(lo[a], hi[a], n[a] + 1) for a in range(3)]
    index, V, F = {}, [], []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3  # e_b x e_c = e_a
        for side in (0, n[a]):
            for u in range(n[b]):
                for v in range(n[c]):
                    q = []
                    for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        ijk = tuple(side if m == a else u + du if m == b else v + dv for m in range(3))
                        if ijk not in index:
                            index[ijk] = len(V)
                            V.append([grid[m][ijk[m]] for m in range(3)])
                        q.append(index[ijk])
                    q = q[::-1] if side == 0 else q
                    F += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    return np.array(V), np.array(F)


def two_blocks_gap():
    VA, FA = box_surface([-0.91, -0.4, -0.4], [-0.01, 0.4, 0.4], [9, 8, 8])
    VB, FB = box_surface([0.01, -0.4, -0.4], [0.91, 0.4, 0.4], [9, 8, 8])
    return np.vstack([VA, VB]), np.vstack([FA, FB + len(VA)]), """two_blocks_gap: two separate closed boxes 0.9 x 0.8 x 0.8, A = [-0.91, -0.01] and B = [0.01, 0.91] in x,
y and z in [-0.4, 0.4]: a gap of 0.02 in x. Each face a grid of 0.1 squares, 2 triangles each,
outward orientation, no shared vertices. Written by scripts/make_hard_meshes.py."""


TRIANGLE = np.array([[-0.5, -math.sqrt(3) / 6, 0.0], [0.5, -math.sqrt(3) / 6, 0.0], [0.0, math.sqrt(3) / 3, 0.0]])


def triangle_pair(facing):
    V = np.vstack([TRIANGLE + [0, 0, -0.1], TRIANGLE + [0, 0, 0.1]])
    lower, upper = (0, 1, 2), (5, 4, 3)  # normals +z and -z
    F = [lower, upper] if facing else [lower[::-1], upper[::-1]]
    how = "towards each other" if facing else "away from each other"
    winding = 0.0  # generalised winding number midway between them (van Oosterom-Strackee solid angles)
    for t in F:
        a, b, c = V[list(t)]
        la, lb, lc = np.linalg.norm([a, b, c], axis=1)
        winding += math.atan2(a @ np.cross(b, c), la * lb * lc + (a @ b) * lc + (a @ c) * lb + (b @ c) * la) / (2 * math.pi)
    print("  generalised winding number midway between the triangles: %.3f" % winding)
    return V, F, f"""{'two_triangles_facing' if facing else 'triangle_pair_apart'}: two disjoint parallel equilateral triangles (side 1) at z = -0.1 and z = 0.1
(0.2 apart), wound so that their normals point {how}: two open pieces, no closed surface.
Their generalised winding number midway between them is {winding:.3f}. Written by scripts/make_hard_meshes.py."""


def write_stl(path, upper):
    V, F = box_surface([-1.0] * 3, [1.0] * 3, [1, 1, 1])
    words = (["SOLID CUBE", "FACET NORMAL", "OUTER LOOP", "VERTEX", "ENDLOOP", "ENDFACET", "ENDSOLID CUBE"] if upper else
             ["Solid cube", "Facet Normal", "outer Loop", "Vertex", "EndLoop", "endFacet", "EndSolid cube"])
    with open(path, "w") as f:
        f.write(words[0] + "\n")
        for t in F:
            n = np.cross(V[t[1]] - V[t[0]], V[t[2]] - V[t[0]])
            f.write("  %s %.17g %.17g %.17g\n    %s\n" % ((words[1],) + tuple(n / np.linalg.norm(n) + 0.0) + (words[2],)))
            for v in t:
                f.write("      %s %.17g %.17g %.17g\n" % ((words[3],) + tuple(V[v])))
            f.write("    %s\n  %s\n" % (words[4], words[5]))
        f.write(words[6] + "\n")


def read_stl(path):
    points = [[float(c) for c in line.split()[1:4]] for line in open(path) if line.split()[0].lower() == "vertex"]
    return np.array(points), np.arange(len(points)).reshape(-1, 3)


MESHES = {"capsule_degenerate.obj": capsule_degenerate, "capsule_slivers.obj": capsule_slivers,
          "creature_thin.obj": creature_thin, "creature_claws.obj": creature_claws, "spot_holes.obj": spot_holes, "two_blocks_gap.obj": two_blocks_gap,
          "two_triangles_facing.obj": lambda: triangle_pair(True), "triangle_pair_apart.obj": lambda: triangle_pair(False),
          "ascii_upper.stl": True, "ascii_mixed.stl": False}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("outdir")
    parser.add_argument("--only", help="one mesh, by file name with or without extension: " + ", ".join(MESHES))
    args = parser.parse_args()
    names = [m for m in MESHES if args.only in (None, m, os.path.splitext(m)[0])]
    if not names:
        parser.error("no mesh named %r" % args.only)
    os.makedirs(args.outdir, exist_ok=True)
    for name in names:
        path = os.path.join(args.outdir, name)
        print(name)
        if name.endswith(".stl"):
            write_stl(path, MESHES[name])
            mesh = read_stl(path)  # checked as read back
        else:
            V, F, header = MESHES[name]()
            write_obj(path, V, F, header)
            mesh = (V, F)
        for label, single in (("check", False), ("as float32", True)):
            print("  %s: " % label + " ".join("%s=%s" % (k, ("%.6g" % v) if isinstance(v, float) else v) for k, v in check(mesh, single).items()))


if __name__ == "__main__":
    main()
