"""NAME
    cells - find each cell's portals and potentially visible set

SYNOPSIS
    cells MODEL.partition MODEL.poly [--sc MODEL.sc] [--method METHOD]
          [--samples N] [--seed S] [--cells FIRST:LAST] [--leaks LEAKS.path]
          [--crack-width METRES] [-o MODEL.cell]
    cells --merge SHARD.cell... [-o MODEL.cell]

DESCRIPTION
    cells takes the cells of a partition (its leaves, axis-aligned boxes)
    and the polygons of the model and writes, for every cell, its box, its
    portals, the polygons that meet it and the set of polygons potentially
    visible from anywhere inside it (PVS), as Airey, Rohlf and Brooks
    (1990) describe: the display of a walkthrough then draws only the PVS
    of the cell the viewer stands in.

    Portals. Each face of a cell's box is cut by the faces of the cells
    across it; each piece, less the union of the opaque polygons lying in
    its plane, is a portal to that neighbour, an exact polygon set (outer
    loops counter-clockwise seen from outside the cell). A door drawn over
    its wall is covered by the wall; glass (an .sc surface that is not
    opaque) covers nothing. Without --sc every polygon is opaque.

    Leaks. A hole in a face on the model's bounding box leads outside; a
    piece of a portal too thin for a disc of --crack-width (5 cm) across it,
    in a face that walls close for more than half its area, is a crack
    between two cells that the partition meant to separate: a wall that
    stops short of the ceiling, a gap where a wall meets another. Both are
    reported on stderr with the cells, the face and a point in the
    opening (a crack also with its width, the largest disc inside it);
    the first five of each kind are named and the rest counted. --leaks
    writes them all as a viewer path (schemas/path.md, named "leaks"),
    the walkthrough's leak file: for each opening in turn, outside
    openings first, a key with the eye 1.5 m (at most half the cell's
    depth) inside the opening's cell looking at the point in the opening,
    held for 2 s, then 1 s to the next. render plays it; walkinfo lists
    its keys, whose eye and look_at locate the openings in the order of
    the stderr lines. With no openings the path has no records.

    Methods. Both see through portals only, and both put the polygons that
    meet a cell in its PVS.
      sampling      the paper's point sampling: rays from stratified points
                    on each portal, uniform over the outward hemisphere; the
                    first polygon met is visible (glass is seen through).
                    Adaptive: a portal whose rays found new polygons casts
                    twice as many in the next round, up to --samples rays
                    per cell. Aggressive: it may miss polygons. A sealed
                    cell casts no rays.
      conservative  portal sequences (Teller and Sequin 1991): from each
                    portal, depth first through the cells beyond, every
                    further portal clipped to the anti-penumbra of the
                    source portal and the portal before, and the source
                    portal narrowed to the part that sees the clipped
                    portal through the one before; a polygon of a cell
                    reached is kept unless one separating plane has it
                    wholly on the hidden side, or occluders inside the
                    cell hide it from all of the portal the sequence
                    entered by, or from all of the part of the source
                    portal it started from (an occluder hides a portal
                    too, ending the sequence). Occluders are the opaque
                    polygons lying in one plane inside the cell (within
                    the model's tolerance of it, whatever rounding does to
                    a sliver triangle's normal), joined, and never hide a
                    polygon lying in their own plane;
                    one plane hides what every line crosses it within its
                    cover, and several planes together hide what lies in
                    a box they enclose (a cubicle's panels, open to the
                    ceiling or lidded) when every line enters the box
                    through their cover. Portals are replaced by their
                    convex hulls and all tests err toward inclusion (by
                    4e-10 of the model's size), so it may keep hidden
                    polygons but never misses a visible one.
                    Sequences thinner than 1e-7 of the model's size (lines
                    grazing a wall plane) end. The result is the same,
                    polygon for polygon, when the model and its partition
                    are turned by quarter turns, moved or scaled, or the
                    model is turned by any angle and partitioned in its
                    own axes (partition(1), whose frame cells honours:
                    boxes and portals are written in the frame's
                    coordinates, schemas/cell.md).
      hybrid        sampling, then rays aimed from the portals at each
                    polygon the conservative method keeps and sampling
                    missed; between the two in size.
    A sampled PVS is a subset of the conservative PVS of the same cell.

    Shards. --cells FIRST:LAST (inclusive) computes only those cells;
    --merge joins shards of one run into the whole file. --jobs N shares
    the cells of one run among N processes on one machine. Random numbers
    are drawn per cell from --seed, so shards merged give the same bytes as
    one run.

    The summary on stderr gives cells, portals, leaks and the paper's
    Table 1 figures (PVS size, speedup).

OPTIONS

FILES
    MODEL.partition (schemas/partition.md) from partition; MODEL.poly
    (schemas/poly.md); MODEL.sc (schemas/sc.md) for which surfaces are
    opaque. MODEL.cell is JSON Lines, format walkthrough.cell
    (schemas/cell.md): one record per cell, its portals one per face and
    neighbour. LEAKS.path (--leaks) is a walkthrough.path (schemas/path.md).

EXAMPLES
    cells office.partition office.poly --sc office.sc > office.cell
    cells --method sampling --samples 16384 office.partition office.poly > office.s.cell
    cells --jobs 2 office.partition office.poly --sc office.sc > office.cell
    cells --cells 0:99 office.partition office.poly -o a.cell
    cells --cells 100:199 office.partition office.poly -o b.cell
    cells --merge a.cell b.cell > office.cell
    cells --leaks office.leaks.path office.partition office.poly --sc office.sc -o office.cell

SEE ALSO
    partition(1), pvscheck(1), table1(1), walkinfo(1), schemas/cell.md
"""
from __future__ import annotations

from formats import cell, jsonl, partition, path, poly, sc
from walklib import cli
from walklib.visibility.cells import CRACK_WIDTH_M, compute, leak_path, merge, opaque_mask

PROG = "cells"


def cell_range(text: str) -> tuple[int, int]:
    """FIRST:LAST, inclusive, as given to --cells."""
    try:
        first, last = (int(x) for x in text.split(":"))
    except ValueError:
        raise ValueError(f"not FIRST:LAST: {text!r}") from None
    if first < 0 or last < first:
        raise ValueError(f"empty or negative range {text!r}")
    return first, last


OPTIONS = [
    cli.Opt("partition", nargs="?", metavar="MODEL.partition",
            help="The partition whose leaves are the cells."),
    cli.Opt("poly", nargs="?", metavar="MODEL.poly", help="The polygons of the model."),
    cli.Opt("--sc", metavar="FILE",
            help="Surface attributes: polygons of surfaces that are not opaque do not "
                 "block visibility. Without it every polygon is opaque."),
    cli.Opt("--method", default="conservative", choices=cell.METHODS,
            help="How the PVS is found."),
    cli.Opt("--samples", type=int, default=65536, metavar="N",
            help="Ray budget per cell of the sampling and hybrid methods."),
    cli.Opt("--seed", type=int, default=1, metavar="S", help="Seed of the ray sampling."),
    cli.Opt("--cells", type=cell_range, metavar="FIRST:LAST",
            help="Compute only cells FIRST to LAST (inclusive): a shard."),
    cli.Opt("--merge", nargs="+", metavar="SHARD",
            help="Join shards written by --cells (in any order) into one file."),
    cli.Opt("--jobs", type=int, default=1, metavar="N",
            help="Worker processes that compute cells side by side; the output is the "
                 "same bytes whatever N."),
    cli.Opt("--timings", action="store_true",
            help="Record each cell's time in its stats (time_ms); the output is then "
                 "no longer byte-identical from run to run."),
    cli.Opt("--leaks", metavar="FILE",
            help="Write the openings to the outside and the cracks between cells as a "
                 "viewer path that stops before each (a leak file)."),
    cli.Opt("--crack-width", type=float, default=CRACK_WIDTH_M, metavar="METRES",
            help="Openings between cells narrower than this are cracks (metres, converted "
                 "with the model's units)."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .cell file ('-' is stdout)."),
]


def _work(args, msgs: cli.Messages):
    if args.merge:
        if args.partition or args.poly or args.cells:
            raise cli.StageError("--merge takes only shard files", cli.EXIT_USAGE)
        inputs = [cli.read_input(n) for n in args.merge]
        shards = [cli.read_format(cell, i) for i in inputs]
        cli.write_output(args.output, cell.dumps(merge(shards, [i.name for i in inputs])))
        return
    part_in = cli.read_input(args.partition) if args.partition else None
    if not (part_in and args.poly):
        raise cli.StageError("give MODEL.partition and MODEL.poly (or --merge SHARDS)",
                             cli.EXIT_USAGE)
    if args.samples < 0:
        raise cli.StageError(f"--samples {args.samples}: must be at least 0", cli.EXIT_USAGE)
    poly_in = cli.read_input(args.poly)
    sc_in = cli.read_input(args.sc) if args.sc else None
    part = cli.read_format(partition, part_in)
    pf = cli.read_format(poly, poly_in)
    scf = cli.read_format(sc, sc_in) if sc_in else None
    if part.units != pf.units:
        raise cli.StageError(f"{poly_in.name}: units {pf.units!r} differ from the "
                             f"partition's {part.units!r}")
    opaque = opaque_mask(pf, scf, sc_in.name if sc_in else "", poly_in.name)
    inputs = [part_in, poly_in] + ([sc_in] if sc_in else [])
    own = cli.provenance_entry(PROG, args.argv, inputs)
    provenance = cli.chain_provenance([part.provenance, pf.provenance], own)
    if args.jobs < 1:
        raise cli.StageError(f"--jobs {args.jobs}: must be at least 1", cli.EXIT_USAGE)
    if not args.crack_width > 0.0:
        raise cli.StageError(f"--crack-width {args.crack_width}: must be more than 0",
                             cli.EXIT_USAGE)
    found: list = []
    result = compute(part, pf, opaque, args.method, args.samples, args.seed, args.cells,
                     msgs, provenance, args.timings, args.jobs,
                     args.crack_width / jsonl.UNITS_M.get(pf.units, 1.0), found)
    cli.write_output(args.output, cell.dumps(result))
    if args.leaks:
        cli.write_output(args.leaks, path.dumps(leak_path(found, pf.units, provenance)))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
