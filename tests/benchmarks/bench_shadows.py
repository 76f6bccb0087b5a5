"""Shadow boundaries: the Ward room divided by partitions, ours against the references.

    python tests/benchmarks/bench_shadows.py --out build/bench STEM...   # make bench-shadows

Each STEM is a scene of samples/wardroom/partitions.py (STEM.poly, .sc,
.circuit, .points and STEM.reference.jsonl, Mitsuba 3 at the same points:
make shadows-reference remakes them). For each scene, radiosity runs at each
--accuracy preset and at the default without refinement (--refine 0), each
timed as a command; the display's value at every point (the vertex colours
interpolated over the patch that holds it) is compared with the reference.
OUT/shadows.md tabulates, per scene and setting, the time, the patches, and
the maximum and RMS relative error and the points off by more than 5%, over
all the points and over the rows across the shadow edges alone; OUT/shadows.png
plots the light along each scene's first row across a shadow edge, the
reference beside the default with and without refinement.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

from formats import patch  # noqa: E402
from samples.wardroom import partitions  # noqa: E402
from walklib import cli  # noqa: E402
from walklib.measure import timing, ward  # noqa: E402
from walklib.measure.output import save, table  # noqa: E402

SETTINGS = [("draft", []), ("default", []), ("fine", []), ("default", ["--refine", "0"])]


def run(stem: str, preset: str, extra: list[str], out: str, seed: int) -> tuple[dict, patch.PatchFile]:
    tag = f"{preset}{'.unrefined' if extra else ''}"
    path = os.path.join(out, f"{os.path.basename(stem)}.{tag}.1.patch")
    argv = timing.stage_argv("radiosity", stem + ".poly", stem + ".sc", stem + ".circuit",
                             "--accuracy", preset, "--seed", str(seed), *extra, "-o", path)
    done = timing.run(argv)
    if done.status != 0:
        raise cli.StageError(f"radiosity {' '.join(argv[4:])}: {done.stderr.strip()}")
    return {"setting": f"--accuracy {preset} {' '.join(extra)}".strip(),
            "seconds": done.seconds, "cpu": done.cpu_seconds}, patch.read(path)


def errors(values: np.ndarray, ref: np.ndarray, rows: np.ndarray) -> dict:
    rel = np.max(np.abs(values - ref) / ref, axis=1)
    return {"max": float(rel.max()), "rms": float(math.sqrt(np.mean(rel ** 2))),
            "over": int((rel > 0.05).sum()), "row_max": float(rel[rows].max()),
            "row_over": int((rel[rows] > 0.05).sum()), "rel": rel}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stems", nargs="+", metavar="STEM")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    unknown = [s for s in args.stems if os.path.basename(s) not in partitions.SCENES]
    if unknown:
        ap.error(f"{unknown[0]}: not a scene of samples/wardroom/partitions.py "
                 f"({', '.join(partitions.SCENES)})")
    os.makedirs(args.out, exist_ok=True)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(4.2 * len(args.stems), 3.6))
    axes = fig.subplots(1, len(args.stems), squeeze=False)[0]
    body = []
    for ax, stem in zip(axes, args.stems):
        name = os.path.basename(stem)
        scene = partitions.SCENES[name]
        ref = ward.read_reference(stem + ".reference.jsonl")
        model = ward.measure_radiosity.load(stem)
        pf, scf, _ = model
        per_row = int(round(partitions.ROW_LENGTH / partitions.ROW_STEP)) + 1
        rows = np.arange(len(ref.sites) - per_row * len(scene.rows), len(ref.sites))
        first = rows[:per_row]
        along = np.array([np.linalg.norm(ref.sites[i].position - ref.sites[first[0]].position)
                          for i in first])
        ax.plot(along, ref.irradiance[first, 0], "k-", lw=2, label="Mitsuba 3 reference")
        for preset, extra in SETTINGS:
            timed, pfile = run(stem, preset, extra, args.out, args.seed)
            display, _, rho = ward.values_at(pfile, pf, scf, ref.sites)
            e = errors(display / rho, ref.irradiance, rows)
            body.append([name, timed["setting"], timed["seconds"], timed["cpu"],
                         pfile.counts["patches"], e["max"], e["rms"], e["over"],
                         e["row_max"], e["row_over"]])
            if preset == "default":
                ax.plot(along, (display / rho)[first, 0], "o-" if not extra else "x--", ms=3,
                        label=f"ours, {timed['setting']}")
            print(f"{name} {timed['setting']}: max {e['max']:.1%}, rms {e['rms']:.2%}, "
                  f"{e['over']} points over 5%, {timed['cpu']:.1f} s CPU", file=sys.stderr)
        p, q = scene.rows[0][0], scene.rows[0][1]
        ax.set_title(f"{name}: {tuple(round(v, 2) for v in p)} to "
                     f"{tuple(round(v, 2) for v in q)}", fontsize=8)
        ax.set_xlabel("along the row (m)")
        ax.set_ylabel("irradiance (lx)")
        ax.legend(fontsize=7)
    noise = {os.path.basename(s): ward.read_reference(s + ".reference.jsonl").header["noise"]
             for s in args.stems}
    text = ("# Shadow boundaries: the Ward room divided by partitions\n\n"
            "Scenes of samples/wardroom/partitions.py against their Mitsuba 3 references "
            "(131,072 samples a point; noise from two halves, RMS: " +
            ", ".join(f"{k} {v['halves_rms']:.2%}" for k, v in noise.items()) + "). "
            "Errors are of irradiance, relative, of what the display shows at each point; "
            "'rows' are the points every 5 cm across the shadow edges. Times are the "
            "radiosity command's, wall and CPU.\n\n")
    text += table(["scene", "setting", "wall s", "cpu s", "patches", "max", "rms",
                   "points > 5%", "rows max", "rows > 5%"], body)
    text += "\n![the light across a shadow edge](shadows.png)\n"
    save(args.out, "shadows", text, fig)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
