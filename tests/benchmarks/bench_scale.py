"""How each stage's time and memory grow with the model (make bench-scale).

    python tests/benchmarks/bench_scale.py --out build/bench/scale --sizes 10000,100000

Generates each --buildings kind (samples/synthetic's grid of rooms, the
office made larger: walklib/measure/scale.py) at each size (polygons asked
of the generator), runs the chain on it stage by stage, each stage a process
of its own, and writes scale.md (a table per building of wall time and peak
memory per stage and size, with the fitted exponent of each: time ~ n^k)
and scale.png (the log-log plots) into --out; the tables are printed too. A
stage that fails or takes more than --timeout seconds of CPU stops that
size's chain there. The measurements go to scale.json too; --join A.json
B.json ... writes the tables and plots of earlier runs together, running
nothing.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys

from walklib.measure import scale
from walklib.measure.output import save


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/bench/scale")
    ap.add_argument("--sizes", default="10000,100000",
                    help="polygon counts, comma-separated (1000000 takes hours)")
    ap.add_argument("--jobs", type=int, default=1, help="--jobs of cells and radiosity")
    ap.add_argument("--timeout", type=float, default=0,
                    help="CPU seconds a stage may take before the size's chain stops (0: no limit)")
    ap.add_argument("--frames", type=int, default=8, help="frames render draws")
    ap.add_argument("--buildings", default="synthetic,office",
                    help=f"which of {', '.join(scale.BUILDINGS)}, comma-separated")
    ap.add_argument("--join", nargs="+", metavar="JSON",
                    help="join the scale.json of earlier runs instead of measuring")
    args = ap.parse_args()
    sizes = [int(float(x)) for x in args.sizes.split(",") if x.strip()]
    os.makedirs(args.out, exist_ok=True)
    if args.join:
        texts = []
        for name in args.join:
            with open(name, encoding="utf-8") as f:
                texts.append(f.read())
        return report(args, scale.load(texts))
    buildings = [b for b in args.buildings.split(",") if b.strip()]
    unknown = set(buildings) - set(scale.BUILDINGS)
    if unknown:
        ap.error(f"--buildings: no {', '.join(sorted(unknown))}")
    results = {b: [scale.measure(n, os.path.join(args.out, f"{b}-{n}"), args.jobs,
                                 args.timeout or None, args.frames, building=b)
                   for n in sizes] for b in buildings}
    return report(args, results)


def report(args, results) -> int:
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, Python "
               f"{platform.python_version()}, load average "
               f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} at the end")
    text = (f"The chain stage by stage (one process a stage, --jobs {args.jobs}), on "
            f"{machine}; wall time (CPU time of the stage's process) and peak memory; "
            f"exponents fitted to CPU time ~ n^k and memory ~ n^k over the sizes\n")
    for b, res in results.items():
        text += f"\n{b}:\n\n" + scale.table(res)
    sys.stdout.write(text)
    save(args.out, "scale", text, scale.plot(results))
    with open(os.path.join(args.out, "scale.json"), "w", encoding="utf-8") as f:
        f.write(scale.dump(results))
    print(f"bench_scale: wrote {args.out}/scale.md and {args.out}/scale.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
