"""Import throughput of the DXF front end: faces per second and peak memory.

Runs `dxf2poly` as a program on each DXF given (the samples, a generated
200,000-face model, the shared models), each in its own process so that the
peak resident memory is that run's alone, and prints one table row per file:
DXF entities read, polygons written, wall time, polygons per second, peak
memory. The command's start-up (interpreter and imports, measured on
`dxf2poly --help`) is shown once and included in every time. Each file
is imported twice with a fresh parse cache ($WALK_CACHE, walklib/dxf/cache.py):
the first run parses the DXF and keeps the drawing, the second (as dxf2sc,
dxf2circuit and dxf2template would) loads it. Times are CPU seconds (user
plus system, the figure to read on a shared machine) with the wall time
beside; polygons a second are by CPU time. The CPU time ezdxf's reader
alone takes for the file (in this process, the cycle collector paused as
the stage pauses it) and its share of the first run's are shown beside them,
and the CPU time of reading the written .poly back (formats/poly.py, as
dxf2sc, dxf2circuit and partition do). The load average before and after
is printed with the table. Writes the table as Markdown and a bar plot to
--out.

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
    """CPU seconds of ezdxf's reader alone on the file, in this process."""
    from walklib import cli
    from walklib.dxf import dxfscene, gcpause
    inp = cli.read_input(path)
    t0 = time.process_time()
    with gcpause.paused():
        try:
            dxfscene._load(inp, None)
        except cli.StageError:
            pass
    return time.process_time() - t0


def poly_read_seconds(path: str) -> float:
    """CPU seconds of reading a .poly file back, in this process."""
    from formats import poly
    t0 = time.process_time()
    poly.read(path)
    return time.process_time() - t0


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dxf", nargs="+")
    ap.add_argument("--out", default="build/bench")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    load_before = load_average()
    startup = run(stage_argv("dxf2poly", "--help")).cpu_seconds
    rows = []
    for path in args.dxf:
        out_poly = os.path.join(args.out, os.path.basename(path)[:-4] + ".poly")
        with tempfile.TemporaryDirectory(prefix="bench-import-") as cache:
            os.environ["WALK_CACHE"] = cache        # the children's parse cache, empty
            done = run(stage_argv("dxf2poly", path, "-o", out_poly))
            again = run(stage_argv("dxf2poly", path, "-o", out_poly))
            del os.environ["WALK_CACHE"]
        polys, read_back = 0, 0.0
        if done.status == 0:
            with open(out_poly, "rb") as f:
                polys = sum(1 for _ in f) - 1
            read_back = poly_read_seconds(out_poly)
        parse = ezdxf_seconds(path)
        rows.append(dict(
            file=os.path.relpath(path, ROOT), entities=count_entities(path), polys=polys,
            cpu=done.cpu_seconds, wall=done.seconds, again_cpu=again.cpu_seconds,
            again_wall=again.seconds, parse=parse, read=read_back, mib=done.megabytes,
            status=done.status))
    load_after = load_average()

    head = ("| file | entities | polygons | CPU s (wall s) | polygons/s | cached CPU s (wall s) "
            "| cached polygons/s | ezdxf read CPU s | ezdxf share | .poly read CPU s "
            "| peak MiB | exit |\n"
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    lines = [head]
    for r in rows:
        rate = r["polys"] / r["cpu"] if r["cpu"] > 0 else 0.0
        again_rate = r["polys"] / r["again_cpu"] if r["again_cpu"] > 0 else 0.0
        share = r["parse"] / r["cpu"] if r["cpu"] > 0 else 0.0
        r["rate"] = rate
        lines.append(f"| {r['file']} | {r['entities']} | {r['polys']} | {r['cpu']:.2f} "
                     f"({r['wall']:.2f}) | {rate:,.0f} | {r['again_cpu']:.2f} "
                     f"({r['again_wall']:.2f}) | {again_rate:,.0f} | {r['parse']:.2f} | "
                     f"{100 * share:.0f}% | {r['read']:.2f} | {r['mib']:.0f} | {r['status']} |")
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    text = (f"dxf2poly import throughput on {machine}, load average {load_before} before "
            f"and {load_after} after\n"
            f"(start-up of the command alone: {startup:.2f} CPU s, included in each time)\n\n"
            + "\n".join(lines) + "\n")
    sys.stdout.write(text)

    fig = Figure(figsize=(8, 0.5 + 0.45 * len(rows)))
    ax = fig.subplots()
    names = [os.path.basename(r["file"]) for r in rows]
    ax.barh(names, [r["rate"] for r in rows], color="#4a7ab0")
    for i, r in enumerate(rows):
        ax.text(r["rate"], i, f" {r['polys']:,} polys, {r['cpu']:.1f} CPU s "
                f"({r['again_cpu']:.1f} s cached), {r['mib']:.0f} MiB", va="center", fontsize=8)
    ax.set_xlabel("polygons written per CPU second (dxf2poly, whole command)")
    ax.invert_yaxis()
    ax.set_title(f"DXF import throughput ({machine})", fontsize=9)
    save(args.out, "import", text, fig)
    print(f"bench_import: wrote {args.out}/import.md and {args.out}/import.png", file=sys.stderr)
    return 0 if all(r["status"] in (0, 3) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
