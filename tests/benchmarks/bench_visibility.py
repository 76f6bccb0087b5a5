"""Accuracy costs time: sample budget against false-invisible pixels, PVS size, time.

For each model (default: the office and hall samples) the model is
partitioned once; then the sampling method runs at each ray budget and the
conservative method once, over all cells, and pvscheck scores each result
(false-invisible pixels from every cell's corners and Halton points and
every frame of the model's path, and the overestimate ratio). Writes
OUT/visibility_NAME.md (a table) and OUT/visibility_NAME.png (a plot).

    python tests/benchmarks/bench_visibility.py --out build/bench office hall
"""
from __future__ import annotations

import argparse
import os
import time

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from formats import partition, path, poly, sc  # noqa: E402
from stages import cells, pvscheck  # noqa: E402
from stages import partition as partition_stage  # noqa: E402
from walklib import cli  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def measure(name: str, budgets: list[int], points: int, size: int, out_dir: str) -> list[dict]:
    stem = os.path.join(ROOT, "samples", name, name)
    # The sample's own partition, built by make with the model's options
    part_path = f"{stem}.partition"
    if not os.path.exists(part_path):
        part_path = os.path.join(out_dir, f"{name}.partition")
        partition_stage.main([f"{stem}.poly", "--sc", f"{stem}.sc", "-q", "-o", part_path])
    part, pf = partition.read(part_path), poly.read(f"{stem}.poly")
    opaque = cells.opaque_mask(pf, sc.read(f"{stem}.sc"), "")
    walk = path.read(f"{stem}.path") if os.path.exists(f"{stem}.path") else None
    msgs = cli.Messages("bench_visibility", quiet=True)
    rows = []
    runs = [("sampling", b) for b in budgets] + [("conservative", 0)]
    for method, budget in runs:
        t0 = time.perf_counter()
        cf = cells.compute(part, pf, opaque, method, budget, 1, None, msgs, [])
        seconds = time.perf_counter() - t0
        report = pvscheck.check(cf, pf, opaque, walk, points, size, msgs)
        sizes = [len(c.pvs) for c in cf.cells]
        rows.append({"method": method, "budget": budget, "seconds": seconds,
                     "pvs_avg": float(np.mean(sizes)), "false_avg": report.false_avg,
                     "false_max": report.false_max, "frame_false_avg": report.frame_false_avg,
                     "over_avg": report.overestimate_avg, "cells": len(cf.cells)})
        print(f"{name}: {method} {budget}: {seconds:.1f} s, PVS {rows[-1]['pvs_avg']:.1f}, "
              f"false {100 * report.false_avg:.4f}%", flush=True)
    return rows


def write(name: str, rows: list[dict], out_dir: str) -> None:
    lines = [f"# Visibility: accuracy against cost, {name} ({rows[0]['cells']} cells)", "",
             "| method | rays per cell | time (s) | PVS avg | false-invisible avg | "
             "false-invisible max | in path frames | overestimate avg |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['budget'] or '-'} | {r['seconds']:.2f} | "
                     f"{r['pvs_avg']:.1f} | {100 * r['false_avg']:.4f}% | "
                     f"{100 * r['false_max']:.4f}% | {100 * r['frame_false_avg']:.4f}% | "
                     f"{r['over_avg']:.2f} |")
    with open(os.path.join(out_dir, f"visibility_{name}.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    sampled = [r for r in rows if r["method"] == "sampling"]
    cons = [r for r in rows if r["method"] == "conservative"][0]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    x = [r["budget"] for r in sampled]
    for ax, key, label in zip(axes, ("false_avg", "pvs_avg", "seconds"),
                              ("false-invisible pixels (share)", "PVS polygons per cell",
                               "wall time (s)")):
        ax.plot(x, [r[key] for r in sampled], "o-", label="sampling")
        ax.axhline(cons[key], color="C1", linestyle="--", label="conservative")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("rays per cell")
        ax.set_ylabel(label)
        ax.legend()
    fig.suptitle(f"{name}: sample budget against accuracy and cost")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, f"visibility_{name}.png"), dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", default=["office", "hall"])
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "bench"))
    ap.add_argument("--budgets", default="1024,4096,16384,65536")
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--size", type=int, default=32)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    budgets = [int(b) for b in args.budgets.split(",")]
    for name in args.models:
        write(name, measure(name, budgets, args.points, args.size, args.out), args.out)


if __name__ == "__main__":
    main()
