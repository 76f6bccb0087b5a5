"""Every sample and shared 3D model walked from its DXF with no hand-made files.

For each model, its inputs are copied into a folder of its own under
--out/walks/NAME/ (a shared model: its DXF alone; a sample: the DXF and the
viewer path, luminaire schedule and surface map its generator writes, as a
user of the sample has them) and `make JOBS=N NAME.walk` is run there from
scratch. Reported per model: which lighting was chosen and why
(dxf2circuit's own lines), circuits and emitters by kind, exit status, wall
time and peak memory of the whole make, frames, and the shares of
near-black and saturated pixels in them (walklib.measure.walks). Prints the
table, writes it as Markdown (walks.md) and one frame of each model side by
side (walks.png) to --out. A building information model (MODEL.ifc) is
walked from the IFC (make runs ifc2dxf). A 2D plan, which dxf2poly refuses naming
plan2dxf, is walked as the 3D model plan2dxf makes of it (NAME.3d.walk).

    python tests/benchmarks/bench_walks.py --out build/bench \\
        samples/threeroom/threeroom.dxf ... ../shared/models/*/*.dxf
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys

from walklib.measure import walks
from walklib.measure.output import save, table
from walklib.measure.timing import run

# Files of a sample that its generator writes beside the DXF: a user has them
SAMPLE_INPUTS = ("path", "lum", "scmap")
PLAN_HINT = "plan2dxf"      # dxf2poly's refusal of a 2D plan names the stage that builds it


def prepare(dxf: str, folder: str) -> str:
    """Copy a model's inputs into folder (emptied first); the stem to make there.
    A building information model (.ifc) is copied as it is: make turns it into
    the DXF (ifc2dxf)."""
    name, ext = os.path.splitext(os.path.basename(dxf))
    shutil.rmtree(folder, ignore_errors=True)
    os.makedirs(folder)
    stem = os.path.join(folder, name)
    shutil.copyfile(os.path.realpath(dxf), stem + (ext if ext == ".ifc" else ".dxf"))
    if os.path.realpath(os.path.dirname(dxf)).startswith(os.path.realpath("samples")):
        for ext in SAMPLE_INPUTS:
            own = os.path.splitext(dxf)[0] + "." + ext
            if os.path.exists(own):
                shutil.copyfile(own, stem + "." + ext)
    return stem


def make(target: str, jobs: int, log_path: str):
    """Run make for target, stdout and stderr into log_path: (timing.Run, the log)."""
    with open(log_path, "wb") as log:
        result = run(["make", "--no-print-directory", f"JOBS={jobs}", target], stdout=log)
    with open(log_path, "ab") as log:
        log.write(result.stderr.encode())
    with open(log_path, encoding="utf-8", errors="replace") as f:
        return result, f.read()


def walk_one(dxf: str, out: str, jobs: int) -> walks.Walk:
    name = os.path.splitext(os.path.basename(dxf))[0]
    if name == "plan":     # a shared model's folder names it
        name = os.path.basename(os.path.dirname(dxf))
    stem = prepare(dxf, os.path.join(out, "walks", name))
    if name != os.path.basename(stem):
        for ext in (".dxf", ".ifc"):
            if os.path.exists(stem + ext):
                os.rename(stem + ext, os.path.join(os.path.dirname(stem), name + ext))
        stem = os.path.join(os.path.dirname(stem), name)
    result, text = make(stem + ".walk", jobs, stem + ".log")
    if result.status != 0 and PLAN_HINT in text:
        # A 2D plan: dxf2poly refuses it and names plan2dxf; walk the 3D model it makes
        result, text = make(stem + ".3d.walk", jobs, stem + ".log")
        stem, name = stem + ".3d", name + " (plan)"
    w = walks.Walk(name, result.status, result.seconds, result.megabytes, walks.choices(text))
    if os.path.exists(stem + ".repaired.circuit"):
        w.circuits, w.emitters = walks.emitter_kinds(stem + ".repaired.circuit")
    w.frames, w.near_black, w.saturated, w.sample_frame = walks.frame_shares(
        stem + ".repaired.frames")
    return w


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", metavar="MODEL.dxf|MODEL.ifc")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    done = []
    for dxf in args.models:
        print(f"bench_walks: {dxf} ...", file=sys.stderr, flush=True)
        w = walk_one(dxf, args.out, args.jobs)
        print(f"bench_walks: {w.name}: exit {w.status} in {w.seconds:.0f} s, {w.frames} frames, "
              f"near-black {100 * w.near_black:.2f}%, saturated {100 * w.saturated:.2f}%",
              file=sys.stderr, flush=True)
        done.append(w)
    rows = [[w.name, w.lighting(), w.status, f"{w.seconds:.0f}", f"{w.megabytes:.0f}",
             w.frames, f"{100 * w.near_black:.2f}", f"{100 * w.saturated:.2f}"] for w in done]
    shown = [w for w in done if w.frames]
    mean = (f"mean over {len(shown)} walks with frames: near-black "
            f"{100 * sum(w.near_black for w in shown) / max(1, len(shown)):.2f}%, saturated "
            f"{100 * sum(w.saturated for w in shown) / max(1, len(shown)):.2f}%\n")
    text = (f"Walks from the DXF alone, `make JOBS={args.jobs} NAME.walk` on {platform.node()} "
            f"({os.cpu_count()} cores)\n\n"
            + table(["model", "lighting (and why)", "exit", "s", "peak MB", "frames",
                     "near-black %", "saturated %"], rows) + "\n" + mean)
    sys.stdout.write(text)
    save(args.out, "walks", text, walks.contact_sheet(done))
    return 0 if all(w.status == 0 for w in done) else 1


if __name__ == "__main__":
    sys.exit(main())
