#!/usr/bin/python3
"""Finite-element peer for nlgeo's run-time-against-error benchmark (`nlgeo bench accuracy --peer`).

Solves -Δu = f in Ω with the Robin condition ∂u/∂n = -α (u - u∞) on ∂Ω, α = 1, for the
manufactured solution u* = sin 2x + z cos 3y + x y (f = 4 sin 2x + 9 z cos 3y), with
u∞ = u* + ∇u*·n/α built on the tetrahedral mesh's own outward facet normal n, so that u* is the
exact solution on the mesh's polyhedral domain Ω_h and the only error is the discretisation's.
Lagrange P1 or P2 on linear tetrahedra (DOLFINx 0.5, Debian bookworm), meshed by gmsh, solved by
PETSc CG + hypre BoomerAMG (rtol 1e-10 on the true residual), on one process (MPI.COMM_SELF).

Usage (Debian's Python, which has the dolfinx and gmsh modules):

    /usr/bin/python3 scripts/peer_fem.py (--shape ball | --mesh FILE.stl|FILE.obj)
        --h H [--degree 1|2] [--mesher hxt|delaunay] [--json OUT.json] [--jit-cache DIR]

--shape ball is the ball of radius 0.5 about the origin (an OpenCASCADE sphere); --mesh a closed
triangle surface, remeshed by gmsh at size H (STL read by gmsh, OBJ parsed here). One JSON object
is printed on stdout and written to --json: ok, error (when not ok), method, domain, h, mesher, cells,
dofs, iterations, residual, l2_relative, l2, linf, flux, flux_exact, flux_relative_error,
flux_gradient_relative_error (the flux from ∇u_h·n rather than from the Robin condition),
seconds {imports, mesh, convert, jit, assemble, solve, errors, total_compute, wall}, peak_rss_kb,
dolfinx_version, jit_modules_compiled, notes. total_compute = mesh + convert + assemble + solve
(not the library imports, the JIT or the error evaluation); wall runs from the script's first
line. residual is ||b - Ax|| / ||b||; linf is taken at the dofs only.

Exit status: 0 solved, 2 the domain could not be meshed (open or self-intersecting surface, ...),
1 any other failure (bad arguments, solver failure); the JSON carries ok = false and the message.

Every form is compiled once into the JIT cache (--jit-cache, default ~/.cache/nlgeo/peer_fem_jit)
and only loaded from it by later runs; the "jit" stage is that compile-or-load time.
"""
import time

WALL_START = time.perf_counter()

import argparse  # noqa: E402 (after the clock starts on purpose)
import importlib.metadata  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ALPHA = 1.0
BALL_RADIUS = 0.5
RTOL = 1e-10
PETSC_PREFIX = "peer_"
# hypre's advice for 3D problems; against PETSc's BoomerAMG defaults (Falgout coarsening,
# classical interpolation, strength 0.25) it roughly doubles the iterations and still cuts the
# setup + solve time 2.5-4.5x (measured at 25k-190k dofs, P1 and P2).
BOOMERAMG_3D = {"strong_threshold": 0.5, "coarsen_type": "HMIS", "interp_type": "ext+i",
                "P_max": 4, "agg_nl": 1}
GMSH_TETRAHEDRON = 4  # gmsh's element type of the linear tetrahedron
# gmsh's 3D algorithms. HXT is 3-4x faster than Delaunay (one thread too) but its mesh depends on
# the memory layout: the same invocation gives the same mesh, another argv or environment one with
# a few % more or fewer cells. Delaunay's does not.
GMSH_3D_ALGORITHMS = {"hxt": 10, "delaunay": 1}
FEATURE_ANGLE_DEG = 40.0  # gmsh classifySurfaces: dihedral angle that splits surface patches
DEFAULT_JIT_CACHE = Path.home() / ".cache" / "nlgeo" / "peer_fem_jit"
NOTES = ("l2 and l2_relative: quadrature of degree 2(p+2) over the mesh's domain; linf: max over the "
         "dofs only (approximate); flux = ∫ -α(u_h - u∞) ds and flux_exact = ∫ ∇u*·n ds on the "
         "mesh's boundary; flux_relative_error = |flux - flux_exact| / ∫ |∇u*·n| ds, at round-off "
         "and solver tolerance since the Galerkin equations hold for v = 1; "
         "flux_gradient_relative_error: the same for ∫ ∇u_h·n ds")


class MeshingError(Exception):
    """The domain could not be meshed (exit status 2)."""


class UsageError(Exception):
    """Bad command line (exit status 1)."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own exit status 2 would read as a meshing failure
        raise UsageError(message)


def parse_args(argv):
    p = Parser(description="Finite-element peer (DOLFINx + gmsh) for nlgeo's accuracy benchmark.")
    domain = p.add_mutually_exclusive_group(required=True)
    domain.add_argument("--shape", choices=["ball"], help="analytic domain: ball of radius 0.5 about 0")
    domain.add_argument("--mesh", type=Path, help="closed triangle surface (.stl or .obj)")
    p.add_argument("--h", type=float, required=True, help="target mesh size")
    p.add_argument("--degree", type=int, choices=[1, 2], default=1, help="Lagrange degree (default 1)")
    p.add_argument("--mesher", choices=list(GMSH_3D_ALGORITHMS), default="hxt",
                   help="gmsh's 3D algorithm (default hxt; delaunay: slower, reproducible)")
    p.add_argument("--json", type=Path, help="also write the JSON report here")
    p.add_argument("--jit-cache", type=Path, default=DEFAULT_JIT_CACHE, help="FFCx/CFFI JIT cache directory")
    args = p.parse_args(argv)
    if not args.h > 0.0:
        raise UsageError(f"--h must be positive, not {args.h}")
    if args.mesh is not None and args.mesh.suffix.lower() not in (".stl", ".obj"):
        raise UsageError(f"--mesh {args.mesh}: only .stl and .obj are read")
    if args.mesh is not None and not args.mesh.is_file():
        raise UsageError(f"--mesh {args.mesh}: no such file")
    return args


@contextmanager
def stage(seconds, name):
    """Add the wall time of the block to seconds[name]."""
    start = time.perf_counter()
    try:
        yield
    finally:
        seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - start


# --- The manufactured problem ------------------------------------------------------------------

def problem_forms(V, u_h):
    """The bilinear and linear forms and the error functionals, as UFL, on the space V.

    V and u_h may be pure UFL objects (to compile ahead of any mesh) or DOLFINx ones: the forms'
    signatures, and so their JIT modules, are the same."""
    import ufl

    domain = V.ufl_domain()
    x, y, z = ufl.SpatialCoordinate(domain)
    n = ufl.FacetNormal(domain)
    u_star = ufl.sin(2 * x) + z * ufl.cos(3 * y) + x * y
    grad_star = ufl.as_vector((2 * ufl.cos(2 * x) + y, -3 * z * ufl.sin(3 * y) + x, ufl.cos(3 * y)))
    f = 4 * ufl.sin(2 * x) + 9 * z * ufl.cos(3 * y)
    flux_star = ufl.dot(grad_star, n)
    u_inf = u_star + flux_star / ALPHA

    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    quadrature = {"quadrature_degree": 2 * (V.ufl_element().degree() + 2)}
    dxq, dsq = ufl.dx(metadata=quadrature), ufl.ds(metadata=quadrature)
    return {
        "a": ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx + ALPHA * u * v * ufl.ds,
        "L": f * v * ufl.dx + ALPHA * u_inf * v * ufl.ds,
        "error_sq": (u_h - u_star) ** 2 * dxq,
        "exact_sq": u_star ** 2 * dxq,
        "flux": -ALPHA * (u_h - u_inf) * dsq,
        "flux_gradient": ufl.dot(ufl.grad(u_h), n) * dsq,
        "flux_exact": flux_star * dsq,
        "flux_scale": abs(flux_star) * dsq,
    }


def exact_solution(x):
    """u* at points x of shape (3, N)."""
    return np.sin(2 * x[0]) + x[2] * np.cos(3 * x[1]) + x[0] * x[1]


# --- Meshing (gmsh) ----------------------------------------------------------------------------

def read_obj(path):
    """Vertices (N, 3) and triangles (M, 3, zero-based) of an OBJ file; polygons fan-split."""
    vertices, triangles = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            words = line.split()
            if not words:
                continue
            if words[0] == "v":
                vertices.append([float(w) for w in words[1:4]])
            elif words[0] == "f":
                # "i", "i/t", "i//n" or "i/t/n"; negative indices count back from the last vertex
                ids = [int(w.split("/")[0]) for w in words[1:]]
                ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
                triangles.extend([ids[0], ids[k], ids[k + 1]] for k in range(1, len(ids) - 1))
    if not triangles:
        raise MeshingError(f"{path}: no faces")
    return np.asarray(vertices, dtype=np.float64), np.asarray(triangles, dtype=np.int64)


def add_obj_surface(gmsh, path):
    """The OBJ's triangles as one discrete gmsh surface (gmsh reads no OBJ), bit-identical
    vertices welded as gmsh's STL reader does."""
    vertices, triangles = read_obj(path)
    vertices, inverse = np.unique(vertices, axis=0, return_inverse=True)
    triangles = inverse.reshape(-1)[triangles]
    surface = gmsh.model.addDiscreteEntity(2)
    tags = np.arange(1, len(vertices) + 1)
    gmsh.model.mesh.addNodes(2, surface, tags, vertices.reshape(-1))
    gmsh.model.mesh.addElementsByType(surface, 2, [], (triangles + 1).reshape(-1))


def open_edge_count(gmsh):
    """The number of edges of the loaded surface triangles not shared by exactly two of them."""
    _, nodes = gmsh.model.mesh.getElementsByType(2)
    tri = np.asarray(nodes, dtype=np.int64).reshape(-1, 3)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))


def build_surface_volume(gmsh, path):
    """Load the surface mesh at path and make it the boundary of a gmsh volume, remeshable at any
    size (classifySurfaces + createGeometry: the new surface nodes lie on the input triangles)."""
    if path.suffix.lower() == ".obj":
        add_obj_surface(gmsh, path)
    else:
        gmsh.merge(str(path))
    bad_edges = open_edge_count(gmsh)
    if bad_edges:
        raise MeshingError(f"{path.name}: the surface is not closed ({bad_edges} boundary or "
                           "non-manifold edges); it bounds no volume")
    angle = math.radians(FEATURE_ANGLE_DEG)
    gmsh.model.mesh.classifySurfaces(angle, True, True, math.pi)
    gmsh.model.mesh.createGeometry()
    surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
    loop = gmsh.model.geo.addSurfaceLoop(surfaces)
    gmsh.model.geo.addVolume([loop])
    gmsh.model.geo.synchronize()


def generate_mesh(gmsh, args):
    """A linear tetrahedral mesh of the domain at size h in the gmsh model; MeshingError if
    gmsh cannot make one."""
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.Algorithm3D", GMSH_3D_ALGORITHMS[args.mesher])
    try:
        if args.shape == "ball":
            gmsh.model.occ.addSphere(0.0, 0.0, 0.0, BALL_RADIUS)
            gmsh.model.occ.synchronize()
        else:
            build_surface_volume(gmsh, args.mesh)
        volumes = [tag for _, tag in gmsh.model.getEntities(3)]
        gmsh.model.addPhysicalGroup(3, volumes, 1)
        gmsh.option.setNumber("Mesh.MeshSizeMin", args.h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", args.h)
        gmsh.model.mesh.generate(3)
    except MeshingError:
        raise
    except Exception as e:  # gmsh raises a bare Exception carrying its last error message
        raise MeshingError(f"gmsh: {str(e).strip() or 'meshing failed'}") from e
    if len(gmsh.model.mesh.getElementsByType(GMSH_TETRAHEDRON)[0]) == 0:
        raise MeshingError("gmsh made no tetrahedra")


# --- Finite elements (DOLFINx 0.5) -------------------------------------------------------------

def coordinate_domain():
    """The UFL domain of a linear tetrahedral mesh, as dolfinx.io.gmshio makes it (an equispaced
    coordinate element): another one would sign the forms differently, and FFCx 0.5 rewrites a
    domain without a variant in place."""
    from dolfinx.io import gmshio
    return gmshio.ufl_mesh(GMSH_TETRAHEDRON, 3)


def keep_on_this_process(comm, parts, tdim, cells, ghost_mode):
    """A cell partitioner for one process: DOLFINx 0.5's default graph-partitions a serial mesh
    too, a third of the conversion's time."""
    from dolfinx.graph import create_adjacencylist
    return create_adjacencylist(np.zeros(cells.num_nodes, dtype=np.int32))


def to_dolfinx(gmsh):
    """The gmsh model's tetrahedra as a DOLFINx mesh. gmshio.model_to_mesh does the same, with
    the default partitioner and cell tags, which this run has no use for: 2.5x slower."""
    from dolfinx.mesh import create_mesh
    from mpi4py import MPI

    tags, coordinates, _ = gmsh.model.mesh.getNodes()
    _, cell_nodes = gmsh.model.mesh.getElementsByType(GMSH_TETRAHEDRON)
    used, cells = np.unique(cell_nodes, return_inverse=True)
    by_tag = np.argsort(tags)
    x = coordinates.reshape(-1, 3)[by_tag[np.searchsorted(tags, used, sorter=by_tag)]]
    return create_mesh(MPI.COMM_SELF, cells.reshape(-1, 4), x, coordinate_domain(),
                       partitioner=keep_on_this_process)


def jit_params(args):
    return {"cache_dir": str(args.jit_cache)}


def compiled_modules(cache_dir):
    return len(list(Path(cache_dir).glob("*.so"))) if Path(cache_dir).is_dir() else 0


def precompile(args):
    """Compile (or load from the cache) the element and every form, on a UFL-only tetrahedral
    domain; the DOLFINx objects built later then find them in the cache."""
    import ufl
    from dolfinx import jit
    from mpi4py import MPI

    domain = coordinate_domain()
    element = ufl.FiniteElement("Lagrange", domain.ufl_cell(), args.degree)
    V = ufl.FunctionSpace(domain, element)
    jit.ffcx_jit(MPI.COMM_SELF, element, jit_params=jit_params(args))
    for form in problem_forms(V, ufl.Coefficient(V)).values():
        jit.ffcx_jit(MPI.COMM_SELF, form, form_compiler_params={"scalar_type": "double"},
                     jit_params=jit_params(args))


def assemble_system(mesh, args):
    """The space, the solution function, the compiled forms and the assembled A, b."""
    from dolfinx import fem
    from dolfinx.fem import petsc as fem_petsc
    from petsc4py import PETSc

    V = fem.FunctionSpace(mesh, ("Lagrange", args.degree), jit_params=jit_params(args))
    u_h = fem.Function(V)
    forms = {k: fem.form(v, jit_params=jit_params(args)) for k, v in problem_forms(V, u_h).items()}
    A = fem_petsc.assemble_matrix(forms["a"])
    A.assemble()
    b = fem_petsc.assemble_vector(forms["L"])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return V, u_h, forms, A, b


def solve(A, b, u_h):
    """CG + BoomerAMG to rtol 1e-10; the iterations and the true relative residual ||b-Ax||/||b||."""
    from petsc4py import PETSc

    ksp = PETSc.KSP().create(A.getComm())
    ksp.setOptionsPrefix(PETSC_PREFIX)
    options = PETSc.Options()
    for key, value in BOOMERAMG_3D.items():
        options[PETSC_PREFIX + "pc_hypre_boomeramg_" + key] = value
    ksp.setOperators(A)
    ksp.setType(PETSc.KSP.Type.CG)
    ksp.getPC().setType(PETSc.PC.Type.HYPRE)
    ksp.getPC().setHYPREType("boomeramg")
    ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)  # rtol on ||b - Ax|| / ||b||
    ksp.setTolerances(rtol=RTOL)
    ksp.setFromOptions()
    ksp.setUp()
    ksp.solve(b, u_h.vector)
    u_h.x.scatter_forward()
    if ksp.getConvergedReason() <= 0:
        raise RuntimeError(f"CG did not converge (PETSc reason {ksp.getConvergedReason()}, "
                           f"{ksp.getIterationNumber()} iterations)")
    r = b.duplicate()
    A.mult(u_h.vector, r)
    r.aypx(-1.0, b)
    return ksp.getIterationNumber(), r.norm() / b.norm()


def evaluate_errors(V, u_h, forms):
    """The L2 errors by quadrature, the largest nodal error and the boundary flux's error."""
    from dolfinx import fem

    value = {k: fem.assemble_scalar(forms[k])
             for k in ("error_sq", "exact_sq", "flux", "flux_gradient", "flux_exact", "flux_scale")}
    nodal = np.abs(u_h.x.array - exact_solution(V.tabulate_dof_coordinates().T))
    l2 = math.sqrt(value["error_sq"])
    return {
        "l2_relative": l2 / math.sqrt(value["exact_sq"]),
        "l2": l2,
        "linf": float(nodal.max()),
        "flux": value["flux"],
        "flux_exact": value["flux_exact"],
        "flux_relative_error": abs(value["flux"] - value["flux_exact"]) / value["flux_scale"],
        "flux_gradient_relative_error":
            abs(value["flux_gradient"] - value["flux_exact"]) / value["flux_scale"],
    }


# --- The run -----------------------------------------------------------------------------------

def run(args, report):
    """Mesh, solve and measure, filling report (left partly filled when an exception escapes)."""
    seconds = report["seconds"]
    # Library start-up counts in "imports" (and in wall), not in any stage. gmsh meshes before
    # MPI starts: with Open MPI initialised, HXT's meshes differ even between identical runs.
    with stage(seconds, "imports"):
        import gmsh
    with stage(seconds, "mesh"):
        gmsh.initialize()
        generate_mesh(gmsh, args)
    with stage(seconds, "imports"):
        import dolfinx.fem.petsc  # noqa: F401 (used by the stages below)
    with stage(seconds, "convert"):
        mesh = to_dolfinx(gmsh)
        gmsh.finalize()
    report["cells"] = mesh.topology.index_map(3).size_global

    modules_before = compiled_modules(args.jit_cache)
    with stage(seconds, "jit"):
        precompile(args)
    report["jit_modules_compiled"] = compiled_modules(args.jit_cache) - modules_before

    with stage(seconds, "assemble"):
        V, u_h, forms, A, b = assemble_system(mesh, args)
    report["dofs"] = V.dofmap.index_map.size_global * V.dofmap.index_map_bs
    with stage(seconds, "solve"):
        report["iterations"], report["residual"] = solve(A, b, u_h)
    with stage(seconds, "errors"):
        report.update(evaluate_errors(V, u_h, forms))
    report["ok"] = True


def dolfinx_version():
    """The installed DOLFINx's version, read without importing it (a failed meshing never does)."""
    try:
        return importlib.metadata.version("fenics-dolfinx")
    except importlib.metadata.PackageNotFoundError:
        return None


def main(argv):
    # gmsh's boundary recovery printf()s its diagnoses: every library's stdout goes to stderr, and
    # the real stdout keeps the JSON alone.
    json_stdout = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    report = {"ok": False, "method": None, "domain": None, "h": None, "seconds": {},
              "dolfinx_version": dolfinx_version()}
    status, out = 1, None
    try:
        args = parse_args(argv)
        out = args.json
        report.update(method=f"fem-p{args.degree}", h=args.h, mesher=args.mesher,
                      domain="ball" if args.shape == "ball" else str(args.mesh))
        run(args, report)
        status = 0
    except MeshingError as e:
        report["error"], status = str(e), 2
    except Exception as e:  # a short message for the caller, not a traceback
        report["error"] = f"{type(e).__name__}: {e}".strip()
    s = report["seconds"]
    s["total_compute"] = sum(s.get(k, 0.0) for k in ("mesh", "convert", "assemble", "solve"))
    s["wall"] = time.perf_counter() - WALL_START
    report["peak_rss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    report["notes"] = NOTES
    text = json.dumps(report, indent=2)
    print(text, file=json_stdout, flush=True)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
