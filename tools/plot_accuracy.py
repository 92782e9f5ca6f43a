#!/usr/bin/python3
"""Speed against accuracy from `nebel bench` CSVs: one plot per CSV (frame ms against RMS error, both
logarithmic, every setting labelled, the Pareto front joined) and a Markdown table per CSV on stdout
(Pareto settings marked), for docs/accuracy.md.

Usage: tools/plot_accuracy.py OUT_DIR NAME=FILE.csv [NAME=FILE.csv ...]
writes OUT_DIR/accuracy_NAME.png (Debian's python3-matplotlib, tools/setup installs it).
       tools/plot_accuracy.py --pictures OUT.png DIR
the seed's PCP against pre-integration comparison from DIR/{rho0,absorbing}_{pcp,preintegrated,exact}.png
(`nebel render` PNGs): one row per case, the three methods and |pcp - preintegrated| x 4 (display values).
"""
import csv
import sys
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")  # no display: files only
import matplotlib.pyplot as plt  # noqa: E402

# Errors below this are float rounding (exact method against the double reference): plotted at it,
# so the logarithmic axis has a floor.
ERROR_FLOOR = 1e-7
# Settings always labelled in the plots (besides the Pareto front and the scene's own).
LABELLED = ("method=", "primitive=", "sort_key=centroid+tets", "table=16x", "terrain_res=", "overlap_slices=")


def read_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("frame_ms", "max_err", "rmse", "p99_err"):
            r[k] = float(r[k])
        r["tets"] = int(r["tets"])
        r["prisms"] = int(r["prisms"])
    return rows


def pareto(rows):
    """Settings no other setting beats in both frame time and RMS error (ties count as beaten only when
    strictly worse in one and no better in the other)."""
    front = []
    for r in rows:
        dominated = any(
            o is not r
            and o["frame_ms"] <= r["frame_ms"]
            and o["rmse"] <= r["rmse"]
            and (o["frame_ms"] < r["frame_ms"] or o["rmse"] < r["rmse"])
            for o in rows
        )
        if not dominated:
            front.append(r)
    return sorted(front, key=lambda r: r["frame_ms"])


def plot(name, rows, out_dir):
    # The front over the rows judged against the scene's own reference (the first row's); rows against
    # another (terrain `res`: a finer terrain) are drawn apart.
    same = [r for r in rows if r["reference"] == rows[0]["reference"]]
    other = [r for r in rows if r["reference"] != rows[0]["reference"]]
    front = pareto(same)
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=110)
    xs = [r["frame_ms"] for r in rows]
    ys = [max(r["rmse"], ERROR_FLOOR) for r in rows]
    ax.scatter([r["frame_ms"] for r in same], [max(r["rmse"], ERROR_FLOOR) for r in same], s=22, color="#4a6fa5",
               zorder=3, label="setting")
    if other:
        ax.scatter([r["frame_ms"] for r in other], [max(r["rmse"], ERROR_FLOOR) for r in other], s=30, marker="^",
                   color="#66a182", zorder=3, label=f"against {other[0]['reference']}")
    ax.plot([r["frame_ms"] for r in front], [max(r["rmse"], ERROR_FLOOR) for r in front], color="#d1495b",
            marker="o", markersize=8, markerfacecolor="none", linewidth=1.5, zorder=2, label="Pareto front")
    default = rows[0]  # nebel bench writes the scene's own settings first
    ax.scatter([default["frame_ms"]], [max(default["rmse"], ERROR_FLOOR)], s=90, marker="*", color="#edae49", zorder=4,
               label="the scene's settings")
    # Labels on the front and on the rows that stand apart; the others are the table's (they cluster).
    on_front = {r["setting"] for r in front}
    for r, x, y in zip(rows, xs, ys):
        if r["setting"] in on_front or r is default or r["setting"].startswith(LABELLED):
            ax.annotate(r["setting"], (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("frame time, ms (lavapipe, 2 cores)")
    ax.set_ylabel("RMS error against the reference (linear radiance)")
    ax.set_title(f"{name}: speed against accuracy ({rows[0]['reference']} reference)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    out = Path(out_dir) / f"accuracy_{name}.png"
    fig.savefig(out)
    plt.close(fig)
    return out, front


def markdown(name, rows, front):
    on_front = {r["setting"] for r in front}
    lines = [f"#### {name}", "", "| setting | frame ms | tets | prisms | max err | rmse | p99 err | Pareto |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['setting']} | {r['frame_ms']:.1f} | {r['tets']:,} | {r['prisms']:,} | {r['max_err']:.2e} | "
                     f"{r['rmse']:.2e} | {r['p99_err']:.2e} | {'**yes**' if r['setting'] in on_front else ''} |")
    return "\n".join(lines) + "\n"


def pictures(out, folder):
    cases = [("rho0", "rho = 0"), ("absorbing", "absorption on")]
    methods = ["pcp", "preintegrated", "exact"]
    fig, axes = plt.subplots(len(cases), len(methods) + 1, figsize=(13, 5.2), dpi=100)
    for row, (case, label) in enumerate(cases):
        images = {m: plt.imread(Path(folder) / f"{case}_{m}.png")[..., :3] for m in methods}
        for col, m in enumerate(methods):
            axes[row][col].imshow(images[m])
            axes[row][col].set_title(f"{m}, {label}", fontsize=9)
        diff = np.clip(4.0 * np.abs(images["pcp"] - images["preintegrated"]), 0.0, 1.0)
        axes[row][-1].imshow(diff)
        axes[row][-1].set_title(f"|pcp - preintegrated| x 4, {label}", fontsize=9)
        for ax in axes[row]:
            ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(argv):
    if len(argv) == 4 and argv[1] == "--pictures":
        pictures(argv[2], argv[3])
        return
    if len(argv) < 3 or any("=" not in a for a in argv[2:]):
        sys.exit(__doc__)
    out_dir = argv[1]
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    for spec in argv[2:]:
        name, path = spec.split("=", 1)
        rows = read_rows(path)
        if not rows:
            sys.exit(f"{path}: no rows")
        out, front = plot(name, rows, out_dir)
        print(markdown(name, rows, front))
        print(f"![{name}](images/{out.name})\n")  # docs/accuracy.md's path to docs/images/


if __name__ == "__main__":
    main(sys.argv)
