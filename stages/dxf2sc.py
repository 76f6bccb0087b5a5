"""NAME
    dxf2sc - give every surface of a .poly file its reflectance, transmittance and emission

SYNOPSIS
    dxf2sc MODEL.dxf MODEL.poly [--map FILE.scmap] [-o MODEL.sc]

DESCRIPTION
    dxf2sc writes the surface attributes (.sc) of every surface name used in
    MODEL.poly, one record per surface sorted by name: front and back
    reflectance, transmittance, emitted exitance, whether its polygons are
    light-emitting lenses, whether it is two-sided, whether it blocks
    visibility. The DXF supplies the layer table (layer colours and true
    colours); the .poly supplies, for each surface, the layer and innermost
    block of its polygons.

    The attributes of a surface are decided level by level; a higher level
    overrides the fields that a lower one set:

    1. the first rule of the --map file that matches the surface name (a
       renaming rule), the layer, the innermost block or the colour;
    2. a true colour (the entity's, from the surface name, or the layer's)
       is a measured reflectance: rho = rgb / 255; on a surface that
       level 3 made transmitting (glass), it is the glass's tint instead:
       the transmittance is scaled by rgb / max(rgb) ("truecolor:...:tint");
    3. the built-in default rule for the layer name (NCS/AIA: A-WALL,
       A-DOOR, A-GLAZ glass with transmittance and not opaque, A-FLOR,
       A-CLNG, A-ROOF, A-COLS, A-STRS, I-FURN, Q-CASE, E-LITE fixture
       housing, *LENS* and E-LITE-EMIT* emitters), else the EnergyPlus DXF
       convention for ACI colours (43 wall, 8 floor, 15 roof/ceiling, 143
       window glass, 45 door, 195 shading), else, for a layer named as
       glass (GLASS, GLAZ or WINDOW in it, in any case, and none of FRAME,
       SILL, MULLION, JAMB, TRIM, LINTEL, DOOR, BLIND, SHADE, CURTAIN; or
       "Gl" then a capital, digit, _ or -, as Radiance models name theirs:
       GlDay, GlView), clear glass: reflectance 0.08, transmittance 0.8,
       not opaque ("name:glass");
    4. an ACI colour is a paint colour: rho = 0.8 rgb / 255.

    Fields no level sets take: back reflectance = front reflectance, no
    transmittance, no emission, not an emitter, two-sided, opaque. Each
    reflectance channel is clamped to [0, 0.95]; clamps are counted. The
    "rule" field of each record lists the levels that applied, highest
    first (map:NAME, truecolor:entity|layer[:tint], default:NAME,
    energyplus:NAME, name:glass, aci:N), so a diff of two .sc files shows why a value changed. When the
    polygons of one surface lie on different layers or blocks that match
    different rules, the first polygon's rule is used and the case counted.

    The summary on stderr counts surfaces by deciding level and clamps.

OPTIONS

FILES
    MODEL.sc is JSON Lines, format walkthrough.sc (schemas/sc.md). The
    --map file is a walkthrough.scmap (schemas/scmap.md), the same file
    dxf2poly --map reads. The built-in defaults are walklib/dxf/ncs_defaults.scmap.

EXAMPLES
    dxf2poly office.dxf > office.poly
    dxf2sc office.dxf office.poly > office.sc
    dxf2sc --map finishes.scmap office.dxf office.poly -o office.sc

SEE ALSO
    dxf2poly(1), dxf2circuit(1), walkinfo(1), schemas/sc.md, schemas/scmap.md
"""
from __future__ import annotations

from formats import poly, sc, scmap
from walklib import cli
from walklib.dxf import cache as dxfcache, dxfscene
from walklib.dxf.surfaces import surface_attributes

PROG = "dxf2sc"

OPTIONS = [
    cli.Opt("dxf", metavar="MODEL.dxf", help="The DXF model (its layer table is read)."),
    cli.Opt("poly", metavar="MODEL.poly", help="The polygons of the model, from dxf2poly."),
    cli.Opt("--map", metavar="FILE", help="Surface-mapping rules (.scmap), first match wins."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .sc file ('-' is stdout)."),
    dxfscene.MAX_FACES_OPT,
]


def _work(args, msgs: cli.Messages):
    dxf_in = cli.read_input(args.dxf)
    poly_in = cli.read_input(args.poly)
    map_in = cli.read_input(args.map) if args.map else None
    doc = dxfscene.open_dxf(args.dxf, msgs, args.max_faces,
                            cache=dxfcache.folder())
    pf = cli.read_format(poly, poly_in)
    user_map = cli.read_format(scmap, map_in) if map_in else None
    inputs = [dxf_in, poly_in] + ([map_in] if map_in else [])
    own = cli.provenance_entry(PROG, args.argv, inputs)
    provenance = cli.chain_provenance([pf.provenance], own)
    colours = dxfscene.Styles(doc).layer_colours
    result = surface_attributes(pf, colours, user_map, msgs, provenance)
    cli.write_output(args.output, sc.dumps(result))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
