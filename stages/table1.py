"""NAME
    table1 - print the paper's Table 1 (cells, PVS sizes, speedups) for models

SYNOPSIS
    table1 MODEL.cell...
    table1 --run MODEL.poly [--sc MODEL.sc] [--methods LIST] [--samples N]

DESCRIPTION
    table1 prints, as a Markdown table, the figures of Table 1 of Airey,
    Rohlf and Brooks (1990) for each .cell file or each run: the model's
    polygons, its cells, the PVS polygons per cell (average and maximum)
    and the speedup (average and minimum), where a cell's speedup is the
    model's polygons over its PVS polygons, as the paper computes it; then
    the preprocessing time and peak memory.

    Given .cell files, table1 reads them: the time is the sum of the cells'
    time_ms (written by cells --timings), the memory is not known ("-").

    With --run, table1 runs partition and then cells for each method as
    child processes, in a temporary folder, and times them itself: the time
    is partition's plus cells' wall time, the memory the larger of the two
    peak resident sizes (from os.wait4; with --jobs, that of the largest
    process, not their sum). A failing child stops table1 with
    its message.

OPTIONS

FILES
    .cell files (schemas/cell.md) from cells; .poly and .sc files for --run.

EXAMPLES
    table1 office.cell office.s.cell hall.cell
    table1 --run samples/office/office.poly --sc samples/office/office.sc
    table1 --run office.poly --methods sampling --samples 4096 --partition-flags="--min-cell-size 0.1"

SEE ALSO
    cells(1), partition(1), pvscheck(1), walkinfo(1)
"""
from __future__ import annotations

import os
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from formats import cell, jsonl
from walklib import cli

PROG = "table1"

OPTIONS = [
    cli.Opt("cells", nargs="*", metavar="MODEL.cell", help="The .cell files to tabulate."),
    cli.Opt("--run", metavar="MODEL.poly",
            help="Run partition and cells on this model for each method and time them."),
    cli.Opt("--sc", metavar="FILE", help="Surface attributes for --run."),
    cli.Opt("--methods", default="conservative,sampling", metavar="LIST",
            help="Comma-separated methods for --run."),
    cli.Opt("--samples", type=int, metavar="N", help="cells --samples for --run."),
    cli.Opt("--jobs", type=int, default=1, metavar="N",
            help="cells --jobs for --run: processes that share the cells."),
    cli.Opt("--partition-flags", default="", metavar="FLAGS",
            help="Further options for partition under --run, as one string."),
]

COLUMNS = ["model", "method", "polygons", "cells", "PVS avg", "PVS max",
           "speedup avg", "speedup min", "time (s)", "memory (MB)"]


@dataclass
class Row:
    """One line of Table 1; seconds and megabytes are None when not measured."""

    model: str
    method: str
    polygons: int
    cells: int
    pvs_avg: float
    pvs_max: int
    speedup_avg: float
    speedup_min: float
    seconds: float | None = None
    megabytes: float | None = None

    def cells_text(self) -> list[str]:
        def opt(x, fmt):
            return "-" if x is None else format(x, fmt)
        return [self.model, self.method, str(self.polygons), str(self.cells),
                f"{self.pvs_avg:.1f}", str(self.pvs_max), f"{self.speedup_avg:.2f}",
                f"{self.speedup_min:.2f}", opt(self.seconds, ".2f"), opt(self.megabytes, ".0f")]


def row_of(cf: cell.CellFile, model: str) -> Row:
    """Table 1's figures of one .cell file."""
    sizes = np.array([len(c.pvs) for c in cf.cells])
    speed = cell.speedups(cf)
    times = [c.stats["time_ms"] for c in cf.cells if c.stats and "time_ms" in c.stats]
    return Row(model, cf.method, cf.n_polygons, len(cf.cells),
               float(sizes.mean()) if len(sizes) else 0.0,
               int(sizes.max()) if len(sizes) else 0,
               float(speed.mean()) if len(speed) else 0.0,
               float(speed.min()) if len(speed) else 0.0,
               sum(times) / 1000 if times else None)


def markdown(rows: list[Row]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |",
             "|" + "|".join("---" if i < 2 else "---:" for i in range(len(COLUMNS))) + "|"]
    lines += ["| " + " | ".join(r.cells_text()) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def timed(argv: list[str], out_path: str) -> tuple[float, float]:
    """Run a stage as a child writing out_path: (wall seconds, peak resident MB)."""
    t0 = time.perf_counter()
    with open(out_path, "wb") as out:
        child = subprocess.Popen(argv, stdout=out, stderr=subprocess.PIPE)
        err = child.stderr.read()
        _, status, usage = os.wait4(child.pid, 0)
    seconds = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        message = err.decode(errors="replace").strip().splitlines()
        raise cli.StageError(f"{' '.join(argv[2:4])} failed: "
                             f"{message[-1] if message else 'no message'}")
    return seconds, usage.ru_maxrss / 1024.0


def run_model(poly_path: str, sc_path: str | None, methods: list[str], samples: int | None,
              partition_flags: str, msgs: cli.Messages, jobs: int = 1) -> list[Row]:
    """Partition the model and find its PVSs by each method, timing every step."""
    rows = []
    model = os.path.splitext(os.path.basename(poly_path))[0]
    sc_args = ["--sc", sc_path] if sc_path else []
    with tempfile.TemporaryDirectory() as tmp:
        part_path = os.path.join(tmp, "model.partition")
        part_s, part_mb = timed([sys.executable, "-m", "stages.partition", "-q", poly_path,
                                 *sc_args, *shlex.split(partition_flags)], part_path)
        msgs.info(f"{model}: partition {part_s:.2f} s")
        for method in methods:
            cell_path = os.path.join(tmp, f"{method}.cell")
            extra = ["--samples", str(samples)] if samples is not None else []
            s, mb = timed([sys.executable, "-m", "stages.cells", "-q", part_path, poly_path,
                           *sc_args, "--method", method, "--jobs", str(jobs), *extra],
                          cell_path)
            msgs.info(f"{model}: cells --method {method} {s:.2f} s")
            row = row_of(cell.read(cell_path), model)
            row.seconds, row.megabytes = part_s + s, max(part_mb, mb)
            rows.append(row)
    return rows


def _work(args, msgs: cli.Messages):
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m not in cell.METHODS]
    if unknown:
        raise cli.StageError(f"--methods: unknown method {unknown[0]!r}", cli.EXIT_USAGE)
    rows: list[Row] = []
    for name in args.cells:
        data = cli.read_input(name)
        try:
            cf = cell.read(data.data, data.name)
        except jsonl.FormatError as exc:
            raise cli.StageError(str(exc)) from None
        rows.append(row_of(cf, os.path.splitext(os.path.basename(name))[0]))
    if args.run:
        cli.read_input(args.run)
        if args.jobs < 1:
            raise cli.StageError(f"--jobs {args.jobs}: must be at least 1", cli.EXIT_USAGE)
        rows += run_model(args.run, args.sc, methods, args.samples, args.partition_flags, msgs,
                          args.jobs)
    if not rows:
        raise cli.StageError("give .cell files or --run MODEL.poly", cli.EXIT_USAGE)
    cli.write_output("-", markdown(rows).encode())


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
