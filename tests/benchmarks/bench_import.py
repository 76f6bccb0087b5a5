"""Import throughput of the DXF front end: faces per second and peak memory.

Runs `dxf2poly` as a program on each DXF given (the samples, a generated
200,000-face model, the shared models), each in its own process so that the
peak resident memory is that run's alone, and prints one table row per file:
DXF entities read, polygons written, wall time, polygons per second, peak
memory. The command's start-up (interpreter and imports, measured on
`dxf2poly --help`) is shown once and included in every wall time. Each file
is imported twice with a fresh parse cache ($WALK_CACHE, walklib/dxf/cache.py):
the first run parses the DXF and keeps the drawing, the second (as dxf2sc,
dxf2circuit and dxf2template would) loads it; the time ezdxf's reader alone
takes for the file (in this process) and its share of the first run are
shown beside them. Writes the table as Markdown and a bar plot to --out.

    python tests/benchmarks/bench_import.py --out build/bench samples/*/*.dxf
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time

from matplotlib.figure import Figure

from walklib.measure.output import save
from walklib.measure.timing import run, stage_argv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def count_entities(path: str) -> int:
    """Entities in the ENTITIES section and the blocks (group code 0 lines)."""
    n = 0
    with open(path, "rb") as f:
        prev = b""
        for line in f:
            if prev.strip() == b"0" and line.strip() not in (b"SECTION", b"ENDSEC", b"EOF",
                                                                b"TABLE", b"ENDTAB", b"BLOCK",
                                                                b"ENDBLK", b"SEQEND", b"VERTEX"):
                n += 1
            prev = line
    return n


def ezdxf_seconds(path: str) -> float:
    """Wall seconds of ezdxf's reader alone on the file, in this process."""
    from walklib import cli
    from walklib.dxf import dxfscene
    inp = cli.read_input(path)
    t0 = time.perf_counter()
    try:
        dxfscene._load(inp, None)
    except cli.StageError:
        pass
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dxf", nargs="+")
    ap.add_argument("--out", default="build/bench")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    startup = run(stage_argv("dxf2poly", "--help")).seconds
    rows = []
    for path in args.dxf:
        out_poly = os.path.join(args.out, os.path.basename(path)[:-4] + ".poly")
        with tempfile.TemporaryDirectory(prefix="bench-import-") as cache:
            os.environ["WALK_CACHE"] = cache        # the children's parse cache, empty
            done = run(stage_argv("dxf2poly", path, "-o", out_poly))
            again = run(stage_argv("dxf2poly", path, "-o", out_poly))
            del os.environ["WALK_CACHE"]
        polys = 0
        if done.status == 0:
            with open(out_poly, "rb") as f:
                polys = sum(1 for _ in f) - 1
        parse = ezdxf_seconds(path)
        rows.append((os.path.relpath(path, ROOT), count_entities(path), polys, done.seconds,
                     polys / done.seconds if done.seconds > 0 else 0.0, done.megabytes,
                     done.status, again.seconds,
                     polys / again.seconds if again.seconds > 0 else 0.0, parse,
                     parse / done.seconds if done.seconds > 0 else 0.0))

    head = ("| file | entities | polygons | wall s | polygons/s | cached wall s | cached "
            "polygons/s | ezdxf read s | ezdxf share | peak MiB | exit |\n"
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    lines = [head]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.2f} | {r[4]:,.0f} | {r[7]:.2f} | "
                     f"{r[8]:,.0f} | {r[9]:.2f} | {100 * r[10]:.0f}% | {r[5]:.0f} | {r[6]} |")
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    text = (f"dxf2poly import throughput on {machine}\n"
            f"(start-up of the command alone: {startup:.2f} s, included in each wall time)\n\n"
            + "\n".join(lines) + "\n")
    sys.stdout.write(text)

    fig = Figure(figsize=(8, 0.5 + 0.45 * len(rows)))
    ax = fig.subplots()
    names = [os.path.basename(r[0]) for r in rows]
    ax.barh(names, [r[4] for r in rows], color="#4a7ab0")
    for i, r in enumerate(rows):
        ax.text(r[4], i, f" {r[2]:,} polys, {r[3]:.1f} s ({r[7]:.1f} s cached), {r[5]:.0f} MiB",
                va="center", fontsize=8)
    ax.set_xlabel("polygons written per second (dxf2poly, whole command)")
    ax.invert_yaxis()
    ax.set_title(f"DXF import throughput ({machine})", fontsize=9)
    save(args.out, "import", text, fig)
    print(f"bench_import: wrote {args.out}/import.md and {args.out}/import.png", file=sys.stderr)
    return 0 if all(r[6] in (0, 3) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
