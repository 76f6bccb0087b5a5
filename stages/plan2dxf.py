"""NAME
    plan2dxf - make a 2D floor plan a 3D model: walls, openings, glass, columns, slabs

SYNOPSIS
    plan2dxf [options] [PLAN.dxf ...] [--rules PLAN.planmap] [-o MODEL.dxf]

DESCRIPTION
    Most architects' DXF files are floor plans: lines at z = 0 that dxf2poly
    rightly refuses (exit 3). plan2dxf reads such a plan and writes the storey
    it draws as a 3D DXF of 3DFACE and MESH entities, with $INSUNITS, so
    that the rest of the chain (dxf2poly, dxf2sc, ...) reads it unchanged
    and a CAD program opens it for checking. The faces are on layers named
    for what they are, which dxf2sc's NCS/AIA defaults give their materials:
      A-WALL       wall faces, full height, and the tops no ceiling covers
      A-WALL-HEAD  the wall above a doorway or window, and its soffit
      A-WALL-SILL  the wall below a window, and its sill
      A-WALL-JAMB  the sides of an opening through a wall
      A-GLAZ       window panes, and free-standing glass floor to ceiling
      A-COLS       columns
      A-FLOR       the floor slab, facing up, at z = 0 (and each upper storey's)
      A-FLOR-EDGE  the edge of a slab between two storeys, round it and its stair openings
      A-FLOR-POOL  a pool's floor and sides, --pool-depth below the floor
      A-FLOR-STRS  the steps of a stair up to the storey above
      A-CLNG       the ceiling, facing down, at the storey height

    What the lines are. Each curve (LINE, ARC, CIRCLE, LWPOLYLINE, 2D
    POLYLINE, ELLIPSE, SPLINE, also inside blocks) gets the role of the
    first rule that matches its layer, block or colour: the rules of
    --rules first, then the built-in defaults
    (walklib/dxf/plan_defaults.planmap; format: schemas/planmap.md).
    These ignore annotation (*DIM*, *TEXT*, *NOTE*, *PATT*, ...),
    furniture and fixtures (*FURN*, *CASE*, *FIXT*, ...), other
    disciplines (E-*, M-*, P-*, ...) and the structure below the floor or
    above the ceiling (footings, stem walls, beams); then take the NCS/AIA
    names (A-WALL, A-DOOR, A-GLAZ, A-COLS, A-FLOR, A-CLNG, A-ROOF, S-COLS,
    S-WALL, A-FLOR-STRS, A-STRS) and the words plans use (wall, door,
    opening, header, glass, glaz, crystal, window, column, stair, pool,
    water, floor, footprint, slab, ceiling, roof, projection). A layer
    bound from an external reference (HOUSE$0$A-WALL, HOUSE|A-WALL)
    matches by its own name too. Text, dimensions and hatches
    are never geometry. What was ignored is named by layer and entity
    count on stderr.

    Walls. The wall lines are healed and joined into the wall poché, the
    regions between a wall's two faces: ends within --heal-tolerance are
    snapped together or onto the line they stop short of, crossings and
    self-intersections noded, and two open ends of parallel lines within
    --max-wall-thickness (a wall's faces ending at a doorway with no jamb
    drawn) closed; each repair is counted. Regions thinner than
    --max-wall-thickness between wall lines are poché, wider ones rooms.
    A wall line with no second face (a plan drawn in single lines) becomes
    a wall --wall-thickness thick about it; an overshoot past a corner
    shorter than --max-wall-thickness is dropped. Walls rise to
    --storey-height.

    Openings. From each wall end, the gap in front of it runs to the next
    wall (at most --max-opening away). A gap bridged by a door symbol (a
    swing arc or leaf on a door layer within a wall thickness of it) or by
    an opening layer's line is a doorway up to --door-head, wall closed
    above; a gap that glass crosses, or one on an opening layer with no
    swing arc in an outside wall (plans that draw windows there), is a
    window from --sill to --window-head, wall below and above. A gap whose
    door or opening lines draw two leaves side by side, offset across the
    wall and staggered along it, with no swing arc, is a sliding door (a
    doorway, whatever its layer and whether the wall is an outside one).
    Glass drawn along a continuous wall is a window cut into it. A gap that
    nothing bridges is left open to the full height. A door swing where the
    walls leave no gap for it (a door in a run of glass, or between glass
    and a wall, as the pavilion's entrances) is a doorway along its shut
    leaves, carried on to the wall, column or glass each end stops short of
    (within --max-wall-thickness): open to --door-head and, above it, glass
    to the ceiling where the drawing runs glass across the doorway, else
    nothing (a full-height glass door). Glass standing free is glazing from
    the floor to the storey height, stopping at such doorways; the two
    lines of a pane make one face.

    Columns, floor, ceiling, rooms. Closed outlines, circles or lines that
    enclose regions on column layers are columns to the storey height. The
    floor is the region of the floor and footprint layers (closed outlines,
    or lines that enclose regions, such as a tile pattern), else the
    outline of the walls; the ceiling the region of the ceiling, roof and
    overhead-projection layers, else the floor. Rooms are the regions that
    walls, openings, columns and glass enclose; they are counted.

    Pools. Closed outlines on pool or water layers, and the regions that
    the floor layers (with the walls) surround but do not pave (the
    pavilion's two pools), get no floor slab: their floor lies
    --pool-depth below, with sides down to it (--pool-depth 0: no floor
    there at all, a void).

    Storeys. Several plans are the storeys of one building, the lowest
    first (plan2dxf L1.dxf L2.dxf, as exports write one file a level). A
    plan whose layer names begin with a storey's tag for two or more
    storeys (L1-A-WALL and L2-A-WALL; also L01_, LEVEL 1-, FL1-, 01- and
    the like) is split into them, lowest number first, each read by its
    layers' names without the tag; its untagged layers are ignored and
    named. One plan with --storeys N is N storeys alike. Each storey is built from its
    plan as above and stands --slab-thickness above the ceiling of the one
    below: the slab between them is the lower storey's ceiling and the
    upper one's floor, less an opening over every stair the lower plan
    draws (the closed outlines or regions its stair layers enclose). Where
    the lower plan draws the stair's treads (three or more pieces of one
    size in a row that its lines cut the stair into), they become steps,
    rising evenly to the storey above, towards +x (else +y) along the
    flight, so that a visitor can walk up; else the opening is left
    alone. The plans must be in the same units.

    Units come from $INSUNITS unless the geometry contradicts it: the wall
    thickness, the door swings' width and the plan's size are tried in the
    header's unit and in m, mm, in, ft and cm, and the unit that makes the
    most of them plausible wins, with a message saying so (a house plan
    whose header says mm but whose walls are 3.5 and 6 apart is read in
    inches). --units overrides. Every length option is in metres whatever
    the plan's units.

    On stderr: the units, the layers by role, the share of the wall lines'
    length that became walls, each repair, the doors, windows and gaps left
    open, the glass, columns and rooms, the floor and ceiling, what was left
    out and what was ignored, by layer, and the faces written.

    Bad input: a plan in which no layer is recognised as walls exits 1 with
    one line naming the layers that hold lines and how to map them.

OPTIONS

FILES
    PLAN.dxf      a 2D AutoCAD DXF, any version ezdxf reads
    PLAN.planmap  layer rules (--rules), see schemas/planmap.md
    MODEL.dxf     the 3D model: R2013 DXF, 3DFACE and MESH entities; the same
                  plan and options always give the same bytes

EXAMPLES
    plan2dxf plan.dxf -o plan.3d.dxf
    plan2dxf --rules house.planmap --units in house.dxf -o house.3d.dxf
    plan2dxf --storey-height 3.2 --door-head 2.2 plan.dxf | dxf2poly - > plan.poly
    plan2dxf ground.dxf first.dxf -o house.3d.dxf
    plan2dxf --storeys 4 --slab-thickness 0.25 typical-floor.dxf -o tower.3d.dxf
    make path/to/PLAN.3d.walk

SEE ALSO
    dxf2poly(1), dxf2sc(1), walkinfo(1), schemas/planmap.md
"""
from __future__ import annotations

from formats import jsonl, planmap
from walklib import cli
from walklib.dxf import dxfscene
from walklib.dxf import plan

PROG = "plan2dxf"
_DEFAULT = plan.Settings()

# Settings fields with their option, declared once
_LENGTHS = [
    ("storey_height", "--storey-height", "Height of the walls, columns and free glass, and of "
     "the ceiling (metres)."),
    ("door_head", "--door-head", "Top of a doorway (metres above the floor)."),
    ("sill", "--sill", "Bottom of a window (metres above the floor)."),
    ("window_head", "--window-head", "Top of a window (metres above the floor)."),
    ("wall_thickness", "--wall-thickness", "Thickness of a wall drawn as a single line (metres)."),
    ("max_wall_thickness", "--max-wall-thickness", "The thickest wall: regions between wall "
     "lines thinner than this are walls, wider ones rooms (metres)."),
    ("max_opening", "--max-opening", "The widest gap in a wall that can be an opening (metres)."),
    ("heal_tolerance", "--heal-tolerance", "Wall line ends this close are joined (metres)."),
    ("min_room_area", "--min-room-area", "The smallest enclosed region counted as a room "
     "(square metres)."),
    ("pool_depth", "--pool-depth", "How far below the floor a pool's floor lies (metres); 0 "
     "leaves no floor there at all."),
    ("slab_thickness", "--slab-thickness", "Thickness of the slab between one storey's ceiling "
     "and the next one's floor (metres)."),
]
# May be 0
_NONNEGATIVE = {"pool_depth"}
_METAVAR = {"min_room_area": "M2"}

OPTIONS = [
    cli.Opt("input", nargs="*", default=["-"], metavar="PLAN.dxf",
            help="The 2D plan; - reads stdin. Several plans are the storeys of one building, "
                 "the lowest first."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the 3D DXF; - is stdout."),
    cli.Opt("--rules", metavar="FILE",
            help="Layer rules (.planmap), tried before the built-in NCS/AIA defaults."),
    cli.Opt("--units", choices=sorted(jsonl.UNITS_M), metavar="NAME",
            help="Units of the plan, overriding its $INSUNITS header and what its geometry "
                 "says."),
    *[cli.Opt(flag, type=float, default=getattr(_DEFAULT, key),
              metavar=_METAVAR.get(key, "M"), help=text)
      for key, flag, text in _LENGTHS],
    cli.Opt("--arc-angle", type=float, default=_DEFAULT.arc_angle, metavar="DEGREES",
            help="Largest angle one straight piece of an arc, circle or bulge may span."),
    cli.Opt("--storeys", type=int, default=1, metavar="N",
            help="Stack the one plan given N times, a storey a slab above the one below."),
]


def _settings(args) -> plan.Settings:
    """The options as Settings, each checked."""
    values = {key: getattr(args, key) for key, _, _ in _LENGTHS}
    for key, flag, _ in _LENGTHS:
        if key in _NONNEGATIVE and not values[key] >= 0.0:
            raise cli.StageError(f"{flag} {values[key]}: must be 0 or more", cli.EXIT_USAGE)
        if key not in _NONNEGATIVE and not values[key] > 0.0:
            raise cli.StageError(f"{flag} {values[key]}: must be more than 0", cli.EXIT_USAGE)
    if not 0.0 < args.arc_angle <= 90.0:
        raise cli.StageError(f"--arc-angle {args.arc_angle}: must be in (0, 90] degrees",
                             cli.EXIT_USAGE)
    if not values["sill"] < values["window_head"]:
        raise cli.StageError(f"--sill {values['sill']} must be below --window-head "
                             f"{values['window_head']}", cli.EXIT_USAGE)
    return plan.Settings(**values, arc_angle=args.arc_angle)


def _work(args, msgs: cli.Messages):
    settings = _settings(args)
    if args.storeys < 1:
        raise cli.StageError(f"--storeys {args.storeys}: must be 1 or more", cli.EXIT_USAGE)
    if args.storeys > 1 and len(args.input) > 1:
        raise cli.StageError("--storeys stacks one plan; several plans are already the "
                             "storeys", cli.EXIT_USAGE)
    if args.input.count("-") > 1:
        raise cli.StageError("only one plan can be read from stdin (-)", cli.EXIT_USAGE)
    rules = plan.default_rules()
    if args.rules:
        rules = cli.read_format(planmap, cli.read_input(args.rules)).then(rules)
    plans = []
    for path in args.input:
        inp = cli.read_input(path)
        plans.append((dxfscene.read_dxf(inp, msgs), inp.name))
    model = plan.storeys_to_model(plans, settings, rules, args.units, msgs, args.storeys)
    data = plan.model_dxf(model)
    for line in plan.describe(model, settings):
        msgs.info(line)
    cli.write_output(args.output, data)


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
