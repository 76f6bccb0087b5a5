"""NAME
    partition - subdivide a building model into cells by axis-aligned planes

SYNOPSIS
    partition [--sc MODEL.sc] [options] [MODEL.poly] [-o MODEL.partition]

DESCRIPTION
    partition carries out the model-space subdivision of Airey, Rohlf and
    Brooks (1990, Section 3). The model's bounding box is split in two by an
    axis-aligned plane, and each half again, until the cells are rooms and
    corridor segments. The candidate planes of a cell are the planes of the
    axis-aligned polygons it holds (walls, floors, ceilings), strictly inside
    it; each is scored by its partition priority

        priority = w_o occlusion + w_b balance + w_s split

    where occlusion is the fraction of the cell's cross-section on the plane
    covered by opaque polygons lying in it (an exact polygon union: a wall
    with a doorway scores its wall area less the doorway), balance how evenly
    the plane divides the cell's polygons, and split how few of them it cuts.
    schemas/partition.md defines the three metrics exactly. The best plane
    splits the cell when its priority exceeds --threshold; of planes that
    tie (priorities within 1e-9: the mirror-image jambs of a window) the
    one holding the polygon that comes first in the .poly wins, then the
    lower axis (x, y, z) and offset, so that a turn of the model cannot
    change which. A cell is not split further when no plane exceeds the
    threshold, at --max-depth, when it holds at most --max-polygons
    polygons, or when every plane would leave a part thinner than
    --min-cell-size.

    Without --sc every polygon is opaque; with it, polygons whose surface is
    not opaque (glass) count for balance and split but never occlude.

    The weights w_o, w_b, w_s default to the paper's. The threshold 0.55 lies above the
    0.5 that a perfectly balanced plane cutting nothing scores with no
    occlusion at all, so a plane must close off part of its cell to split
    it. Measured on the samples: the planes that split score 0.56 to 0.96
    on the office (walls, slabs, ceilings), 0.70 to 0.88 on the hall and
    0.88 and 0.94 on the three-room plan, while the best plane left in any
    cell (furniture, fixtures, door jambs) scores at most 0.50, 0.52 and
    0.41. The defaults give the paper's first two planes on the three-room
    plan (y = 1, then x = 1) and room-sized cells on the office: each
    office, the lobby, the conference room, the stairwell, the corridor in
    bay-long segments and the voids above the ceilings, 729 cells in all.
    A threshold of exactly 0.5 (still strict: some occlusion is needed)
    also splits at the jambs of a window reveal, whose plane the reveal
    closes to one half: the window becomes a cell of its own instead of
    sharing one with the hollow of its wall, which matters when walls are
    hollow (the office: 875 cells, and the conservative PVS of a wall's
    hollow no longer reaches the rooms through the window; the Makefile
    builds the office so). It does not suit an open hall: the hall's pew
    rows then cut it into 424 cells, each of which sees nearly everything.
    The minimum cell size of 0.1 m lets a cell be cut at both faces of a
    wall (6 and 12 in thick in the office), so the hollow between a wall's
    two faces is a cell of its own: with 0.5 m a room's cell held its walls'
    thicknesses, the hollows of all walls joined up into one tunnel through
    the building and every room's conservative PVS reached through it
    (average speedup 2.5 instead of 38 on the office). The price is about
    four times as many cells. A cell of at most 4 polygons cannot be a
    room closed by axis-aligned faces and is not split.

    The planes are those of the model's own axes: the three perpendicular
    families of planes that carry the most polygon area. A model whose
    axes are turned from x, y, z by more than --tolerance (read as an
    angle in radians: a wall turned by more leaves its world plane by more
    than the tolerance across the model) is cut in its own axes: the
    partition records the turn as its frame (schemas/partition.md), its
    boxes and planes are in the frame's coordinates, and cells, mkdisplay,
    mkpath and render turn points into the frame before they look a cell
    up. A building turned on its site thus gets the cells and, from cells,
    the potentially visible sets it has unturned. Quarter turns name the
    same planes and need no frame; a model within the tolerance of x, y, z
    is cut in the world's axes and its file has no frame. With --frame
    world the world's planes are used whatever the turn, and a turned
    model (only its floors and ceilings then bound cells, which are whole
    storeys) is warned about, naming the angle.

    The frame names the model's axes after the nearest of x, y, z. A turn
    of more than 45 degrees about z (45.1, 73) is therefore cut as the model
    turned by the nearest quarter turn; since ties go by polygon, not by
    axis or offset, its cells are the unturned model's (the office turned
    73, 90, 120, 200 or 271.5 degrees: none of its 875 cells differs). A
    model tilted about x or y (a drawing whose z is not up, by less than
    45 degrees) gets a tilted frame, its own up as its z: it
    is cut in its own axes (the office tilted 20 degrees about x: the
    unturned office's cells and potentially visible sets), mkpath stands
    the eye above its own floors and writes the frame's z as each key's up,
    so render's view stands upright on them, and mkdisplay and render look
    cells up through the frame. The radiosity, the display file's vertices
    and the path stay in world coordinates; where the drawing's z was meant
    to be up, turn it upright before dxf2poly instead. A model tilted by more than 45 degrees
    is named lying on its side (its own up is then the frame's x or y, its
    walls' axis the frame's z): the cells are still its own, but mkpath
    takes walls for floors and its tour is of no use; turn it upright first.

    Coplanarity is decided with --tolerance, a fraction of the model's
    bounding-box diagonal: polygon bounds within it of a plane are snapped to
    the plane once, so walls a rounding error off their plane and models far
    from the origin partition as if exact.

    On stderr: the number of cells, the tree's depth, polygons per cell
    (average and maximum), why the leaves stopped, and the time taken; on a
    terminal, a progress bar by volume finished.

OPTIONS

FILES
    MODEL.poly is a walkthrough.poly (schemas/poly.md), MODEL.sc a
    walkthrough.sc (schemas/sc.md); the output is a walkthrough.partition
    (schemas/partition.md): the tree in preorder, each inner node with its
    plane and the three metrics that chose it, each leaf a cell with its box
    and the number of polygons that reach into it.

EXAMPLES
    partition --sc office.sc office.poly > office.partition
    partition --threshold 0.7 --min-cell-size 1 hall.poly -o hall.partition
    partition --frame world site.poly > site.partition
    dxf2poly threeroom.dxf | partition | walkinfo -

SEE ALSO
    cells(1), walkinfo(1), dxf2poly(1), dxf2sc(1), schemas/partition.md
"""
from __future__ import annotations

import time

import numpy as np

from formats import jsonl, partition, poly, sc
from walklib import cli
from walklib.visibility import subdivide
from walklib.visibility.cells import opaque_mask

PROG = "partition"
_DEFAULT_WEIGHTS = subdivide.Weights()
_DEFAULT_LIMITS = subdivide.Limits()

OPTIONS = [
    cli.Opt("input", nargs="?", default="-", metavar="MODEL.poly",
            help="The model's polygons; - reads stdin."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .partition file; - is stdout."),
    cli.Opt("--sc", metavar="MODEL.sc",
            help="Surface attributes: only polygons of opaque surfaces occlude. Without it "
                 "every polygon is opaque."),
    cli.Opt("--occlusion", type=float, default=_DEFAULT_WEIGHTS.occlusion, metavar="W",
            help="Weight of the occlusion term of a plane's priority."),
    cli.Opt("--balance", type=float, default=_DEFAULT_WEIGHTS.balance, metavar="W",
            help="Weight of the balance term."),
    cli.Opt("--split", type=float, default=_DEFAULT_WEIGHTS.split, metavar="W",
            help="Weight of the split term."),
    cli.Opt("--threshold", type=float, default=subdivide.THRESHOLD, metavar="P",
            help="A cell is split only by a plane whose priority exceeds this."),
    cli.Opt("--max-depth", type=int, default=_DEFAULT_LIMITS.max_depth, metavar="N",
            help="Nodes at this depth of the tree are not split."),
    cli.Opt("--min-cell-size", type=float, default=subdivide.MIN_CELL_SIZE_M, metavar="METRES",
            help="A plane may not leave a part thinner than this along its axis (metres, "
                 "converted with the model's units)."),
    cli.Opt("--max-polygons", type=int, default=_DEFAULT_LIMITS.max_polygons, metavar="N",
            help="A cell holding at most this many polygons is not split."),
    cli.Opt("--frame", choices=("model", "world"), default="model", metavar="model|world",
            help="Cut in the model's own axes where they are turned from x, y, z "
                 "(model), or always in the world's (world)."),
    cli.Opt("--tolerance", type=float, default=_DEFAULT_LIMITS.tolerance, metavar="FRACTION",
            help="Coplanarity tolerance, as a fraction of the model's bounding-box diagonal."),
]


def _work(args, msgs: cli.Messages):
    inputs = [cli.read_input(args.input)]
    surfaces = None
    pf = cli.read_format(poly, inputs[0])
    if args.sc:
        inputs.append(cli.read_input(args.sc))
        surfaces = cli.read_format(sc, inputs[1])
    for flag, value in (("--occlusion", args.occlusion), ("--balance", args.balance),
                        ("--split", args.split), ("--min-cell-size", args.min_cell_size),
                        ("--tolerance", args.tolerance)):
        if not value >= 0.0:
            raise cli.StageError(f"{flag} {value}: must be at least 0", cli.EXIT_USAGE)
    if args.max_depth < 0 or args.max_polygons < 0:
        raise cli.StageError("--max-depth and --max-polygons must be at least 0",
                             cli.EXIT_USAGE)
    opaque = opaque_mask(pf, surfaces, args.sc or "", inputs[0].name)
    if not pf.polygons:
        msgs.count("empty model (one cell)")
    frame, turned = subdivide.frame_for([p.vertices for p in pf.polygons], args.tolerance)
    if frame is not None:
        names = ", ".join(f"{'xyz'[k]} = ({a[0]:.4g}, {a[1]:.4g}, {a[2]:.4g})"
                          for k, a in enumerate(frame + 0.0))
        if args.frame == "world":
            msgs.warn(f"{inputs[0].name}: the model's own axes are turned {turned:.4g} degrees "
                      f"from x, y, z ({names}): only its polygons in x, y and z planes can "
                      "bound cells (without --frame world it is cut in its own axes)")
            frame = None
        else:
            msgs.info(f"cut in the model's own axes, turned {turned:.4g} degrees from "
                      f"x, y, z ({names})")
    weights = subdivide.Weights(args.occlusion, args.balance, args.split)
    limits = subdivide.Limits(args.max_depth,
                              args.min_cell_size / jsonl.UNITS_M.get(pf.units, 1.0),
                              args.max_polygons, args.tolerance)
    upstream = [pf.provenance] + ([surfaces.provenance] if surfaces else [])
    own = cli.provenance_entry(PROG, args.argv, inputs)
    t0 = time.perf_counter()
    part, tree = subdivide.partition_model(pf, opaque, weights, args.threshold, limits,
                                 cli.chain_provenance(upstream, own), msgs.progress, frame)
    elapsed = time.perf_counter() - t0
    data = partition.dumps(part)
    per_cell = [n.polygons for n in tree.leaves()]
    msgs.info(f"{len(per_cell)} cells, depth {tree.depth}, polygons per cell avg "
              f"{np.mean(per_cell):.1f} max {max(per_cell)}, {elapsed:.2f} s")
    msgs.info("leaves stopped by: " +
              ", ".join(f"{k} {v}" for k, v in sorted(tree.stops.items())))
    cli.write_output(args.output, data)


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
