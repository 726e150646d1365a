#!/usr/bin/env python3
"""Regenerates the committed seed corpus of the fuzz targets (tests/fuzz/corpus/).

    /usr/bin/python3 tests/fuzz/make_seed_corpus.py

mesh/       the bundled meshes of data/meshes cut small (a connected patch of a few dozen faces,
            grown from face 0 over shared vertices) and written in every format nlgeo reads: ASCII
            and binary STL (one with a "solid" header, one with several named solids), OBJ with
            groups, materials and texture coordinates, PLY ASCII and binary (little and big
            endian), OFF; plus bob_small.ply (closed, 9.7 KB) and moebius.obj (non-orientable,
            coordinates rounded) whole, and a closed tetrahedron and cube so check_mesh sees
            closed, usable meshes.
scene/      the example scenes data/scenes/*.toml, byte for byte, plus a few analytic-shape scenes
            for the parser paths the examples miss.
expression/ every expression of the example scenes and of the scenes in tests/test_scene.cpp,
            one per file.

Deterministic: running it twice gives the same bytes. The cut meshes are derived from the
third-party files of data/meshes and keep their licences (data/meshes/README.md).
"""
import pathlib
import re
import shutil
import struct

ROOT = pathlib.Path(__file__).resolve().parents[2]
MESHES = ROOT / "data" / "meshes"
OUT = ROOT / "tests" / "fuzz" / "corpus"


# ---- readers -----------------------------------------------------------------------------------

def read_obj(path):
    """Vertices, texture coordinates and faces as lists of (v, vt or None) corners (0-based)."""
    v, vt, faces = [], [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            v.append(tuple(float(x) for x in parts[1:4]))
        elif parts[0] == "vt":
            vt.append(tuple(float(x) for x in parts[1:3]))
        elif parts[0] == "f":
            face = []
            for corner in parts[1:]:
                fields = corner.split("/")
                face.append((int(fields[0]) - 1, int(fields[1]) - 1 if len(fields) > 1 and fields[1] else None))
            faces.append(face)
    return v, vt, faces


def read_stl(path):
    """Triangles as 3 corner tuples (binary or ASCII)."""
    data = path.read_bytes()
    count = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
    if len(data) == 84 + 50 * count:
        return [struct.unpack_from("<9f", data, 84 + 50 * t + 12) for t in range(count)], data[:80]
    tris, corners = [], []
    for m in re.finditer(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data):
        corners.extend(float(x) for x in m.groups())
        if len(corners) == 9:
            tris.append(tuple(corners))
            corners = []
    return tris, None


def read_binary_ply(path):
    """bob_small.ply: float x y z per vertex, uchar/int lists per face (little endian)."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    nv = int(re.search(r"element vertex (\d+)", header).group(1))
    nf = int(re.search(r"element face (\d+)", header).group(1))
    v = [struct.unpack_from("<3f", data, end + 12 * i) for i in range(nv)]
    faces, off = [], end + 12 * nv
    for _ in range(nf):
        n = data[off]
        faces.append(list(struct.unpack_from("<%di" % n, data, off + 1)))
        off += 1 + 4 * n
    return v, faces


def tris_to_indexed(tris):
    index, v, faces = {}, [], []
    for t in tris:
        face = []
        for c in range(3):
            p = tuple(t[3 * c:3 * c + 3])
            if p not in index:
                index[p] = len(v)
                v.append(p)
            face.append(index[p])
        faces.append(face)
    return v, faces


# ---- cutting -----------------------------------------------------------------------------------

def patch(faces, count):
    """Indices of `count` faces grown breadth-first from face 0 over shared vertices."""
    by_vertex = {}
    for f, face in enumerate(faces):
        for vi in face:
            by_vertex.setdefault(vi, []).append(f)
    seen, order, queue = {0}, [], [0]
    while queue and len(order) < count:
        f = queue.pop(0)
        order.append(f)
        for vi in faces[f]:
            for g in by_vertex[vi]:
                if g not in seen:
                    seen.add(g)
                    queue.append(g)
    return sorted(order)


def reindex(v, faces, keep):
    """The faces `keep` with their vertices renumbered in first-use order."""
    remap, out_v, out_f = {}, [], []
    for f in keep:
        face = []
        for vi in faces[f]:
            if vi not in remap:
                remap[vi] = len(out_v)
                out_v.append(v[vi])
            face.append(remap[vi])
        out_f.append(face)
    return out_v, out_f


def tris_of(v, faces):
    """Fan-triangulated corner coordinates."""
    out = []
    for face in faces:
        for k in range(1, len(face) - 1):
            out.append(v[face[0]] + v[face[k]] + v[face[k + 1]])
    return out


# ---- writers -----------------------------------------------------------------------------------

def g(x):
    return "%.6g" % x


def write(name, data):
    path = OUT / "mesh" / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())


def obj_text(v, faces, groups=None, header="", vt=None, face_vt=None, mtl=None):
    lines = [header] if header else []
    if mtl:
        lines.append("mtllib %s.mtl" % mtl)
    lines += ["v %s %s %s" % tuple(g(x) for x in p) for p in v]
    if vt:
        lines += ["vt %s %s" % tuple(g(x) for x in p) for p in vt]
    for f, face in enumerate(faces):
        if groups and f in groups:
            lines.append("g %s" % groups[f])
            if mtl:
                lines.append("usemtl %s" % groups[f])
        if face_vt:
            lines.append("f " + " ".join("%d/%d" % (a + 1, b + 1) for a, b in zip(face, face_vt[f])))
        else:
            lines.append("f " + " ".join(str(i + 1) for i in face))
    return "\n".join(lines) + "\n"


def stl_ascii(solids):
    out = []
    for name, tris in solids:
        out.append("solid %s" % name)
        for t in tris:
            out += ["  facet normal 0 0 0", "    outer loop"]
            out += ["      vertex %s %s %s" % tuple(g(x) for x in t[3 * c:3 * c + 3]) for c in range(3)]
            out += ["    endloop", "  endfacet"]
        out.append("endsolid %s" % name)
    return "\n".join(out) + "\n"


def stl_binary(tris, header):
    data = header.ljust(80, b" ")[:80] + struct.pack("<I", len(tris))
    for t in tris:
        data += struct.pack("<12fH", 0.0, 0.0, 0.0, *t, 0)
    return data


def ply_header(fmt, v, faces, extra_comment=""):
    lines = ["ply", "format %s 1.0" % fmt]
    if extra_comment:
        lines.append("comment %s" % extra_comment)
    lines += ["element vertex %d" % len(v), "property float x", "property float y", "property float z",
              "element face %d" % len(faces), "property list uchar int vertex_indices", "end_header"]
    return "\n".join(lines) + "\n"


def ply_ascii(v, faces):
    body = ["%s %s %s" % tuple(g(x) for x in p) for p in v]
    body += ["%d %s" % (len(f), " ".join(map(str, f))) for f in faces]
    return ply_header("ascii", v, faces, "cut by make_seed_corpus.py") + "\n".join(body) + "\n"


def ply_binary(v, faces, endian):
    e = "<" if endian == "little" else ">"
    data = ply_header("binary_%s_endian" % endian, v, faces).encode()
    for p in v:
        data += struct.pack(e + "3f", *p)
    for f in faces:
        data += struct.pack(e + "B%di" % len(f), len(f), *f)
    return data


def off_text(v, faces, comment=False):
    lines = ["OFF"]
    if comment:
        lines.append("# cut by make_seed_corpus.py")
    lines.append("%d %d 0" % (len(v), len(faces)))
    lines += ["%s %s %s" % tuple(g(x) for x in p) for p in v]
    lines += ["%d %s" % (len(f), " ".join(map(str, f))) for f in faces]
    return "\n".join(lines) + "\n"


TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]  # outward
CUBE_V = [(x, y, z) for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)]
CUBE_F = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]  # outward quads


def meshes():
    (OUT / "mesh").mkdir(parents=True)

    # spot.obj: v/vt corners, two groups with materials (a mtllib that is not there).
    v, vt, faces = read_obj(MESHES / "spot.obj")
    keep = patch(faces, 48)
    vt_used = sorted({c[1] for f in keep for c in faces[f]})
    vt_map = {old: new for new, old in enumerate(vt_used)}
    cut_v, cut_f = reindex(v, [[c[0] for c in face] for face in faces], keep)
    cut_vt = [[vt_map[c[1]] for c in faces[f]] for f in keep]
    write("spot_patch_groups_materials_texcoords.obj",
          obj_text(cut_v, cut_f, {0: "head", 24: "body"}, "# spot.obj (public domain, Keenan Crane), a patch",
                   [vt[i] for i in vt_used], cut_vt, mtl="spot_patch"))

    # torus.obj: a patch with groups, plain indices; and the same as OFF with a comment.
    v, _, faces = read_obj(MESHES / "torus.obj")
    faces = [[c[0] for c in face] for face in faces]
    cut_v, cut_f = reindex(v, faces, patch(faces, 64))
    write("torus_patch_three_groups.obj",
          obj_text(cut_v, cut_f, {0: "inner", 20: "outer", 40: "inner"}, "# torus.obj (CC BY 4.0, Oded Stein), a patch"))
    write("torus_patch_comment.off", off_text(cut_v, cut_f, comment=True))

    # demosthenes: an open scan patch, OBJ.
    v, _, faces = read_obj(MESHES / "demosthenes-low-res.obj")
    faces = [[c[0] for c in face] for face in faces]
    cut_v, cut_f = reindex(v, faces, patch(faces, 60))
    write("demosthenes_patch.obj", obj_text(cut_v, cut_f, None, "# demosthenes-low-res.obj (CC BY 4.0), a patch"))

    # moebius.obj whole (non-orientable, quads), coordinates to 4 digits.
    v, _, faces = read_obj(MESHES / "moebius.obj")
    faces = [[c[0] for c in face] for face in faces]
    write("moebius_whole_quads.obj",
          "# moebius.obj (MIT, geometry-central)\n" + "".join("v %.4g %.4g %.4g\n" % p for p in v) +
          "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces))

    # sphereWithHole.stl (ASCII): a patch, ASCII STL, and the same with a UTF-8 BOM.
    tris, _ = read_stl(MESHES / "sphereWithHole.stl")
    sv, sf = tris_to_indexed(tris)
    cut_v, cut_f = reindex(sv, sf, patch(sf, 16))
    ascii = stl_ascii([("tinysphere_withhole", tris_of(cut_v, cut_f))])
    write("sphere_with_hole_patch_ascii.stl", ascii)
    write("sphere_with_hole_patch_ascii_bom.stl", b"\xef\xbb\xbf" + ascii.encode())
    # Keywords in upper case, as some CAD exporters write them (the solid's name keeps its case).
    upper = "\n".join(line.replace(line.split()[0], line.split()[0].upper(), 1).replace("normal", "NORMAL").replace("loop", "LOOP")
                      if line.split() else line for line in ascii.split("\n"))
    write("sphere_with_hole_patch_ascii_upper.stl", upper)

    # Spider_binary.stl: a binary patch (its own header) and the PLY binary big endian of it.
    tris, header = read_stl(MESHES / "Spider_binary.stl")
    sv, sf = tris_to_indexed(tris)
    cut_v, cut_f = reindex(sv, sf, patch(sf, 60))
    write("spider_patch_binary.stl", stl_binary(tris_of(cut_v, cut_f), header))
    write("spider_patch_binary_big_endian.ply", ply_binary(cut_v, cut_f, "big"))

    # plate_holes.STL: binary with a header that starts with "solid"; an ASCII STL of two
    # named solids (regions) from it; an OFF.
    tris, header = read_stl(MESHES / "plate_holes.STL")
    sv, sf = tris_to_indexed(tris)
    cut_v, cut_f = reindex(sv, sf, patch(sf, 60))
    cut = tris_of(cut_v, cut_f)
    write("plate_patch_binary_solid_header.stl", stl_binary(cut, header))
    write("plate_patch_two_solids_ascii.stl", stl_ascii([("outside", cut[:10]), ("holes", cut[10:20])]))
    write("plate_patch.off", off_text(cut_v, cut_f))

    # bob_small.ply whole (closed, genus 1, binary little endian) and a patch as ASCII PLY.
    shutil.copyfile(MESHES / "bob_small.ply", OUT / "mesh" / "bob_small_whole_binary.ply")
    v, faces = read_binary_ply(MESHES / "bob_small.ply")
    cut_v, cut_f = reindex(v, faces, patch(faces, 60))
    write("bob_patch_ascii.ply", ply_ascii(cut_v, cut_f))
    write("bob_patch_binary_little_endian.ply", ply_binary(cut_v, cut_f, "little"))

    # Closed solids in every format.
    write("tetrahedron_closed.obj", obj_text(TETRA_V, TETRA_F, {0: "bottom", 1: "sides"}))
    write("tetrahedron_closed.off", off_text(TETRA_V, TETRA_F))
    write("tetrahedron_closed_ascii.ply", ply_ascii(TETRA_V, TETRA_F))
    write("tetrahedron_closed_ascii.stl", stl_ascii([("tetra", tris_of(TETRA_V, TETRA_F))]))
    write("tetrahedron_closed_binary.stl", stl_binary(tris_of(TETRA_V, TETRA_F), b"binary tetrahedron"))
    write("cube_closed_quads.off", off_text(CUBE_V, CUBE_F))
    write("cube_closed_quads.obj", obj_text(CUBE_V, CUBE_F, {0: "bottom", 1: "top", 2: "sides"}))
    write("cube_closed_quads_binary.ply", ply_binary(CUBE_V, CUBE_F, "little"))


EXTRA_SCENES = {
    "shape_ball_ddm.toml": """[geometry]
shape = "ball"
center = [0.1, 0, -0.2]
radius = 0.5

[[geometry.region]]
name = "top"
where = "nz > 0.5"

[discretization]
h = 0.05
delta = "3h"
epsilon = 0.1
kernel = "gaussian"
phase = "tanh"

[problem]
formulation = "ddm"
kappa = "1 + x*x"
source = "exp(-(x^2 + y^2))"

[[problem.boundary]]
region = "top"
type = "value"
value = "z > 0 ? 1 : 0"

[[problem.boundary]]
region = "*"
type = "flux"
g = "-u*u"
dg_du = "-2*u"

[time]
mode = "transient"
scheme = "crank-nicolson"
t_end = 0.1
dt = 0.01
initial = "x*y"

[output]
dir = "out/ball"
fields = ["solution", "phase", "kappa"]
""",
    "shape_box_vc_nonlocal.toml": """[geometry]
shape = "box"
min = [0, 0, 0]
max = [1, 2, 0.5]

[discretization]
h = 0.05
delta = "2.5 h"
mu = "1h"
layer = "kernel"
layer_kernel = "smooth"
sigma = 0.5
averaging_kernel = "gaussian"
moment_correction = false
jacobian = true

[problem]
formulation = "vc-nonlocal"
exact = "x*y"
neumann_correction = true
nullspace = "mass"
nullspace_value = 1.5
tolerance = 1e-8
max_iterations = 500

[[problem.boundary]]
region = "*"
type = "flux"
g = "nx*y + ny*x"

[output]
fields = ["solution", "error"]
""",
    "shape_torus_geometry_only.toml": """[geometry]
shape = "torus"
center = [0, 0, 0]
axis = [0, 1, 0]
major_radius = 1.0
minor_radius = 0.25

[discretization]
h = 0.04

[output]
fields = ["sdf", "normal", "closest", "region", "layer", "phase"]
""",
    "shape_cylinder_disc_csr_sph.toml": """[geometry]
shape = "cylinder"
center = [0, 0, 0]
axis = [0, 0, 1]
radius = 0.5
half_length = 1

[discretization]
h = 0.05
delta = 0.15
kernel = "linear"
cell_average = true
cut_cells = false
tangential_correction = false
reconstruct_boundary_value = false

[problem]
formulation = "csr-sph"

[[problem.boundary]]
region = "*"
type = "robin"
alpha = 2.5
u_inf = "sin(t)*x"

[time]
mode = "transient"
scheme = "explicit"
t_end = 1
dt = "auto"
force = true
output_every = 3
""",
    "mesh_in_base_dir.toml": """[geometry]
mesh = "mesh.obj"
scale = 0.001
translate = [1, 2, 3]
repair = true
sign = "winding"
backend = "vdb"
normals = "face"
crease_angle = 45

[discretization]
h = 0.01
delta = "3h"

[problem]
formulation = "vc-local"

[[problem.boundary]]
type = "flux"
g = 0
""",
}


def scenes():
    (OUT / "scene").mkdir(parents=True)
    for toml in sorted((ROOT / "data" / "scenes").glob("*.toml")):
        shutil.copyfile(toml, OUT / "scene" / toml.name)
    for name, text in EXTRA_SCENES.items():
        (OUT / "scene" / name).write_text(text)


EXPRESSION_KEYS = r"(?:g|dg_du|source|exact|kappa|where|value|u_inf|initial)"


def expressions():
    (OUT / "expression").mkdir(parents=True)
    found = []
    texts = [p.read_text() for p in sorted((ROOT / "data" / "scenes").glob("*.toml"))]
    texts += [t for t in EXTRA_SCENES.values()]
    for text in texts:
        found += re.findall(r'^\s*%s\s*=\s*"([^"]+)"' % EXPRESSION_KEYS, text, re.M)
        found += re.findall(r'^\s*%s\s*=\s*(-?[0-9][0-9.e+-]*)\s*(?:#.*)?$' % EXPRESSION_KEYS, text, re.M)
    # Scenes embedded in the tests (C++ string literals with \" quotes).
    test_scene = (ROOT / "tests" / "test_scene.cpp").read_text()
    found += re.findall(r'%s = \\"([^"\\\n]+)\\"' % EXPRESSION_KEYS, test_scene)
    found += re.findall(r'^%s = "([^"\\\n]+)"$' % EXPRESSION_KEYS, test_scene, re.M)
    # The syntax docs/scenes.md documents (muparser functions and operators).
    found += ["min(abs(x), 2*pi) + max(y, _e)", "sqrt(x^2 + y^2 + z^2) < 1 && t >= 0 || u != 0",
              "x > 0 ? (y > 0 ? 1 : -1) : sin(pi*z)", "exp(-t)*cos(_pi*x)*sinh(y)/cosh(1)",
              "log(1 + abs(u)) + ln(2) + log10(100) + log2(8) + rint(nx) + sign(ny)",
              "sum(x, y, z) + avg(nx, ny, nz) - tan(t) + atan(u) + asin(0.5) + acos(0.5)",
              "1e-3*x + 2.5E+2*y - .5*z", "-(-(-x))^2"]
    unique = []
    for e in found:
        if e not in unique:
            unique.append(e)
    for i, e in enumerate(unique):
        (OUT / "expression" / ("%02d.txt" % i)).write_text(e)
    return len(unique)


def main():
    if OUT.exists():
        shutil.rmtree(OUT)
    meshes()
    scenes()
    n = expressions()
    total = sum(p.stat().st_size for p in OUT.rglob("*") if p.is_file())
    print("corpus: %d meshes, %d scenes, %d expressions, %.1f KB" %
          (len(list((OUT / "mesh").iterdir())), len(list((OUT / "scene").iterdir())), n, total / 1024))


if __name__ == "__main__":
    main()
