"""Plots of `nlgeo bench accuracy` (run by it with Debian's /usr/bin/python3 and matplotlib).

    /usr/bin/python3 scripts/plot_accuracy.py DIR

reads DIR/accuracy.csv and writes DIR/accuracy.png (relative L2 error against end-to-end wall
seconds, log-log, one line per method and delta/h, one panel per case, the finite-element peer's
lines on the same axes) and, when the run measured it, DIR/scaling.png (seconds per point against
points on the ball, 1 and 2 threads).
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r["ok"] == "1"]


def accuracy_plot(rows, out):
    sweeps = defaultdict(list)
    for r in rows:
        key = (r["case"], r["method"] + ("" if r["method"].startswith("fem") else " δ/h=" + r["delta_over_h"]))
        sweeps[key].append((float(r["wall_seconds"]), float(r["l2_relative"]), float(r["h"])))
    cases = sorted({c for c, _ in sweeps})
    columns = min(3, len(cases))
    rows_of_panels = (len(cases) + columns - 1) // columns
    fig, axes = plt.subplots(rows_of_panels, columns, figsize=(5.5 * columns, 4.6 * rows_of_panels), squeeze=False)
    for ax in axes.flat[len(cases):]:
        ax.axis("off")
    for ax, case in zip(axes.flat, cases):
        for (c, label), points in sorted(sweeps.items()):
            if c != case or not points:
                continue
            points.sort(key=lambda p: -p[2])
            style = "--" if label.startswith("fem") else "-"
            ax.loglog([p[0] for p in points], [p[1] for p in points], style, marker="o", ms=3, label=label)
        ax.set_title(case)
        ax.set_xlabel("end-to-end wall time [s]")
        ax.set_ylabel("relative L2 error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out, dpi=90)


def scaling_plot(rows, out):
    series = defaultdict(list)
    for r in rows:
        if r.get("scaling") == "1":
            series[r["threads"]].append((float(r["points"]), float(r["wall_seconds"]) / float(r["points"])))
    if not series:
        return False
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for threads, points in sorted(series.items()):
        points.sort()
        ax.loglog([p[0] for p in points], [p[1] for p in points], marker="o", label=f"{threads} thread(s)")
    ax.set_xlabel("points")
    ax.set_ylabel("end-to-end seconds per point")
    ax.set_title("ball, vc-local, δ = 3h")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    return True


def main():
    directory = sys.argv[1]
    rows = read(f"{directory}/accuracy.csv")
    accuracy_plot([r for r in rows if r.get("scaling") != "1"], f"{directory}/accuracy.png")
    wrote = ["accuracy.png"] + (["scaling.png"] if scaling_plot(rows, f"{directory}/scaling.png") else [])
    print("wrote " + ", ".join(f"{directory}/{w}" for w in wrote))


if __name__ == "__main__":
    main()
