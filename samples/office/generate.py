"""An office building at the scale of the paper's Sitterson Hall model.

    python samples/office/generate.py [OUTDIR] [--storeys N] [--bays N]

writes OUTDIR/office.dxf, .path, .lum and .scmap (OUTDIR defaults to this
folder). Units are inches ($INSUNITS 1). Three storeys of a double-loaded
corridor with twelve bays a side: 67 rooms (offices, a ground-floor lobby
with columns, a first-floor conference room), a stairwell with one straight
flight per storey through an opening in each slab, windows in every bay and
at both corridor ends, and open doorways (a gap and a lintel, no leaf), so
that rooms see the corridor and the corridor sees into them. Furniture is
inserted blocks (a desk holding a drawer-unit block, mirrored in every other
bay; chairs; bookcases; a MINSERT row of chairs at the conference table);
troffers and corridor downlights are fixture INSERTs on 20 circuits (a
corridor half and a wing per storey, the stairwell, the conference room).

--storeys and --bays make a larger building of the same kind for scaling
benchmarks (walklib/measure/scale.py): more storeys (each with its six
circuits, the stair rising through all of them) and longer wings (more
bays a side, the stairwell in the last north bay); the defaults, 3 and 12,
are the sample. About 200 polygons a bay and storey.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass

from samples import dxfkit
from samples.dxfkit import Opening, Stop, box, rect, rect_minus

NAME = "office"
PROGRAM = "samples/office/generate.py"

# Plan dimensions, inches
BAYS, BAY = 12, 144.0
T, TE = 6.0, 12.0                       # interior and exterior wall thickness
DEPTH, CORRIDOR = 240.0, 72.0           # room depth, corridor width (clear)
STOREYS, STOREY, CEILING = 3, 144.0, 108.0
DOOR_W, DOOR_H = 36.0, 84.0
WIN_W, SILL, HEAD = 48.0, 30.0, 84.0
S0, S1 = TE, TE + DEPTH                 # south rooms, y
C0, C1 = S1 + T, S1 + T + CORRIDOR      # corridor, y
N0, N1 = C1 + T, C1 + T + DEPTH         # north rooms, y
WIDTH = N1 + TE
X0, X1 = TE, TE + BAYS * BAY - T        # clear x of the corridor
LENGTH = X1 + TE
# The stairwell: north bay 11; two lanes, flights alternate between them
RISERS, RISE, TREAD = 18, 8.0, 11.0
FLIGHT_Y0 = N0 + 24.0
FLIGHT_Y1 = FLIGHT_Y0 + (RISERS - 1) * TREAD
LANES = [(X1 - 132.0, X1 - 90.0), (X1 - 84.0, X1 - 42.0)]
EYE = 64.0
# What one storey's circuits light, in circuit order
PARTS = ["corridor-west", "corridor-east", "south-west", "south-east",
         "north-west", "north-east"]


@dataclass
class Room:
    """A room of one storey: bays i0..i1 on the south ('S') or north ('N') side."""

    kind: str          # office, lobby, conference, stair
    side: str
    i0: int
    i1: int
    storey: int
    circuit: str

    @property
    def box(self) -> tuple[float, float, float, float]:
        x0 = TE + self.i0 * BAY
        x1 = TE + (self.i1 + 1) * BAY - T
        y0, y1 = (S0, S1) if self.side == "S" else (N0, N1)
        return x0, y0, x1, y1

    @property
    def mirrored(self) -> bool:
        return self.i0 % 2 == 1


def circuit_of(storey: int, part: str) -> str:
    """C01..C18: a corridor half and a wing per storey; C19 stair; C20 conference
    (for the sample's 3 storeys; 6 a storey, then the stair and the conference room)."""
    last = len(PARTS) * STOREYS + 2
    special = {"stair": last - 1, "conference": last}
    digits = max(2, len(str(last)))
    if part in special:
        return f"C{special[part]:0{digits}d}"
    return f"C{len(PARTS) * storey + PARTS.index(part) + 1:0{digits}d}"


def configure(storeys: int = 3, bays: int = 12) -> None:
    """Size the building: `storeys` storeys of `bays` bays a side (the sample: 3, 12)."""
    global STOREYS, BAYS, X1, LENGTH, LANES, CIRCUIT_LABELS
    if storeys < 2 or bays < 12:
        raise ValueError("the office needs at least 2 storeys and 12 bays")
    STOREYS, BAYS = storeys, bays
    X1 = TE + BAYS * BAY - T
    LENGTH = X1 + TE
    LANES = [(X1 - 132.0, X1 - 90.0), (X1 - 84.0, X1 - 42.0)]
    CIRCUIT_LABELS = {circuit_of(k, part): f"Floor {k + 1} {part.replace('-', ' ')}"
                      for k in range(STOREYS) for part in PARTS}
    CIRCUIT_LABELS.update({circuit_of(0, "stair"): "Stairwell",
                           circuit_of(0, "conference"): "Conference room"})


CIRCUIT_LABELS = {circuit_of(k, part): f"Floor {k + 1} {part.replace('-', ' ')}"
                  for k in range(STOREYS) for part in PARTS}
CIRCUIT_LABELS.update({"C19": "Stairwell", "C20": "Conference room"})


def rooms_of(storey: int) -> list[Room]:
    """The rooms of a storey, south side west to east, then north."""
    def wing(side, i):
        return circuit_of(storey, ("south-" if side == "S" else "north-")
                          + ("west" if i < BAYS // 2 else "east"))
    south: list[Room] = []
    i = 0
    while i < BAYS:
        if storey == 0 and i == 0:
            south.append(Room("lobby", "S", 0, 1, storey, wing("S", 0)))
            i += 2
        elif storey == 1 and i == 5:
            south.append(Room("conference", "S", 5, 6, storey, circuit_of(storey, "conference")))
            i += 2
        else:
            south.append(Room("office", "S", i, i, storey, wing("S", i)))
            i += 1
    north = [Room("office", "N", i, i, storey, wing("N", i)) for i in range(BAYS - 1)]
    north.append(Room("stair", "N", BAYS - 1, BAYS - 1, storey, circuit_of(storey, "stair")))
    return south + north


def doors_of(room: Room) -> list[tuple[float, float]]:
    """The doorways' x ranges in the room's corridor wall."""
    x0, _, x1, _ = room.box
    if room.kind == "conference":
        return [(x0 + 24, x0 + 24 + DOOR_W), (x1 - 24 - DOOR_W, x1 - 24)]
    if room.kind == "lobby":
        return [(x0 + 105, x0 + 177)]
    if room.kind == "stair":
        return [(x1 - 4 - DOOR_W, x1 - 4)]
    return [(x1 - 12 - DOOR_W, x1 - 12)]


def windows_of(room: Room) -> list[tuple[float, float]]:
    """One window a bay, centred on the bay."""
    out = []
    for i in range(room.i0, room.i1 + 1):
        cx = TE + i * BAY + (BAY - T) / 2
        out.append((cx - WIN_W / 2, cx + WIN_W / 2))
    return out


def flight_lane(storey: int) -> tuple[float, float] | None:
    """The lane of the flight rising from this storey (None on the top one)."""
    return LANES[storey % 2] if storey < STOREYS - 1 else None


def stair_hole(lane) -> tuple[float, float, float, float]:
    """The slab opening over a flight: 2 in clear of its sides."""
    return lane[0] - 2.0, FLIGHT_Y0 - 4.0, lane[1] + 2.0, FLIGHT_Y1


# ---------------------------------------------------------------- blocks

def define_blocks(kit: dxfkit.Kit) -> None:
    """Desk (with a nested drawer unit), chair, bookcase, the two luminaires."""
    # Drawer unit: a carcass and three drawer fronts standing proud of it
    blk = kit.block("DRAWER-UNIT")
    box(blk, 0, 0, 0, 15, 24, 26, "0", skip=("bottom",))
    for j in range(3):
        z0 = 1.0 + j * 8.3
        blk.face([(1, -0.25, z0), (14, -0.25, z0), (14, -0.25, z0 + 7.8),
                  (1, -0.25, z0 + 7.8)], "0")
    kit.close("DRAWER-UNIT", blk)
    # Desk: a top, an end panel, a modesty panel and the drawer unit
    blk = kit.block("DESK")
    box(blk, 0, 0, 27.5, 60, 30, 29, "0")
    box(blk, 0, 1, 0, 1, 29, 27.5, "0", skip=("bottom", "top"))
    box(blk, 2, 27, 8, 43, 28, 26, "0")
    blk.insert("DRAWER-UNIT", (44, 2, 0), "0")
    kit.close("DESK", blk)
    # Chair: base, post, seat and back
    blk = kit.block("CHAIR")
    box(blk, 0, 0, 0, 18, 18, 2, "0", skip=("bottom",))
    box(blk, 7.5, 7.5, 2, 10.5, 10.5, 17, "0", skip=("bottom", "top"))
    box(blk, 0, 0, 17, 18, 18, 20, "0")
    box(blk, 0, 16, 22, 18, 18, 38, "0")
    kit.close("CHAIR", blk)
    # Bookcase: a closed carcass with two shelf lips on its front (y = 0)
    blk = kit.block("BOOKCASE")
    box(blk, 0, 0, 0, 36, 12, 72, "0", skip=("bottom",))
    for j in range(2):
        z = 24.0 + j * 24.0
        box(blk, 1, -1, z, 35, 0, z + 1.0, "0", skip=("north",))
    kit.close("BOOKCASE", blk)
    dxfkit.troffer(kit)
    dxfkit.luminaire(kit, "DOWNLIGHT", 0.2, 0.2, 0.08)


def place(room: Room, u: float, v: float, z: float, rotation: float = 0.0):
    """World point, rotation and X scale of a block placed in a room's frame.

    The frame: u from the room's west wall, v from its exterior wall, as a
    south room sees it; odd bays are mirrored, north rooms turned 180 deg.
    """
    x0, y0, x1, y1 = room.box
    x, y, xscale = x0 + u, y0 + v, 1.0
    if room.mirrored:
        x, rotation, xscale = x0 + x1 - x, -rotation, -1.0
    if room.side == "N":
        x, y, rotation = x0 + x1 - x, y0 + y1 - y, rotation + 180.0
    return (x, y, z), rotation % 360.0, xscale


# ---------------------------------------------------------------- storeys

def draw_storey(kit: dxfkit.Kit, k: int) -> None:
    """Walls, openings, slab, ceilings, stairs, furniture and lights of storey k."""
    msp = kit.model
    z = k * STOREY
    zc = z + CEILING
    rooms = rooms_of(k)
    floors = []
    # Rooms: walls with doorways and windows, ceilings, furniture, fixtures
    for room in rooms:
        x0, y0, x1, y1 = room.box
        ext, cor = ("S", "N") if room.side == "S" else ("N", "S")
        openings = [Opening(cor, a, b, z, z + DOOR_H) for a, b in doors_of(room)]
        openings += [Opening(ext, a, b, z + SILL, z + HEAD) for a, b in windows_of(room)]
        dxfkit.room_walls(msp, x0, y0, x1, y1, z, z + STOREY, openings, "A-WALL")
        # Doorways through the corridor wall, windows through the exterior wall
        y_cor, y_ext = (y1, y0) if room.side == "S" else (y0, y1)
        into_cor, out = (T, -TE) if room.side == "S" else (-T, TE)
        for a, b in doors_of(room):
            dxfkit.reveals(msp, (a, y_cor), (b, y_cor), (0.0, into_cor), z, z + DOOR_H,
                           "A-WALL", floor_layer="A-FLOR")
        for a, b in windows_of(room):
            dxfkit.reveals(msp, (a, y_ext), (b, y_ext), (0.0, out), z + SILL, z + HEAD,
                           "A-WALL", glazing="A-GLAZ")
        floor, ceiling = [(x0, y0, x1, y1)], [(x0, y0, x1, y1)]
        if room.kind == "stair":
            floor, ceiling = stairwell(msp, room, k)
        floors += [rect(*r, z) for r in floor]
        for r in ceiling:
            msp.face(rect(*r, zc, up=False), "A-CLNG")
        furnish(msp, room, z)
    # The corridor: doorways on both sides, a window at each end
    openings = [Opening("S" if r.side == "S" else "N", a, b, z, z + DOOR_H)
                for r in rooms for a, b in doors_of(r)]
    ends = ((C0 + C1) / 2 - WIN_W / 2, (C0 + C1) / 2 + WIN_W / 2)
    openings += [Opening(s, *ends, z + SILL, z + HEAD) for s in "WE"]
    dxfkit.room_walls(msp, X0, C0, X1, C1, z, z + STOREY, openings, "A-WALL")
    dxfkit.reveals(msp, (X0, ends[0]), (X0, ends[1]), (-TE, 0.0), z + SILL, z + HEAD,
                   "A-WALL", glazing="A-GLAZ")
    dxfkit.reveals(msp, (X1, ends[0]), (X1, ends[1]), (TE, 0.0), z + SILL, z + HEAD,
                   "A-WALL", glazing="A-GLAZ")
    floors.append(rect(X0, C0, X1, C1, z))
    msp.face(rect(X0, C0, X1, C1, zc, up=False), "A-CLNG")
    for i in range(BAYS):
        part = "corridor-west" if i < BAYS // 2 else "corridor-east"
        at = (TE + i * BAY + (BAY - T) / 2, (C0 + C1) / 2, zc)
        dxfkit.fixture(msp, "DOWNLIGHT", at, circuit_of(k, part), "downlight")
    # The floor slab: one polyface a storey
    msp.polyface(floors, "A-FLOR")
    # The exterior: outer faces of the storey, windows cut through
    windows = [Opening(r.side, a, b, z + SILL, z + HEAD) for r in rooms for a, b in windows_of(r)]
    windows += [Opening(s, *ends, z + SILL, z + HEAD) for s in "WE"]
    dxfkit.room_walls(msp, 0.0, 0.0, LENGTH, WIDTH, z, z + STOREY, windows, "A-WALL-EXTR",
                      inward=False)


def stairwell(msp: dxfkit.Sheet, room: Room, k: int):
    """The flight rising from storey k and the slab openings; returns the
    floor and ceiling rectangles of the stair room."""
    z = k * STOREY
    x0, y0, x1, y1 = room.box
    floor = [(x0, y0, x1, y1)]
    ceiling = [(x0, y0, x1, y1)]
    if k > 0:  # the opening over the flight from the storey below
        floor = rect_minus(x0, y0, x1, y1, stair_hole(flight_lane(k - 1)))
    lane = flight_lane(k)
    if lane is not None:
        hole = stair_hole(lane)
        ceiling = rect_minus(x0, y0, x1, y1, hole)
        # The opening's slab edges, facing into it
        dxfkit.room_walls(msp, *hole, z + CEILING, z + STOREY, [], "A-FLOR")
        # Steps: SOLIDs with thickness, each a riser high, stacked tread on tread
        for j in range(RISERS - 1):
            ya = FLIGHT_Y0 + j * TREAD
            msp.solid(lane[0], ya, lane[1], ya + TREAD, z + j * RISE, RISE, "A-STRS")
    return floor, ceiling


def furnish(msp: dxfkit.Sheet, room: Room, z: float) -> None:
    """Furniture and ceiling fixtures of one room."""
    x0, y0, x1, y1 = room.box
    zc = z + CEILING
    cx = (x0 + x1) / 2
    if room.kind == "stair":
        dxfkit.fixture(msp, "TROFFER-2X4", (x1 - 20, (y0 + y1) / 2, zc), room.circuit,
                       "2x4-troffer")
        return
    # Troffers in rows across the room, one a bay and row
    for v in (70.0, 170.0):
        y = y0 + v if room.side == "S" else y1 - v
        for i in range(room.i0, room.i1 + 1):
            bx = TE + i * BAY + (BAY - T) / 2
            dxfkit.fixture(msp, "TROFFER-2X4", (bx, y, zc), room.circuit, "2x4-troffer")
    if room.kind == "office":
        msp.insert("DESK", *_placed(room, 10, 40, z))
        msp.insert("CHAIR", *_placed(room, 30, 74, z))
        msp.insert("BOOKCASE", *_placed(room, 14, 150, z, 90.0, "Q-CASE"))
    elif room.kind == "lobby":
        msp.insert("DESK", *_placed(room, 110, 60, z))
        for u in (60.0, 222.0):
            for v in (80.0, 170.0):
                msp.column((x0 + u, y0 + v), 8.0, z, CEILING, "A-COLS")
    elif room.kind == "conference":
        conference_table(msp, cx, (y0 + y1) / 2, z)


def _placed(room, u, v, z, rotation=0.0, layer="I-FURN"):
    """`place` as the positional arguments of Sheet.insert after the block."""
    at, rot, xscale = place(room, u, v, z, rotation)
    return at, layer, rot, xscale


def conference_table(msp: dxfkit.Sheet, cx: float, cy: float, z: float) -> None:
    """An elliptical table top (one MESH of n-gons), two pedestals and a
    MINSERT row of chairs on each side."""
    n, ax, ay, z0, z1 = 16, 96.0, 30.0, z + 27.0, z + 29.0
    ring = [(cx + ax * math.cos(2 * math.pi * i / n), cy + ay * math.sin(2 * math.pi * i / n))
            for i in range(n)]
    vertices = [(x, y, z0) for x, y in ring] + [(x, y, z1) for x, y in ring]
    faces = [list(range(n, 2 * n)), list(reversed(range(n)))]
    faces += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    msp.mesh(vertices, faces, "I-FURN")
    for px in (cx - 50, cx + 50):
        box(msp, px - 6, cy - 6, z, px + 6, cy + 6, z0, "I-FURN", skip=("bottom", "top"))
    msp.insert("CHAIR", (cx - 90, cy + 34, z), "I-FURN", grid=(1, 5, 0.0, 36.0))
    msp.insert("CHAIR", (cx + 90, cy - 34, z), "I-FURN", rotation=180.0,
               grid=(1, 5, 0.0, 36.0))


def draw(kit: dxfkit.Kit) -> None:
    define_blocks(kit)
    for k in range(STOREYS):
        draw_storey(kit, k)
    kit.model.face(rect(0.0, 0.0, LENGTH, WIDTH, STOREYS * STOREY), "A-ROOF")


# ---------------------------------------------------------------- side files

def path_records() -> list[dict]:
    """Along the ground-floor corridor, into two offices, up the stairwell."""
    yc = (C0 + C1) / 2
    south = [r for r in rooms_of(0) if r.side == "S" and r.i0 == 3][0]
    north = [r for r in rooms_of(0) if r.side == "N" and r.i0 == 8][0]
    ds = sum(doors_of(south)[0]) / 2
    dn = sum(doors_of(north)[0]) / 2
    dst = sum(doors_of(rooms_of(0)[-1])[0]) / 2
    lane = LANES[0]
    xl = (lane[0] + lane[1]) / 2
    e, top = EYE, STOREY + EYE
    stops = [
        Stop((60.0, yc, e), (600.0, yc, e), 2.0, {"C01": 1.0, "C02": 1.0}),
        Stop((ds, yc, e), (ds, S0, e)),
        Stop((ds, C0 - T - 20, e), (ds - 40, S0, e)),
        Stop((ds - 40, 120.0, e), (ds - 40, S0, e), 4.0, {"C01": 0.4}),
        Stop((ds, C0 + 10, e), (dn, yc, e)),
        Stop((dn, yc, e), (dn, N1, e), 0.0, {"C01": 1.0}),
        Stop((dn, N0 + 20, e), (dn - 40, N1, e)),
        Stop((dn - 40, 460.0, e), (dn - 40, N1, e), 3.0, {"C02": 0.5}),
        Stop((dn, C1 - 10, e), (dst, yc, e)),
        Stop((dst, yc, e), (dst, N1, e)),
        Stop((dst, FLIGHT_Y0 - 14, e), (xl, FLIGHT_Y0 - 14, e)),
        Stop((xl, FLIGHT_Y0 - 10, e), (xl, FLIGHT_Y1, top)),
        Stop((xl, FLIGHT_Y1, top), (xl, N1, top)),
        Stop((xl + 30, N1 - 14, top), (LANES[1][1], FLIGHT_Y0, top), 5.0,
             {circuit_of(0, "stair"): 1.0, "C07": 1.0, "C08": 0.6}),
    ]
    return dxfkit.tour(stops, speed=64.0)


def lum_types() -> list[dict]:
    return [
        {"type": "2x4-troffer", "lumens": 3200.0, "color": [1.0, 0.94, 0.86],
         "distribution": {"kind": "diffuse"}},
        {"type": "downlight", "lumens": 1100.0, "color": [1.0, 0.9, 0.78],
         "distribution": {"kind": "diffuse"}},
    ]


def generate(outdir: str, storeys: int = 3, bays: int = 12) -> str:
    """Write the sample (or, with other storeys and bays, a building like it)
    into outdir; return the summary line."""
    configure(storeys, bays)
    kit = dxfkit.Kit("in")
    draw(kit)
    base = os.path.join(outdir, NAME)
    dxfkit.save(kit.doc, base + ".dxf")
    dxfkit.write_path(base + ".path", PROGRAM, "in", path_records())
    dxfkit.write_lum(base + ".lum", PROGRAM, lum_types(),
                     [{"name": c, "level": 1.0, "label": CIRCUIT_LABELS[c]}
                      for c in sorted(CIRCUIT_LABELS)])
    dxfkit.write_scmap(base + ".scmap", PROGRAM, dxfkit.SCMAP_RULES)
    n_rooms = sum(1 for k in range(STOREYS) for r in rooms_of(k) if r.kind != "stair")
    return dxfkit.summary(NAME, kit.model, f"{STOREYS} storeys, {n_rooms} rooms, "
                          f"{len(CIRCUIT_LABELS)} circuits")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0])
    parser.add_argument("outdir", nargs="?", default=os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--storeys", type=int, default=3, help="storeys (at least 2)")
    parser.add_argument("--bays", type=int, default=12, help="bays a side (at least 12)")
    args = parser.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    try:
        print(generate(args.outdir, args.storeys, args.bays), file=sys.stderr)
    except ValueError as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
