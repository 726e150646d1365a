#!/usr/bin/python3
"""README figure of a solved scene: a slice through the boundary layer and the solution.

Usage (Debian's python3 with python3-vtk9, python3-numpy, python3-matplotlib):

    /usr/bin/python3 scripts/make_figure.py OUTDIR PNG [--axis x|y|z] [--at F]

Reads OUTDIR/solution.vti (written by `nlgeo solve`; point arrays `solution`, `layer`, `sdf`,
read with VTK's vtkXMLImageDataReader) and OUTDIR/report.json. Draws the grid slice normal to
--axis (default x) at the fraction F (default 0.35) of the part's extent along that axis
(0.5 = mid-plane; the cow's x = 0 mid-plane misses its legs, 0.35 cuts through a pair of them),
as two panels side by side:
  (a) the boundary layer zeta^b_eps (`layer`), masked off the points and where it is 0;
  (b) the temperature (`solution`), masked off the points (NaN);
each with the zero contour of `sdf` (the surface Gamma), a colourbar, axes in world units, and a
caption line built from report.json (points, h, delta, formulation, boundary data, source,
solver iterations, heat balance). Exits non-zero with a message when an input is missing.
"""
import argparse
import json
import os
import sys

try:
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as e:
    sys.exit(f"make_figure: {e} (run with /usr/bin/python3; apt-get install python3-vtk9 python3-matplotlib)")

AXES = "xyz"
# In-plane (horizontal, vertical) axes for each slice normal: y is up for the bundled cow.
PLANE = {0: (2, 1), 1: (0, 2), 2: (0, 1)}


def fail(msg):
    sys.exit(f"make_figure: {msg}")


def read_grid(path):
    """The .vti's point arrays as numpy arrays indexed [i, j, k], plus origin and spacing."""
    if not os.path.isfile(path):
        fail(f"{path} not found (run `nlgeo solve SCENE --out OUTDIR` first)")
    reader = vtk.vtkXMLImageDataReader()
    reader.SetFileName(path)
    reader.Update()
    image = reader.GetOutput()
    if image is None or image.GetNumberOfPoints() == 0:
        fail(f"{path}: no ImageData points could be read")
    dims, data = image.GetDimensions(), image.GetPointData()
    fields = {}
    for name in ("solution", "layer", "sdf"):
        array = data.GetArray(name)
        if array is None:
            fail(f"{path}: point array '{name}' is absent (add it to [output] fields of the scene)")
        # VTK stores x fastest: reshape to [k, j, i], then index as [i, j, k].
        fields[name] = vtk_to_numpy(array).astype(float).reshape(dims[::-1]).transpose(2, 1, 0)
    return fields, np.array(image.GetOrigin()), np.array(image.GetSpacing())


def caption(report):
    """One line from report.json: discretisation, problem, solver, heat balance."""
    try:
        disc = report["parameters"]["discretization"]
        prob = report["parameters"]["problem"]
        bcs = []
        for b in prob["boundary"]:
            text = {"robin": f"Robin α = {b.get('alpha', '?'):g}"}.get(b["type"], b["type"])
            if b.get("region", "*") != "*":
                text += f" on {b['region']}"
            bcs.append(text)
        solver = report["solver"]
        balance = report["balance"]
        points = f"{report['points']:,}".replace(",", "\u2009")
        return (f"{points} points, h = {disc['h']:g}, δ = {disc.get('delta_text', disc['delta'])}, "
                f"{prob['formulation']}, {', '.join(bcs)}, source {prob['source']}; "
                f"{solver['total_iterations']} {solver['method'].split('-')[0].upper()} iterations; "
                f"heat out {-balance['boundary_fluxes']:.3g} = heat in {balance['sources']:.3g} "
                f"(relative imbalance {abs(balance['relative']):.0e})")
    except (KeyError, TypeError, ValueError) as e:
        fail(f"report.json lacks an expected entry: {e!r}")


def epsilon(report):
    try:
        return report["parameters"]["discretization"]["epsilon"]
    except (KeyError, TypeError):
        fail("report.json lacks parameters.discretization.epsilon")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("outdir", help="folder with solution.vti and report.json")
    parser.add_argument("png", help="image to write")
    parser.add_argument("--axis", choices=AXES, default="x", help="slice normal (default x)")
    parser.add_argument("--at", type=float, default=0.35,
                        help="slice position as a fraction of the part's extent (default 0.35)")
    args = parser.parse_args()

    report_path = os.path.join(args.outdir, "report.json")
    if not os.path.isfile(report_path):
        fail(f"{report_path} not found")
    try:
        with open(report_path) as f:
            report = json.load(f)
    except ValueError as e:
        fail(f"{report_path}: not JSON ({e})")
    text = caption(report)
    fields, origin, spacing = read_grid(os.path.join(args.outdir, "solution.vti"))

    axis = AXES.index(args.axis)
    inside = ~np.isnan(fields["solution"])                 # points of the discretisation
    occupied = np.nonzero(inside.sum(axis=tuple(a for a in range(3) if a != axis)))[0]
    if occupied.size == 0:
        fail("the solution holds no points (all NaN)")
    k = int(round(occupied[0] + args.at * (occupied[-1] - occupied[0])))
    hor, ver = PLANE[axis]
    cut = lambda a: np.take(a, k, axis=axis).T if hor < ver else np.take(a, k, axis=axis)
    sdf, layer, sol = (cut(fields[n]) for n in ("sdf", "layer", "solution"))
    # Node-centred pixels; the contour runs through the node coordinates.
    xs = origin[hor] + spacing[hor] * np.arange(sdf.shape[1])
    ys = origin[ver] + spacing[ver] * np.arange(sdf.shape[0])
    extent = (xs[0] - spacing[hor] / 2, xs[-1] + spacing[hor] / 2,
              ys[0] - spacing[ver] / 2, ys[-1] + spacing[ver] / 2)
    # Exact zeros and round-off (|zeta| below 1e-9 of its maximum) count as "no layer".
    tiny = 1e-9 * np.nanmax(np.abs(fields["layer"]))
    layer_masked = np.ma.masked_where(np.isnan(layer) | (np.abs(layer) <= tiny), layer)
    domain = np.ma.masked_where(np.isnan(sol), np.ones_like(sol))

    fig, panels = plt.subplots(1, 2, figsize=(11.7, 5.2), constrained_layout=True)
    where = f"{AXES[axis]} = {origin[axis] + k * spacing[axis]:.3f}"
    specs = [
        (panels[0], layer_masked, "magma_r", "ζ$^b_ε$ (1/length), pale blue: < 0",
         f"(a) boundary layer ζ$^b_ε$, ε = {epsilon(report):g}"),
        (panels[1], np.ma.masked_invalid(sol), "inferno", "temperature u",
         "(b) steady temperature u"),
    ]
    for ax, values, cmap, label, title in specs:
        ax.imshow(domain, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=8,
                  interpolation="nearest")                   # the domain in light grey
        cm = plt.get_cmap(cmap).copy()
        cm.set_under("#c6dbef")                               # negative layer values, if any
        vmin = max(0.0, float(values.min())) if ax is panels[0] else None
        im = ax.imshow(values, origin="lower", extent=extent, cmap=cm, vmin=vmin,
                       interpolation="nearest")
        ax.contour(xs, ys, sdf, levels=[0.0], colors="c",
                   linewidths=0.7)
        bar = fig.colorbar(im, ax=ax, shrink=0.85,
                           extend="min" if ax is panels[0] and values.min() < 0 else "neither")
        bar.set_label(label)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{AXES[hor]} (world units)")
        ax.set_ylabel(f"{AXES[ver]} (world units)")
        ax.set_title(f"{title}\nslice {where}, line: surface Γ (sdf = 0)", fontsize=10)
        if ax is panels[0]:                                   # zoom on the rear-most surface point
            j, i = np.unravel_index(np.argmax(np.where(np.abs(sdf) < spacing[hor], xs, -np.inf)),
                                    sdf.shape)
            w = 7 * spacing[hor]
            inset = ax.inset_axes([0.6, 0.6, 0.38, 0.38], xlim=(xs[i] - w, xs[i] + w),
                                  ylim=(ys[j] - w, ys[j] + w), xticks=[], yticks=[])
            inset.imshow(domain, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=8,
                         interpolation="nearest")
            inset.imshow(values, origin="lower", extent=extent, cmap=cm, vmin=vmin,
                         interpolation="nearest")
            inset.contour(xs, ys, sdf, levels=[0.0], colors="c", linewidths=1.5)
            ax.indicate_inset_zoom(inset, edgecolor="0.3")
    fig.text(0.5, 0.005, text, ha="center", va="bottom", fontsize=9, color="0.2")
    fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
    os.makedirs(os.path.dirname(os.path.abspath(args.png)), exist_ok=True)
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png}: slice {where} (index {k} along {AXES[axis]})")


if __name__ == "__main__":
    main()
