#!/usr/bin/env python3
"""Regenerates the bad-input corpus of this directory (the files tests/e2e_bad_input.cpp runs
through manifest.toml). The files are committed; this script only documents how the binary and
encoded ones were made and makes them reproducible: python3 tests/data/bad/make_corpus.py
Scenes (*.toml) and manifest.toml are written by hand and are not touched here."""
import os
import random
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(name, data):
    if isinstance(data, str):
        data = data.encode("ascii")
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)


# A unit cube centred at the origin, outward triangles (a valid mesh, used by the scenes and by
# the command-line cases that need a mesh that loads).
CUBE_V = [(x, y, z) for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]
CUBE_F = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
          (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]


def obj(vertices, faces, extra=""):
    s = "".join("v %g %g %g\n" % v for v in vertices)
    s += "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces)
    return s + extra


def binary_stl(header, vertices, faces, count=None):
    h = header.encode("ascii").ljust(80, b" ")
    body = b""
    for f in faces:
        body += struct.pack("<3f", 0, 0, 0)
        for i in f:
            body += struct.pack("<3f", *vertices[i])
        body += b"\0\0"
    return h + struct.pack("<I", len(faces) if count is None else count) + body


def ascii_stl(coords):
    """coords: list of three vertex strings for one facet."""
    return ("solid s\n facet normal 0 0 1\n  outer loop\n" + "".join("   vertex %s\n" % c for c in coords) +
            "  endloop\n endfacet\nendsolid s\n")


TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def off_with(bad):
    return "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 %s\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" % bad


def obj_with(bad):
    return "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 %s\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n" % bad


def ply_with(bad):
    return ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n1 0 0\n0 1 0\n0 0 %s\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" % bad)


def stl_with(bad):
    return ("solid s\n" +
            "".join(" facet normal 0 0 0\n  outer loop\n" + "".join("   vertex %s\n" % v for v in f) +
                    "  endloop\n endfacet\n"
                    for f in [("0 0 0", "0 1 0", "1 0 0"), ("0 0 0", "1 0 0", "0 0 %s" % bad),
                              ("0 0 0", "0 0 %s" % bad, "0 1 0"), ("1 0 0", "0 1 0", "0 0 %s" % bad)]) +
            "endsolid s\n")


def main():
    write("ok_cube.obj", "# a valid unit cube (for the scene and command-line cases)\n" + obj(CUBE_V, CUBE_F))

    cube_stl = binary_stl("solid cube (a binary STL whose header starts with solid)", CUBE_V, CUBE_F)
    write("stl_truncated.stl", cube_stl[:400])
    write("stl_claims_13.stl", binary_stl("binary cube", CUBE_V, CUBE_F, count=13))
    write("stl_claims_1e9.stl", binary_stl("binary cube", CUBE_V, CUBE_F, count=1000000000))

    write("off_lying_header.off", "OFF\n1000000000 1000000000 0\n\n\n")  # 30 bytes
    write("ply_ascii_lying_header.ply",
          "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
              b"property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    write("ply_binary_lying_header.ply",
          header + struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2))
    write("obj_face_index_beyond.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 1000000\n")

    for tag, bad in (("nan", "nan"), ("inf", "inf"), ("1e308", "1e308")):
        write("obj_%s.obj" % tag, obj_with(bad))
        write("off_%s.off" % tag, off_with(bad))
        write("stl_ascii_%s.stl" % tag, stl_with(bad))
        write("ply_ascii_%s.ply" % tag, ply_with(bad))

    text = "This is a README that was renamed by mistake.\nIt has no vertices, no faces, nothing.\n"
    write("garbage_text.obj", text)
    write("garbage_text.stl", text + text)  # > 84 bytes, so not "too short"
    rng = random.Random(20240611)
    write("garbage_binary.stl", bytes(rng.randrange(256) for _ in range(1000)))
    write("garbage_binary.obj", bytes(rng.randrange(256) for _ in range(1000)))
    write("empty.stl", b"")
    write("whitespace.obj", " \n\t\n    \r\n\n  \t \n")
    tet_text = obj(TET_V, TET_F)
    write("utf16le_bom.obj", b"\xff\xfe" + tet_text.encode("utf-16-le"))
    write("utf16be_bom.stl", b"\xfe\xff" + stl_with("1").encode("utf-16-be"))
    write("utf8bom_garbage.obj", b"\xef\xbb\xbf" + b"\x01\x02garbage after a byte-order mark \xff\xfe\x00 not a mesh\n" * 3)

    write("zero_area.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 3 2 1\nf 2 3 4\n")
    write("points_lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\np 1 2 3 4\nl 1 2\nl 2 3 4\n")
    write("one_triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    write("doubled_square.obj",
          "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 1 3 2\nf 1 4 3\n")
    flat = [(x, y, 0.0) for _z in (0, 1) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]  # a box of height 0
    write("flat_box.obj", "# a closed-looking box whose top and bottom coincide: height 0\n" + obj(flat, CUBE_F))

    # A Moebius strip: 12 quads around, one half twist, as triangles.
    import math
    n = 12
    verts, faces = [], []
    for i in range(n):
        a = 2 * math.pi * i / n
        for s in (-0.2, 0.2):
            r = 1 + s * math.cos(a / 2)
            verts.append((r * math.cos(a), r * math.sin(a), s * math.sin(a / 2)))
    for i in range(n):
        a0, a1 = 2 * i, 2 * i + 1
        if i + 1 < n:
            b0, b1 = 2 * (i + 1), 2 * (i + 1) + 1
        else:
            b0, b1 = 1, 0  # the half twist: the strip's edges swap
        faces += [(a0, b0, a1), (a1, b0, b1)]
    write("moebius_small.obj", "".join("v %.6f %.6f %.6f\n" % v for v in verts) +
          "".join("f %d %d %d\n" % (f[0] + 1, f[1] + 1, f[2] + 1) for f in faces))

    write("obj_v_abc.obj", "v 0 0 0\nv a b c\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    write("mesh.xyz", tet_text)


if __name__ == "__main__":
    main()
