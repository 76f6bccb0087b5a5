"""NAME
    dxf2template - collect the viewpoints, level presets, groups and extras of a model

SYNOPSIS
    dxf2template MODEL.dxf [MODEL.poly] [--circuit FILE] [--extras-layer GLOB ...]
                 [-o MODEL.template]

DESCRIPTION
    dxf2template writes the display-file structures that are not part of
    the lit, partitioned building (.template):

    - a viewpoint for each named view of the DXF VIEW table and for the
      active viewport (VPORT *Active): the eye is the view's target plus
      its direction vector, the view looks at the target, up is world +Z
      (world +Y for a view straight down or up), and the vertical field of
      view comes from the lens length on 35 mm film, 2 atan(12 mm / lens);
    - the "default" circuit levels of the --circuit file;
    - a group for each DXF GROUP object: the handles of its members and,
      when MODEL.poly is given, the ids of the polygons they made (an
      INSERT member brings every polygon under its insert path);
    - an extra for each polygon of MODEL.poly on a layer matching an
      --extras-layer glob (annotation, sky, entourage): drawn as it is,
      unlit, in the colour of its surface name or its layer.

    Records come viewpoints (by name), levels, groups (by name), extras
    (by polygon id). A template may also be written by hand
    (schemas/template.md).

OPTIONS

FILES
    MODEL.template is JSON Lines, format walkthrough.template
    (schemas/template.md).

EXAMPLES
    dxf2template office.dxf office.poly --circuit office.circuit > office.template
    dxf2template hall.dxf hall.poly --extras-layer 'A-ANNO*' --extras-layer SKY

SEE ALSO
    dxf2poly(1), dxf2circuit(1), mkdisplay(1), walkinfo(1), schemas/template.md
"""
from __future__ import annotations

from formats import circuit, poly, template
from walklib import cli
from walklib.dxf import cache as dxfcache, dxfscene
from walklib.dxf.template import collect_template

PROG = "dxf2template"

OPTIONS = [
    cli.Opt("dxf", metavar="MODEL.dxf", help="The DXF model (VIEW, VPORT and GROUP tables)."),
    cli.Opt("poly", metavar="MODEL.poly", nargs="?",
            help="The polygons of the model: maps groups to polygon ids, gives extras."),
    cli.Opt("--circuit", metavar="FILE", help="The .circuit whose levels become 'default'."),
    cli.Opt("--extras-layer", metavar="GLOB", action="append", dest="extras_layer",
            help="Polygons on matching layers become extras (repeatable)."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .template file ('-' is stdout)."),
    dxfscene.MAX_FACES_OPT,
]


def _work(args, msgs: cli.Messages):
    inputs = [cli.read_input(args.dxf)]
    poly_in = cli.read_input(args.poly) if args.poly else None
    circuit_in = cli.read_input(args.circuit) if args.circuit else None
    if args.extras_layer and poly_in is None:
        raise cli.StageError("--extras-layer needs MODEL.poly", cli.EXIT_USAGE)
    doc = dxfscene.open_dxf(args.dxf, msgs, args.max_faces,
                            cache=dxfcache.folder())
    pf = cli.read_format(poly, poly_in) if poly_in else None
    cf = cli.read_format(circuit, circuit_in) if circuit_in else None
    inputs += [i for i in (poly_in, circuit_in) if i is not None]
    own = cli.provenance_entry(PROG, args.argv, inputs)
    upstream = [x.provenance for x in (pf, cf) if x is not None]
    units = pf.units if pf else dxfscene.units_of(doc)
    result = collect_template(doc, pf, cf, args.extras_layer or [], units, msgs,
                              cli.chain_provenance(upstream, own))
    cli.write_output(args.output, template.dumps(result))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
