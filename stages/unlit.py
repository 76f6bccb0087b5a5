"""NAME
    unlit - drop the radiosity patches that receive no light in any circuit

SYNOPSIS
    unlit [MODEL.1.patch] [--threshold T] [--dark-polygons drop|keep]
          [--dropped FILE] [-o MODEL.1.patch]

DESCRIPTION
    unlit is the third repair program of the chain: faces buried in walls,
    the undersides of slabs and the backs of cupboards never see a light,
    and the display need not draw them. A patch is unlit when, on every
    side the file holds, in every circuit and in every colour channel, its
    exitance is at most T times the model's mean exitance (the area-weighted
    mean over all patches, sides, circuits and channels). The default T = 0
    drops only patches that are exactly black; a small T such as 1e-4 also
    drops patches that only Monte Carlo noise reached.

    The remaining patches keep their values and vertex colours; vertices
    that no remaining patch uses are removed and the patch corners
    renumbered. A polygon left with no patches is dropped whole (its record
    disappears, as the paper's unlit program removed invisible polygons),
    or with --dark-polygons keep it is kept as it was, black patches and
    all, so that it still hides what lies behind it.

    A file in which no patch is lit at all (a model with no circuits, or
    whose circuits light nothing) would lose every polygon, and the display
    would have nothing to draw, not even the dark building: then every
    polygon is kept, as --dark-polygons keep keeps a dark one, and stderr
    warns that nothing is lit (radiosity's warnings name the cause).

    Ids stay traceable: records keep their .poly polygon ids, the header's
    counts gain unlit_patches and unlit_polygons (and dark_polygons_kept
    with --dark-polygons keep), and --dropped FILE lists
    what went, one JSON object a line in polygon order:
    {"polygon": ID, "patches": [indices in the input record], "whole": BOOL}.
    The summary on stderr gives the same counts.

OPTIONS

FILES
    MODEL.1.patch in and out: JSON Lines, format walkthrough.patch, level 1
    (schemas/patch.md).

EXAMPLES
    unlit office.1.patch > office.lit.1.patch
    unlit --threshold 1e-4 --dropped dropped.jsonl hall.1.patch -o hall.lit.1.patch
    radiosity hall.poly hall.sc hall.circuit | unlit | coarsen > hall.0.patch

SEE ALSO
    radiosity(1), coarsen(1), mkdisplay(1), walkinfo(1), schemas/patch.md
"""
from __future__ import annotations

from formats import jsonl, patch
from walklib import cli
from walklib.lighting.unlit import drop_unlit, nothing_lit

PROG = "unlit"

OPTIONS = [
    cli.Opt("patch", metavar="MODEL.1.patch", nargs="?", default="-",
            help="The level-1 patch file ('-' is stdin)."),
    cli.Opt("--threshold", type=float, default=0.0, metavar="T",
            help="A patch is unlit when no value exceeds T times the model's mean "
                 "exitance (0: exactly black)."),
    cli.Opt("--dark-polygons", choices=("drop", "keep"), default="drop",
            help="What to do with a polygon none of whose patches is lit."),
    cli.Opt("--dropped", metavar="FILE",
            help="Write what was dropped here, one JSON object per polygon."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the filtered .1.patch file ('-' is stdout)."),
]


def _work(args, msgs: cli.Messages):
    if args.threshold < 0:
        raise cli.StageError("--threshold must be >= 0", cli.EXIT_USAGE)
    patch_in = cli.read_input(args.patch)
    pf = cli.read_format(patch, patch_in)
    cli.let_go(patch_in)
    own = cli.provenance_entry(PROG, args.argv, [patch_in])
    dark = nothing_lit(pf)
    if dark:
        msgs.warn(f"no patch is lit ({dark}): keeping every polygon, dark, so that the "
                  "display still has the model")
    result, dropped = drop_unlit(pf, args.threshold, args.dark_polygons == "keep",
                                 cli.chain_provenance([pf.provenance], own))
    n_patches = sum(len(p.patches) for p in pf.polygons)
    msgs.info(f"dropped {result.counts['unlit_patches']} of {n_patches} patches as unlit, "
              f"{result.counts['unlit_polygons']} polygons whole"
              + (f"; kept {result.counts['dark_polygons_kept']} dark polygons"
                 if "dark_polygons_kept" in result.counts else ""))
    if args.dropped:
        cli.write_output(args.dropped, b"".join(jsonl.dump_line(d.record()) for d in dropped))
    cli.write_output(args.output, patch.dump_lines(result))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
