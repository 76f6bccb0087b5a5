"""
NAME
    dxf2poly - extract the polygons of a building model from an AutoCAD DXF file

SYNOPSIS
    dxf2poly [options] [input.dxf] [-o model.poly]

DESCRIPTION
    Reads a DXF drawing (in ezdxf's recover mode, so damaged files are
    repaired where possible) and writes every surface of the building as a
    planar simple polygon in world coordinates: the .poly file that the
    rest of the walkthrough chain partitions, lights and displays.

    Entities that make faces:
      3DFACE                 one face (invisible-edge flags ignored; a 4th
                             vertex that repeats the 3rd makes a triangle)
      SOLID, TRACE           one face (vertex order 0, 1, 3, 2) facing its
                             extrusion direction; with thickness a prism:
                             both caps and the sides
      POLYLINE               polyface meshes, M x N polygon meshes (closed
                             in M and/or N) and closed 3D polylines as faces
      MESH                   its faces, n-gons included (subdivision ignored)
      LINE, ARC, CIRCLE,     with thickness: walls extruded along the
      LWPOLYLINE, 2D         extrusion vector, arcs and bulges cut into
      POLYLINE               segments of at most --arc-angle; closed ones
                             also get a top and a bottom cap. Without
                             thickness they are 2D lines and yield nothing.
      3DSOLID, BODY, REGION  their flat polyhedral faces, through ezdxf's
                             ACIS reader; a body it cannot read (SAB data of
                             DXF 2013 and later, curved faces) is a warning
                             naming the entity
      INSERT, MINSERT        the block's faces, nested to any depth, moved,
                             rotated and scaled; a mirroring placement keeps
                             each face's front in front

    HATCH, TEXT, MTEXT, DIMENSION, POINT, VIEWPORT, LIGHT and the like are
    not geometry and are counted as skipped; unknown and proxy entities are
    counted warnings.

    Orientation. A face's vertices run counter-clockwise seen from its
    front, and its normal (Newell's) points to the front. Extruded closed
    curves and prisms face outwards; the walls of an open curve face to
    the right of its drawing direction seen from above (its extrusion
    side); a flat SOLID faces its extrusion direction.

    Surfaces are named from the effective layer and colour
    (formats/surfaces.py: LAYER, LAYER:aciN, LAYER:rgbRRGGBB; layer-0 and
    BYBLOCK entities in blocks inherit from the insert), or by the first
    rule of the --map file that renames its match.

    Cleaning. Vertices closer than --merge-tolerance times the model's
    bounding-box diagonal to the previous one are merged, and vertices on
    the line through their neighbours (within the same distance) removed.
    A face whose vertices stray from its best-fit plane by more than
    --planarity times its diameter is split: a quad into two triangles
    along the flatter diagonal, an n-gon into triangles in its best-fit
    plane. A self-intersecting (bow-tie) face is split into simple pieces,
    each facing the way the original outline winds around it. Concave
    simple faces stay whole. Zero-area faces are dropped. A face with the
    same vertex cycle in the same direction as an earlier one is a
    duplicate and dropped whatever its surface (the first wins); a face
    with the cycle reversed is the other side of a thin sheet and is kept
    (counted as back-to-back). Every drop and split is counted in the
    header's "counts" and summarised on stderr, one line per kind.

    Units come from $INSUNITS; --units overrides a wrong header. The
    header records them. A drawing that sets no $INSUNITS (or sets 0,
    unitless) is read in the unit its geometry points to: mm, cm, m, in
    and ft are each scored by how much of the model is of storey height
    (2.2 to 5 m) when read in it (the air between floors and ceilings,
    and the walls), a unit in which the model would be over 300 m tall or
    have features under 1 mm scoring nothing; the unit with the clearly
    largest score is assumed, a warning names it, the evidence (storey
    height, door size, overall height, in the file's own numbers) and
    --units, and the header's "units_guessed" records it. When no unit is
    clearly right the model stays unitless, with a warning. A header unit
    that the geometry clearly contradicts is kept, with a warning.

    Bounded work. Before any face is made, the drawing's expansion is
    counted: every block once, its entities' faces (a curve with
    thickness as its segments at --arc-angle) plus, for each INSERT, rows
    x columns x (1 + its block's count). A drawing beyond --max-faces is
    refused with one line naming the model-space entity with the largest
    expansion; so is nesting deeper than 64 INSERT levels, naming the
    chain of blocks. A MINSERT whose row or column count is zero, negative
    or fractional places no copy anyone can name: it is skipped and
    counted, like an INSERT of a missing block.

    Rejected input (exit 1, nothing written): a file that is not DXF, one
    truncated inside a section (one that lacks only the final EOF is read,
    with a warning), a coordinate that is not finite or whose
    magnitude exceeds 1e12 (models far from the origin, at 1e6 or 1e7,
    are read exactly), a block that inserts itself directly or through
    other blocks, blocks nested deeper than 64 levels, a drawing that
    expands beyond --max-faces. Numeric options out of range (below)
    exit 2. A drawing with lines but no faces is a 2D plan and a
    drawing with nothing that makes a face has no 3D geometry: both exit 3.

OPTIONS

FILES
    input.dxf    AutoCAD DXF, any version ezdxf reads (R12 to 2018)
    model.poly   walkthrough.poly, see schemas/poly.md
    model.scmap  surface mapping rules (--map), see schemas/scmap.md

EXAMPLES
    dxf2poly office.dxf > office.poly
    dxf2poly --units in plan.dxf -o plan.poly
    dxf2poly --map office.scmap --arc-angle 10 office.dxf -o office.poly
    dxf2poly office.dxf | walkinfo -

SEE ALSO
    dxf2sc(1), dxf2circuit(1), walkinfo(1), schemas/poly.md
"""
from __future__ import annotations

from formats import jsonl, poly
from walklib import cli
from walklib.dxf import cache as dxfcache, dxfscene, gcpause
from walklib.dxf.polygons import dxf_to_poly

PROG = "dxf2poly"

OPTIONS = [
    cli.Opt("input", nargs="?", default="-", metavar="input.dxf",
            help="The DXF drawing; - reads stdin."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .poly file; - is stdout."),
    cli.Opt("--units", choices=sorted(jsonl.UNITS_M), metavar="NAME",
            help="Units of the drawing, overriding its $INSUNITS header."),
    cli.Opt("--map", metavar="FILE",
            help="Surface-mapping rules (.scmap); a matching rule's surface renames a face."),
    cli.Opt("--arc-angle", type=float, default=dxfscene.ARC_ANGLE, metavar="DEGREES",
            help="Largest angle one straight segment of an arc, circle or bulge may span, "
                 "from 0.01 to 90: at 0.01 a circle is already 36,000 segments that stray "
                 "4e-9 of its radius from it, and finer only costs faces."),
    cli.Opt("--planarity", type=float, default=1e-3, metavar="FRACTION",
            help="Largest distance of a vertex from its face's best-fit plane, as a "
                 "fraction of the face's diameter, before the face is split; at least 0, "
                 "below 1."),
    cli.Opt("--merge-tolerance", type=float, default=1e-9, metavar="FRACTION",
            help="Distance, as a fraction of the model's bounding-box diagonal, below "
                 "which vertices are merged and collinear vertices removed; at least 0, "
                 "below 1."),
    dxfscene.MAX_FACES_OPT,
]

# (option, lowest, highest, whether the highest is allowed): nan and inf never are
RANGES = [("arc_angle", 0.01, 90.0, True), ("planarity", 0.0, 1.0, False),
          ("merge_tolerance", 0.0, 1.0, False)]


def _check_ranges(args) -> None:
    """Refuse a numeric option outside its range (EXIT_USAGE, one line)."""
    for dest, low, high, closed in RANGES:
        value = getattr(args, dest)
        if not (low <= value <= high if closed else low <= value < high):
            flag = "--" + dest.replace("_", "-")
            bound = "]" if closed else ")"
            raise cli.StageError(f"{flag} {value}: must be a number in [{low:g}, {high:g}{bound}",
                                 cli.EXIT_USAGE)


def _summarise(pf: poly.PolyFile, entity_types: dict[str, int], msgs: cli.Messages) -> None:
    guessed = " (guessed from the geometry)" if "units_guessed" in pf.extra else ""
    msgs.info(f"{len(pf.polygons)} polygons written, {len(pf.surfaces())} surfaces, "
              f"units {pf.units}{guessed}")
    msgs.info("entities: " + ", ".join(f"{k} {n}" for k, n in entity_types.items()))
    # Oddities counted on msgs are printed by its own summary: name each once
    for kind, n in pf.extra.get("counts", {}).items():
        if kind not in msgs.warnings:
            msgs.info(f"{kind}: {n}")


def _work(args, msgs: cli.Messages):
    inp = cli.read_input(args.input)
    scmap = None
    if args.map:
        from formats import scmap as scmap_format
        try:
            scmap = scmap_format.read(args.map)
        except OSError as exc:
            raise cli.StageError(f"{args.map}: cannot read: {exc.strerror}", cli.EXIT_IO) from None
    _check_ranges(args)
    # The drawing and the polygons live to the end: no cycles worth collecting
    with gcpause.paused():
        doc = dxfscene.read_dxf(inp, msgs, args.max_faces, args.arc_angle,
                                dxfcache.folder())
        pf, entity_types = dxf_to_poly(doc, inp.name, args.units, msgs, args.arc_angle,
                                       args.planarity, args.merge_tolerance, scmap)
        pf.provenance = [cli.provenance_entry(PROG, args.argv, [inp])]
        data = poly.dumps(pf)
    _summarise(pf, entity_types, msgs)
    cli.write_output(args.output, data)


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
