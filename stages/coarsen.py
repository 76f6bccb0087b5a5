"""NAME
    coarsen - colour the original polygons by averaging their radiosity patches

SYNOPSIS
    coarsen [MODEL.1.patch] [--poly MODEL.poly] [-o MODEL.0.patch]

DESCRIPTION
    coarsen turns a level-1 patch file (radiosity patches) into the level-0
    file of the display's coarse polygons: one patch per original polygon,
    coloured on each side and for each circuit by the area-weighted average
    of its patches,

        B_polygon = sum_j A_j B_j / sum_j A_j.

    Every vertex of the coarse polygon carries that same colour (flat
    shading: the coarse level is what the viewer draws while moving).

    The outline of each polygon is taken from MODEL.poly when --poly is
    given (exactly the input polygon, matched by id). Without it, the
    outline is rebuilt from the patches: the patch edges that no
    neighbouring patch shares, chained into one loop, with the points that
    dicing put on straight edges removed. A polygon whose patches do not
    form one closed outline (a crack or a T-junction on the boundary) is
    rejected, naming it; --poly avoids the question.

    Header fields are kept (circuits, sides, patch size, solver); the level
    becomes 0 and counts give the polygons written.

OPTIONS

FILES
    MODEL.1.patch, MODEL.0.patch: JSON Lines, format walkthrough.patch
    (schemas/patch.md), level 1 in, level 0 out. MODEL.poly: format
    walkthrough.poly (schemas/poly.md).

EXAMPLES
    coarsen office.1.patch > office.0.patch
    coarsen --poly office.poly office.1.patch -o office.0.patch
    unlit office.1.patch | coarsen > office.0.patch

SEE ALSO
    radiosity(1), unlit(1), mkdisplay(1), walkinfo(1), schemas/patch.md
"""
from __future__ import annotations

from formats import patch, poly
from walklib import cli
from walklib.lighting.coarsen import coarsen

PROG = "coarsen"

OPTIONS = [
    cli.Opt("patch", metavar="MODEL.1.patch", nargs="?", default="-",
            help="The level-1 patch file ('-' is stdin)."),
    cli.Opt("--poly", metavar="MODEL.poly",
            help="Take each coarse polygon's outline from this .poly (by id)."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .0.patch file ('-' is stdout)."),
]


def _work(args, msgs: cli.Messages):
    patch_in = cli.read_input(args.patch)
    poly_in = cli.read_input(args.poly) if args.poly else None
    pf = cli.read_format(patch, patch_in)
    polys = cli.read_format(poly, poly_in) if poly_in else None
    cli.let_go(patch_in, poly_in)
    inputs = [patch_in] + ([poly_in] if poly_in else [])
    upstream = [pf.provenance] + ([polys.provenance] if polys else [])
    own = cli.provenance_entry(PROG, args.argv, inputs)
    outlines = {p.id: p.vertices for p in polys.polygons} if polys else None
    result = coarsen(pf, outlines, cli.chain_provenance(upstream, own))
    msgs.info(f"{len(result.polygons)} polygons from "
              f"{sum(len(p.patches) for p in pf.polygons)} patches")
    cli.write_output(args.output, patch.dump_lines(result))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
