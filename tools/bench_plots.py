#!/usr/bin/env python3
"""Plots of `subcull bench`: for every scene of DIR/bench.json, the two tables as bar
charts, DIR/plots/SCENE-intersections.png (box + triangle, box and triangle tests of
each configuration, % of the baseline) and DIR/plots/SCENE-times.png (time of each
configuration relative to the baseline, CPU and GPU). Uses Debian's python3-matplotlib;
exits with code 3 and one line when it is missing.

    tools/bench_plots.py DIR
"""
import json
import os
import re
import sys


def stem(name):
    s = re.sub(r"[^A-Za-z0-9._-]", "_", name)
    return s or "scene"


def relative(config, baseline, key):
    base = baseline["total"][key]
    return 100.0 * config["total"][key] / base if base else 0.0


def main():
    if len(sys.argv) != 2:
        print("usage: bench_plots.py DIR (with DIR/bench.json)", file=sys.stderr)
        return 2
    folder = sys.argv[1]
    try:
        with open(os.path.join(folder, "bench.json")) as f:
            bench = json.load(f)
    except (OSError, ValueError) as e:
        print(f"{folder}/bench.json: cannot read: {e}", file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        print("matplotlib missing (Debian: python3-matplotlib)", file=sys.stderr)
        return 3

    out = os.path.join(folder, "plots")
    os.makedirs(out, exist_ok=True)
    written = 0
    for scene in bench["scenes"]:
        rows = []  # (label, intersections, box, triangle, relative time)
        cpu = scene["cpu"]
        for c in cpu["configurations"]:
            rows.append(("CPU " + c["label"], relative(c, cpu["baseline"], "intersections"),
                         relative(c, cpu["baseline"], "box_tests"), relative(c, cpu["baseline"], "tri_tests"),
                         c["time"]["relative"]))
        gpu = scene.get("gpu", {})
        for c in gpu.get("configurations", []):
            rows.append(("GPU " + c["label"], relative(c, gpu["baseline"], "intersections"),
                         relative(c, gpu["baseline"], "box_tests"), relative(c, gpu["baseline"], "tri_tests"),
                         c["time"]["relative"]))
        if not rows:
            continue
        labels = [r[0] for r in rows]
        x = range(len(rows))

        fig, ax = plt.subplots(figsize=(max(8, 0.55 * len(rows) + 2), 4.5))
        width = 0.27
        ax.bar([i - width for i in x], [r[1] for r in rows], width, label="box + triangle")
        ax.bar(list(x), [r[2] for r in rows], width, label="box")
        ax.bar([i + width for i in x], [r[3] for r in rows], width, label="triangle")
        ax.axhline(100.0, color="black", linewidth=0.8)
        ax.set_ylim(0, 120)
        ax.set_ylabel("tests, % of the baseline")
        ax.set_title(f"{scene['name']}: relative intersections ({scene['triangles']} triangles)")
        ax.set_xticks(list(x))
        ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=8)
        ax.legend(fontsize=8, ncol=3, loc="upper center")
        fig.tight_layout()
        fig.savefig(os.path.join(out, stem(scene["name"]) + "-intersections.png"), dpi=100)
        plt.close(fig)

        fig, ax = plt.subplots(figsize=(max(8, 0.55 * len(rows) + 2), 4.5))
        colors = ["tab:blue" if r[0].startswith("CPU") else "tab:orange" for r in rows]
        times = [r[4] for r in rows]
        bars = ax.bar(list(x), times, 0.6, color=colors)
        ax.bar_label(bars, labels=[f"{t:.2f}" for t in times], fontsize=7, padding=2)
        ax.axhline(1.0, color="black", linewidth=0.8)
        ax.set_yscale("log")  # the DDA rows are many times slower than the rest
        # Plain numbers on the log axis (its default labels only the powers of ten).
        lo, hi = min(times + [1.0]) / 1.2, max(times + [1.0]) * 1.3
        ax.set_ylim(lo, hi)
        ticks = [t for t in (0.25, 0.5, 0.75, 1, 1.25, 1.5, 2, 3, 5, 10, 20, 50, 100) if lo <= t <= hi]
        ax.yaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
        ax.yaxis.set_major_formatter(matplotlib.ticker.FixedFormatter([f"{t:g}" for t in ticks]))
        ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_ylabel("time relative to the baseline (log)")
        device = gpu.get("device", "no GPU")
        ax.set_title(f"{scene['name']}: relative time (blue: CPU trace, orange: GPU render on {device})",
                     fontsize=9)
        ax.set_xticks(list(x))
        ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, stem(scene["name"]) + "-times.png"), dpi=100)
        plt.close(fig)
        written += 2
    print(f"{written} plots in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
