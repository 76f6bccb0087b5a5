"""NAME
    mkdisplay - compile the hierarchical display file of a lit, partitioned model

SYNOPSIS
    mkdisplay [options] MODEL.0.patch MODEL.1.patch MODEL.partition MODEL.cell [MODEL.template]
    mkdisplay --flat [options] MODEL.poly MODEL.sc MODEL.partition MODEL.cell [MODEL.template]

DESCRIPTION
    mkdisplay builds the display file that render draws, as the paper's
    display compiler does. Each original polygon is stored once, as a
    coarse polygon coloured by coarsen (the .0.patch), with the radiosity
    patches that refine it (the .1.patch) as its children one level down;
    the patches stay the triangles and quadrilaterals the solver made, so
    that the renderer can choose each quadrilateral's diagonal. When the
    patch files hold back sides, a polygon's back is a further coarse
    polygon with its vertices reversed and its own colours and patches.

    Each cell of the .partition gets a display list: references to the
    coarse polygons (both sides) of its potentially visible set in the
    .cell, never copies. The partition tree is flattened beside them so
    that the renderer finds the cell holding the eye by descent. The
    template's viewpoints and circuit level presets go into the header; its
    "default" preset gives each circuit's default level (1 otherwise).

    Vertex colours are stored per circuit, in one of two encodings: full
    (float32 r, g, b per circuit, 12k bytes a vertex for k circuits) or the
    paper's compact one (the all-circuits colour normalised by its largest
    channel, a shared exponent, and one 8-bit intensity per circuit: k + 4
    bytes). Whichever is written, mkdisplay reports on stderr the polygons,
    patches and vertices, the bytes of each encoding, the compact colours'
    error against the full ones (on vertex colours shaded at random circuit
    levels, relative to each vertex's brightness) and the share of the file
    that the per-cell references take.

    With --flat, a preview is built from the .poly and .sc alone, before
    radiosity has run: one pseudo-circuit, "reflectance", whose colour is
    each side's reflectance (an emitter's emission scaled to a largest
    channel of 1), no patches, and back faces for two-sided surfaces only.

    Before parsing its inputs, mkdisplay estimates its peak memory from
    their size: about 45 MB + 3.8 bytes per byte of input (25 with --flat;
    fitted to the peak resident size on the samples). Over --max-memory (by
    default half the memory available: the least of MemAvailable, the
    control group's limit and ulimit -v) it stops with status 1 and one
    line naming the estimate.

    Inputs whose units differ, patch files of different circuits or sides,
    a .cell shard, or a .cell whose cells are not the partition's leaves
    are rejected, naming the file. PVS polygons without a coarse polygon,
    and polygons without patches, are counted and reported once.

OPTIONS

FILES
    MODEL.0.patch, MODEL.1.patch (schemas/patch.md), MODEL.partition
    (schemas/partition.md), MODEL.cell (schemas/cell.md), MODEL.template
    (schemas/template.md), MODEL.poly and MODEL.sc with --flat; the output
    is a binary walkthrough.display file (schemas/display.md), which
    `walkinfo --dump` prints as text.

EXAMPLES
    mkdisplay office.0.patch office.1.patch office.partition office.cell \\
        office.template -o office.display
    mkdisplay --encoding compact office.0.patch office.1.patch \\
        office.partition office.cell > office.display
    mkdisplay --flat office.poly office.sc office.partition office.cell > office.display
    walkinfo --dump office.display | less

SEE ALSO
    coarsen(1), radiosity(1), partition(1), cells(1), render(1), walkinfo(1),
    schemas/display.md
"""
from __future__ import annotations

from formats import cell, display, partition, patch, poly, sc, template
from walklib import cli
from walklib.display import displaybuild

PROG = "mkdisplay"
ENCODINGS = ("full", "compact")

OPTIONS = [
    cli.Opt("first", metavar="MODEL.0.patch",
            help="The coarse polygons (with --flat: MODEL.poly); '-' is stdin."),
    cli.Opt("second", metavar="MODEL.1.patch",
            help="Their radiosity patches (with --flat: MODEL.sc)."),
    cli.Opt("partition", metavar="MODEL.partition", help="The partition into cells."),
    cli.Opt("cell", metavar="MODEL.cell", help="The cells' potentially visible sets."),
    cli.Opt("template", metavar="MODEL.template", nargs="?",
            help="Viewpoints and circuit level presets (optional)."),
    cli.Opt("--flat", action="store_true",
            help="Build an unlit preview from the .poly and .sc: reflectance as the "
                 "colour, no patches."),
    cli.Opt("--encoding", default="full", choices=ENCODINGS,
            help="How vertex colours are stored: float RGB per circuit, or the paper's "
                 "chroma plus one byte per circuit."),
    cli.Opt("--error-levels", default=8, type=int, metavar="N",
            help="Random circuit level vectors on which the compact colours are "
                 "compared with the full ones (besides all circuits at 1)."),
    cli.Opt("--seed", default=1, type=int,
            help="Seed of the random level vectors."),
    cli.Opt("--max-memory", default="auto", metavar="SIZE",
            help="Stop before compiling when the inputs would need more memory than "
                 "this (512M, 4G, ...); auto: half the memory available."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .display file ('-' is stdout)."),
]

READERS = {False: (patch, patch, partition, cell, template),
           True: (poly, sc, partition, cell, template)}


def _work(args, msgs: cli.Messages) -> None:
    if args.error_levels < 0:
        raise cli.StageError("--error-levels must be 0 or more", cli.EXIT_USAGE)
    names = [args.first, args.second, args.partition, args.cell, args.template]
    inputs = [cli.read_input(name) for name in names if name is not None]
    displaybuild.check_memory(sum(len(i.data) for i in inputs), bool(args.flat),
                              cli.memory_budget(args.max_memory))
    readers = READERS[bool(args.flat)]
    files = []
    for reader, i in zip(readers, inputs):
        files.append(cli.read_format(reader, i))
        cli.let_go(i)
    own = cli.provenance_entry(PROG, args.argv, inputs)
    provenance = cli.chain_provenance([f.provenance for f in files], own)
    files += [None] * (5 - len(files))
    builder = displaybuild.build_flat if args.flat else displaybuild.build
    df = builder(*files, msgs=msgs, provenance=provenance, names=tuple(names))
    levels = displaybuild.level_sets(len(df.circuits), args.error_levels, args.seed)
    figures = displaybuild.measure(df, levels)
    for line in displaybuild.report_lines(figures):
        msgs.info(line)
    cli.write_output(args.output, display.dumps(displaybuild.with_encoding(df, args.encoding)))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
