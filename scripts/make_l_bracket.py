#!/usr/bin/env python3
"""Writes data/meshes/l_bracket.obj: a closed L-shaped bracket, the project's own CAD-like test
part with convex and concave (270°) edges, turned off the grid axes so that no face lines up with
a grid. The L profile (1.0 x 0.8, a 0.5 x 0.4 notch) is extruded 0.6 along z, then turned 20°
about z and 15° about x, about the origin. 20 triangles; exact coordinates (17 digits).
Usage: python3 scripts/make_l_bracket.py [OUT]"""
import math
import sys

profile = [(-0.5, -0.4), (0.5, -0.4), (0.5, 0.0), (0.0, 0.0), (0.0, 0.4), (-0.5, 0.4)]
cap = [(0, 1, 2), (0, 2, 3), (0, 3, 5), (3, 4, 5)]  # counter-clockwise seen from +z
z0, z1 = -0.3, 0.3


def turn(p, axis, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    x, y, z = p
    if axis == "z":
        return (c * x - s * y, s * x + c * y, z)
    return (x, c * y - s * z, s * y + c * z)


vertices = [(x, y, z0) for x, y in profile] + [(x, y, z1) for x, y in profile]
vertices = [turn(turn(v, "z", 20.0), "x", 15.0) for v in vertices]
n = len(profile)
faces = [(a, c, b) for a, b, c in cap]  # bottom, facing −z
faces += [(a + n, b + n, c + n) for a, b, c in cap]  # top, facing +z
for i in range(n):
    j = (i + 1) % n
    faces += [(i, j, j + n), (i, j + n, i + n)]  # sides, facing out of the counter-clockwise profile

out = sys.argv[1] if len(sys.argv) > 1 else "data/meshes/l_bracket.obj"
with open(out, "w") as f:
    f.write("# L-shaped bracket written by scripts/make_l_bracket.py (nlgeo's own test part)\n")
    for v in vertices:
        f.write("v %.17g %.17g %.17g\n" % v)
    for a, b, c in faces:
        f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
