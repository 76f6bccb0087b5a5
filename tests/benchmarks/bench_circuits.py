"""Many circuits: one radiosity pass for all of them against Radiance one circuit at a time.

    python tests/benchmarks/bench_circuits.py --model samples/office/office.repaired \\
        --out build/bench [--circuits N] [--points 400]          # make bench-circuits

Radiosity is linear in the emitters, so radiosity solves every light
circuit of a model in one pass (the same rays carry every circuit's power,
walklib/lighting/shoot.py) and a viewer mixes them by their levels.
Radiance computes a circuit's light at a time: to dim circuits apart it must
run once per circuit. This bench times both on the same model (MODEL.poly,
.sc, .circuit and .cell, as the Makefile builds them):

- ours: `radiosity --accuracy default --pvs MODEL.cell`, every circuit,
  every vertex of the model, timed as a command;
- Radiance 6 (pyradiance's binaries): for each of the first --circuits
  circuits with emitters (0: all), the model with that circuit's emitters
  alone (walklib/lighting/radiance_scene.py), `rtrace -I` at --points
  points drawn (seeded) from the centres of a 1.5 m grid on every
  polygon's front, timed per circuit.

It writes OUT/circuits.md: per circuit Radiance's seconds and how far ours
and Radiance's differ at the points that circuit lights (the RMS and the
median of the relative difference of irradiance where Radiance's is at
least a tenth of its mean over the points), then the totals, Radiance's
summed over the circuits it ran and, where it ran fewer than all,
extrapolated from their mean. The difference is not an error of either:
the Radiance scene treats glass as opaque and one-sided backs as
reflecting (its counts say how many), and its irradiance cache has its own
error; it shows that the two compute the same light.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

from formats import patch  # noqa: E402
from walklib import cli  # noqa: E402
from walklib.lighting import radiance_scene  # noqa: E402
from walklib.measure import radiosity as measure_radiosity  # noqa: E402
from walklib.measure import timing, ward  # noqa: E402
from walklib.measure.output import table  # noqa: E402

RADIANCE = "-ab 5 -aa 0.15 -ar 64 -ad 512 -as 128"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=os.path.join(ROOT, "samples/office/office.repaired"),
                    help="STEM of STEM.poly, .sc, .circuit and .cell")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--circuits", type=int, default=0,
                    help="Radiance runs for the first N circuits with emitters (0: all)")
    ap.add_argument("--points", type=int, default=400)
    ap.add_argument("--radiance", default=RADIANCE, help="rtrace options")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    stem = args.model
    pf, scf, cf = model = measure_radiosity.load(stem)
    sites = ward.grid_sites(model, 1.5)
    rng = np.random.default_rng(args.seed)
    sites = [sites[i] for i in sorted(rng.choice(len(sites), min(args.points, len(sites)),
                                                 replace=False))]
    position = np.array([s.position for s in sites])
    normal = np.array([s.normal for s in sites])
    # Ours: every circuit at once
    path = os.path.join(args.out, f"{os.path.basename(stem)}.circuits.1.patch")
    done = timing.run(timing.stage_argv("radiosity", "--pvs", stem + ".cell", stem + ".poly",
                                        stem + ".sc", stem + ".circuit", "-o", path))
    if done.status != 0:
        raise cli.StageError(f"radiosity: {done.stderr.strip()}")
    pfile = patch.read(path)
    display, _, rho = ward.values_at(pfile, pf, scf, sites, circuit=None)
    ours = display / np.maximum(rho, 1e-300)[:, None, :]          # irradiance (m, k, 3)
    column = {c["id"]: k for k, c in enumerate(pfile.circuits)}
    lit = [c for c in cf.circuits if cf.emitters_of(c.id)]
    run = lit if args.circuits <= 0 else lit[:args.circuits]
    body, total, counts = [], 0.0, {}
    for c in run:
        scene = radiance_scene.RadianceScene(pf, scf, cf, c.id)
        counts = scene.counts
        values, seconds, cpu = scene.irradiance(position, normal, args.radiance.split())
        total += seconds
        theirs = values.mean(axis=1)
        mine = ours[:, column[c.id]].mean(axis=1)
        bright = theirs >= 0.1 * theirs.mean() if theirs.any() else theirs > 0
        rel = np.abs(mine[bright] - theirs[bright]) / theirs[bright]
        body.append([c.name, int(bright.sum()), seconds, cpu,
                     float(math.sqrt(np.mean(rel ** 2))) if len(rel) else math.nan,
                     float(np.median(rel)) if len(rel) else math.nan])
        print(f"{c.name}: Radiance {seconds:.1f} s, {int(bright.sum())} points lit, "
              f"RMS difference {body[-1][4]:.1%}", file=sys.stderr)
    whole = total / max(len(run), 1) * len(lit)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, load average " + \
        " ".join(f"{x:.2f}" for x in os.getloadavg())
    text = (f"# Many circuits: {os.path.basename(stem)}, {len(pf.polygons)} polygons, "
            f"{len(lit)} circuits with emitters\n\n"
            f"On {machine}. Ours: `radiosity --accuracy default --pvs` for every circuit at "
            f"every vertex ({pfile.counts['patches']} patches) in one pass: "
            f"**{done.seconds:.1f} s wall, {done.cpu_seconds:.1f} s CPU**. Radiance 6 "
            f"`rtrace -I {args.radiance}` at {len(sites)} points, one run per circuit, for "
            f"{len(run)} of the {len(lit)} circuits: {total:.1f} s"
            + (f", so about **{whole:.0f} s for all {len(lit)}** at their mean"
               if len(run) < len(lit) else f" (**{total:.0f} s for all**)")
            + f". The Radiance scene's approximations: {counts or 'none'}.\n\n")
    text += table(["circuit", "points lit", "Radiance wall s", "Radiance CPU s",
                   "RMS difference", "median difference"], body)
    with open(os.path.join(args.out, "circuits.md"), "w", encoding="utf-8") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
