"""NAME
    mkpath - a viewer tour through every room, from the cells and portals

SYNOPSIS
    mkpath MODEL.partition MODEL.cell MODEL.poly MODEL.sc [--start X,Y,Z|ROOM]
           [--eye-height M] [--speed M/S] [--stop S] [options] [-o MODEL.tour.path]

DESCRIPTION
    mkpath writes the viewer path of a walk through the building for a
    model that has none drawn by hand: it starts in a room, walks to every
    room that can be walked to, stands in each long enough for the
    display's adaptive refinement, passes each doorway through its middle,
    at eye height above the floor it stands on, at a walking pace, and
    turns smoothly. render(1) plays it like any .path.

    Rooms and doorways. The cells of the partition are pieces of rooms.
    A portal piece (schemas/cell.md) that covers at least half of the
    larger of its two cells' faces is the virtual wall between two cells
    of one room; one larger than a door (wider than --door-width's most,
    taller than --door-height's most, or on a floor or ceiling and at
    least a door's least width both ways, such as a stair's opening in a
    slab) joins two rooms into one. The pieces left between two such
    groups of cells on one plane are joined (a doorway seen by a stack of
    cells, such as the steps of a stair, is one opening) and each is then
    a doorway when its size is within --door-width and --door-height, and
    closed when smaller (windows, gaps, the hollows of walls). A group of
    cells is a room when at least --min-room-area of it can be stood on;
    the others (the reveal of a doorway through a thick wall, wall
    hollows, voids above ceilings) are walked through or never entered.

    Standing. Each cell is sampled on a grid of about --grid. A sample
    stands on the first upward-facing opaque polygon (within 30 degrees of
    level) below the cell's top when the eye, --eye-height above it, is in
    the cell, nothing lies within --headroom above the floor and nothing
    within --clearance around the eye or the knee (twice --step up).
    Where the model's lowest floors (those within 0.5 m of the lowest)
    face down by most of their area, as in exports that draw every surface
    facing out of its zone (EnergyPlus, ESP-r), a level polygon facing
    either way is a floor; stderr says so.

    Walking. A person can walk straight from one eye position to another
    when the eye line and a knee line, at the middle of the body and
    --clearance to either side, meet no opaque polygon, the sides of the
    body are clear from eye to knee, and every 0.2 m the first thing
    straight down from the middle and from the feet (half the clearance
    out) is a floor, the eye is within --step of its height above it, and
    no step is higher than --step. Stairs are walked so, and the rooms of
    other storeys that they reach are visited; rooms that can be reached
    only by higher steps, a ladder or a lift (or not at all) are skipped,
    each named on stderr.

    The route. The standing samples of a room are joined to their
    neighbours (within 2.5 grid steps) that can be walked to; a doorway is
    crossed only from a point straight in front of its middle, through its
    middle at eye height (the middle of its widest chord there), to a
    point straight behind it. The tour stops in each room at the sample
    nearest the centre of those that can be walked to. From the start room
    (--start; by default the largest room, by standing area, of the most
    rooms that can walk to each other) it goes to the nearest room not yet visited by walking distance, until
    none is left, each way straightened where a direct walk is possible
    and its corners rounded. At a stop the viewer faces the way it came
    in, into the room (in the start room: its farthest point in view),
    stands --stop seconds and turns on the spot to the way out.

    Keys. A key at every corner and at most 0.5 m apart; the gaze looks at
    the point of the way --look-ahead further on, so that turns begin
    before a corner, and turns at most 30 degrees between two keys; a key's
    time is the walk at --speed or the turn at --turn-rate, whichever is
    the longer. The .path format joins the keys by Catmull-Rom splines.

    On stderr: the rooms found, visited and skipped, the doorways crossed,
    the length and duration of the walk, and the time taken. The same
    inputs give the same bytes.

OPTIONS

FILES
    MODEL.partition (schemas/partition.md) and MODEL.cell (schemas/cell.md,
    a whole run, not a shard) of the model; MODEL.poly (schemas/poly.md)
    and MODEL.sc (schemas/sc.md), whose opaque polygons are the walls and
    floors. The output is a walkthrough.path (schemas/path.md) in the
    model's units: key and stop records, no circuit changes or refinement
    rules (render's defaults apply).

EXAMPLES
    mkpath office.partition office.cell office.poly office.sc -o office.tour.path
    mkpath --start 2 --stop 5 threeroom.partition threeroom.cell threeroom.poly \\
           threeroom.sc > threeroom.tour.path
    render office.display office.tour.path -o frames/

SEE ALSO
    render(1), cells(1), partition(1), walkinfo(1), schemas/path.md
"""
from __future__ import annotations

import time

from formats import cell, partition, path, poly, sc
from walklib import cli
from walklib.visibility import tour
from walklib.visibility.cells import opaque_mask

PROG = "mkpath"
WALKER = tour.Walker()
SHOWN_SKIPPED = 10   # rooms named one by one on stderr


def _range(text: str) -> tuple[float, float]:
    low, sep, high = text.partition(":")
    values = float(low), float(high)
    if not sep or not 0 < values[0] <= values[1]:
        raise ValueError(text)
    return values


def _start(text: str):
    if "," not in text:
        return int(text)
    values = [float(v) for v in text.split(",")]
    if len(values) != 3:
        raise ValueError(text)
    return values


def _range_text(r: tuple[float, float]) -> str:
    return f"{r[0]:g}:{r[1]:g}"


OPTIONS = [
    cli.Opt("partition", metavar="MODEL.partition", help="The model's cells."),
    cli.Opt("cell", metavar="MODEL.cell", help="The cells' portals (a whole run of cells)."),
    cli.Opt("poly", metavar="MODEL.poly", help="The model's polygons."),
    cli.Opt("sc", metavar="MODEL.sc", help="Surface attributes: which polygons are opaque."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .path file; - is stdout."),
    cli.Opt("--start", type=_start, metavar="X,Y,Z|ROOM",
            help="Where the tour starts: the room of the standing point nearest to a point "
                 "(model units), or a room by its number (rooms are numbered by their lowest "
                 "cell, as the summary lists them); write --start=X,Y,Z when X is negative. "
                 "Default: see DESCRIPTION."),
    cli.Opt("--eye-height", type=float, default=WALKER.eye_height, metavar="M",
            help="The eye above the floor the viewer stands on (metres)."),
    cli.Opt("--headroom", type=float, default=WALKER.headroom, metavar="M",
            help="Clear height above the floor needed to stand (metres)."),
    cli.Opt("--step", type=float, default=WALKER.step, metavar="M",
            help="The highest step a walker takes, and how far the eye may stray from its "
                 "height above the floor on stairs (metres)."),
    cli.Opt("--clearance", type=float, default=WALKER.clearance, metavar="M",
            help="Free radius around the body (metres)."),
    cli.Opt("--grid", type=float, default=WALKER.grid, metavar="M",
            help="Spacing of the standing samples in each cell (metres)."),
    cli.Opt("--door-width", type=_range, default=_range_text(WALKER.door_width),
            metavar="MIN:MAX", help="The width of a doorway (metres)."),
    cli.Opt("--door-height", type=_range, default=_range_text(WALKER.door_height),
            metavar="MIN:MAX", help="The height of a doorway (metres)."),
    cli.Opt("--min-room-area", type=float, default=WALKER.min_room_area, metavar="M2",
            help="Standing area a group of cells needs to be a room (square metres)."),
    cli.Opt("--speed", type=float, default=WALKER.speed, metavar="M/S",
            help="Walking speed (metres a second)."),
    cli.Opt("--stop", type=float, default=WALKER.stop, metavar="S",
            help="Seconds the viewer stands still in each room (the display refines)."),
    cli.Opt("--turn-rate", type=float, default=WALKER.turn_rate, metavar="DEG/S",
            help="The fastest turn of the gaze (degrees a second)."),
    cli.Opt("--look-ahead", type=float, default=WALKER.look_ahead, metavar="M",
            help="How far along the way the gaze looks (metres)."),
    cli.Opt("--fov", type=float, default=WALKER.fov, metavar="DEG",
            help="Vertical field of view of the keys (degrees)."),
    cli.Opt("--fps", type=float, default=30.0, metavar="N",
            help="Frames per second that render draws by default."),
    cli.Opt("--name", default="tour", help="The path's name."),
]


def _walker(args) -> tour.Walker:
    """The walker of the command line; a value out of range is a usage error."""
    positive = {"--eye-height": args.eye_height, "--headroom": args.headroom,
                "--step": args.step, "--clearance": args.clearance, "--grid": args.grid,
                "--min-room-area": args.min_room_area, "--speed": args.speed,
                "--stop": args.stop, "--turn-rate": args.turn_rate,
                "--look-ahead": args.look_ahead, "--fps": args.fps}
    for flag, value in positive.items():
        if not value > 0:
            raise cli.StageError(f"{flag} {value:g}: must be more than 0", cli.EXIT_USAGE)
    if not 0 < args.fov < 180:
        raise cli.StageError(f"--fov {args.fov:g}: must be within (0, 180)", cli.EXIT_USAGE)
    return tour.Walker(args.eye_height, args.headroom, args.step, args.clearance, args.grid,
                       args.door_width, args.door_height, args.min_room_area, args.speed,
                       args.stop, args.turn_rate, args.look_ahead, args.fov)


def _work(args, msgs: cli.Messages):
    walker = _walker(args)
    inputs = [cli.read_input(name) for name in (args.partition, args.cell, args.poly, args.sc)]
    part, cf, pf, scf = (cli.read_format(module, i)
                         for module, i in zip((partition, cell, poly, sc), inputs))
    for name, units in ((inputs[0].name, part.units), (inputs[1].name, cf.units)):
        if units != pf.units:
            raise cli.StageError(f"{name}: units {units!r} differ from the .poly's "
                                 f"{pf.units!r}")
    opaque = opaque_mask(pf, scf, inputs[3].name, inputs[2].name)
    t0 = time.perf_counter()
    try:
        result = tour.plan(part, cf, pf, opaque, walker, args.start)
    except tour.TourError as exc:
        raise cli.StageError(str(exc)) from None
    elapsed = time.perf_counter() - t0
    own = cli.provenance_entry(PROG, args.argv, inputs)
    provenance = cli.chain_provenance([part.provenance, cf.provenance, pf.provenance,
                                       scf.provenance], own)
    walk = path.Path(pf.units, args.name, args.fps, result.events, provenance)
    data = path.dumps(walk)
    for room in result.skipped[:SHOWN_SKIPPED]:
        cells = result.rooms[room].cells
        msgs.warn(f"room {room} (cells {', '.join(map(str, cells[:6]))}"
                  f"{', ...' if len(cells) > 6 else ''}) cannot be walked to from room "
                  f"{result.order[0]}: skipped")
    if len(result.skipped) > SHOWN_SKIPPED:
        msgs.warn(f"{len(result.skipped) - SHOWN_SKIPPED} more rooms skipped")
    if result.floors_face_down:
        msgs.info("floors drawn facing down (surfaces face out of their zones, as energy-model "
                  "exports draw them): horizontal polygons facing either way are floors")
    msgs.info(f"{len(result.rooms)} rooms, {len(result.order)} visited from room "
              f"{result.order[0]}, {len(result.skipped)} skipped; "
              f"{len(result.doorways)} doorway openings crossed")
    msgs.info(f"{result.length:.1f} m walked in {walk.duration:.1f} s, "
              f"{len(walk.of(path.Key))} keys, {elapsed:.2f} s")
    msgs.info(", ".join(f"{k} {v}" for k, v in result.counts.items()))
    cli.write_output(args.output, data)


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
