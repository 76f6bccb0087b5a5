"""A hall at the scale of the paper's church model.

    python samples/hall/generate.py [OUTDIR]

writes OUTDIR/hall.dxf, .path, .lum and .scmap (OUTDIR defaults to this
folder). Units are feet ($INSUNITS 2). A main hall 80 x 50 ft and 36 ft high
with two rows of round columns, roof trusses, tall south windows of leaded
panes and a west window, pews in MINSERT rows either side of a centre aisle,
and a raised chancel at the east end (organ pipes, altar, choir chairs in
MINSERT rows, steps as SOLIDs). A lower north wing holds a furnished kitchen
(counters, wall cabinets, refrigerator, range, island, table), a vestry, an
office and a sacristy, each opening onto the hall through a doorway. Lights
on 13 circuits: pendants over the aisles and the nave, spotlights (fixture
blocks holding an AutoCAD spot LIGHT) and downlights on the chancel,
troffers in the side rooms and under-cabinet lights in the kitchen.
"""
from __future__ import annotations

import math
import os
import sys

from samples import dxfkit
from samples.dxfkit import Opening, Stop, box, box_quads, rect

NAME = "hall"
PROGRAM = "samples/hall/generate.py"

# The main hall: clear x in [1, 81], y in [1, 51]; walls 1 ft, partitions 0.5 ft
HX0, HY0, HX1, HY1, HH = 1.0, 1.0, 81.0, 51.0, 36.0
# The north wing: clear y in [52, 72], 10 ft high
WY0, WY1, WH = 52.0, 72.0, 10.0
WING = {  # room: (x0, x1, door x range, window x ranges, circuit)
    "kitchen": (1.0, 30.0, (24.0, 27.0), [(6.0, 10.0), (14.0, 18.0)], "C12"),
    "vestry": (30.5, 50.0, (32.0, 35.0), [(38.0, 42.0)], "C09"),
    "office": (50.5, 66.0, (58.0, 61.0), [(56.0, 60.0)], "C10"),
    "sacristy": (66.5, 81.0, (70.0, 73.0), [(72.0, 76.0)], "C11"),
}
DOOR_H = 7.0
NAVE_WINDOWS = [(6.0 + 10 * i, 10.0 + 10 * i) for i in range(7)]
NAVE_SILL, NAVE_HEAD = 6.0, 26.0
WEST_WINDOW, WEST_SILL, WEST_HEAD = (22.0, 30.0), 12.0, 30.0
STAGE = (65.0, 10.0, 81.0, 42.0, 3.0)      # x0, y0, x1, y1, height
PEW_ROWS, PEW_PITCH, PEW_FRONT = 18, 3.0, 58.0
COLUMN_XS = [10.0 + 10 * i for i in range(6)]
TRUSS_XS = [5.0 + 10 * i for i in range(8)]
EYE = 5.4

CIRCUITS = {
    "C01": "North aisle pendants", "C02": "South aisle pendants",
    "C03": "Nave pendants east", "C04": "Nave pendants west",
    "C05": "Chancel spots north", "C06": "Chancel spots centre",
    "C07": "Chancel spots south", "C08": "Chancel downlights",
    "C09": "Vestry", "C10": "Office", "C11": "Sacristy",
    "C12": "Kitchen ceiling", "C13": "Kitchen under-cabinet",
}


# ---------------------------------------------------------------- blocks

def define_blocks(kit: dxfkit.Kit) -> None:
    """Pew, chair, cabinet door, appliances and the luminaires."""
    # Pew, 10 ft long along x, its seat facing -y: end panels, seat, back,
    # a hymnal rack and a kneeler behind, two seat supports
    blk = kit.block("PEW")
    box(blk, 0, 0, 0, 0.2, 2.5, 3.2, "0", skip=("bottom",))
    box(blk, 9.8, 0, 0, 10, 2.5, 3.2, "0", skip=("bottom",))
    box(blk, 0.2, 0.3, 1.4, 9.8, 1.9, 1.55, "0", skip=("west", "east"))
    box(blk, 0.2, 2.2, 1.0, 9.8, 2.4, 3.0, "0", skip=("west", "east"))
    box(blk, 0.2, 2.4, 2.2, 9.8, 2.6, 2.5, "0", skip=("west", "east", "south"))
    box(blk, 0.2, 2.6, 0.3, 9.8, 2.95, 0.6, "0")
    for x in (3.3, 6.5):
        box(blk, x, 0.5, 0, x + 0.2, 1.7, 1.4, "0", skip=("bottom", "top"))
    kit.close("PEW", blk)
    # Chair, facing -y: seat, back, four legs
    blk = kit.block("CHAIR")
    box(blk, 0, 0, 1.4, 1.5, 1.5, 1.55, "0")
    box(blk, 0, 1.3, 1.55, 1.5, 1.5, 3.0, "0", skip=("bottom",))
    for x, y in ((0.05, 0.05), (1.3, 0.05), (0.05, 1.3), (1.3, 1.3)):
        box(blk, x, y, 0, x + 0.15, y + 0.15, 1.4, "0", skip=("bottom", "top"))
    kit.close("CHAIR", blk)
    # Cabinet door: one face, standing 0.02 ft proud of the carcass front
    blk = kit.block("CAB-DOOR")
    blk.face([(0, -0.02, 0), (1.3, -0.02, 0), (1.3, -0.02, 2.2), (0, -0.02, 2.2)], "0")
    kit.close("CAB-DOOR", blk)
    # Refrigerator: body and handle
    blk = kit.block("REFRIGERATOR")
    box(blk, 0, 0, 0, 3, 2.5, 6, "0", skip=("bottom",))
    box(blk, 2.6, -0.15, 2.5, 2.75, 0, 5.5, "0", skip=("north",))
    kit.close("REFRIGERATOR", blk)
    # Range: body, four burners standing on the hob, back guard
    blk = kit.block("RANGE")
    box(blk, 0, 0, 0, 2.5, 2.2, 3, "0", skip=("bottom",))
    for bx, by in ((0.3, 0.2), (1.5, 0.2), (0.3, 1.2), (1.5, 1.2)):
        blk.face(rect(bx, by, bx + 0.7, by + 0.7, 3.01), "0")
    box(blk, 0, 2.2, 0, 2.5, 2.4, 3.8, "0", skip=("bottom",))
    kit.close("RANGE", blk)
    # Pendant: rod, an octagonal shade (MESH) open below, its lens (MESH)
    blk = kit.block("PENDANT", attdefs=("CIRCUIT", "TYPE"))
    ring = [(0.9 * math.cos(math.pi * (2 * i + 1) / 8), 0.9 * math.sin(math.pi * (2 * i + 1) / 8))
            for i in range(8)]
    shade = [(x, y, 0.0) for x, y in ring] + [(x, y, 1.2) for x, y in ring]
    faces = [list(range(8, 16))] + [[i, (i + 1) % 8, 8 + (i + 1) % 8, 8 + i] for i in range(8)]
    blk.mesh(shade, faces, "0")
    blk.mesh([(x, y, 0.1) for x, y in ring], [list(reversed(range(8)))], "E-LITE-LENS")
    kit.close("PENDANT", blk)
    # Spotlight: a can on the ceiling holding a spot LIGHT aimed at the chancel
    blk = kit.block("SPOT", attdefs=("CIRCUIT", "TYPE"))
    for q in box_quads(-0.3, -0.3, -0.8, 0.3, 0.3, 0.0, skip=("top",)):
        blk.face(q, "0")
    blk.light((0, 0, -0.8), (24.0, 0.0, -32.2), 25.0, 45.0, "chancel spot", "E-LITE")
    kit.close("SPOT", blk)
    dxfkit.troffer(kit)
    dxfkit.luminaire(kit, "DOWNLIGHT", 0.2, 0.2, 0.08)
    dxfkit.luminaire(kit, "UNDERCAB", 0.9, 0.15, 0.03)


# ---------------------------------------------------------------- the building

def shell(msp: dxfkit.Sheet) -> None:
    """Walls, windows, doorways, floors, ceilings and roofs."""
    doors = {name: w[2] for name, w in WING.items()}
    # Main hall walls, facing in
    openings = [Opening("N", a, b, 0.0, DOOR_H) for a, b in doors.values()]
    openings += [Opening("S", a, b, NAVE_SILL, NAVE_HEAD) for a, b in NAVE_WINDOWS]
    openings.append(Opening("W", *WEST_WINDOW, WEST_SILL, WEST_HEAD))
    dxfkit.room_walls(msp, HX0, HY0, HX1, HY1, 0.0, HH, openings, "A-WALL")
    for a, b in doors.values():
        dxfkit.reveals(msp, (a, HY1), (b, HY1), (0.0, 1.0), 0.0, DOOR_H, "A-WALL",
                       floor_layer="A-FLOR")
    for a, b in NAVE_WINDOWS:
        dxfkit.reveals(msp, (a, HY0), (b, HY0), (0.0, -1.0), NAVE_SILL, NAVE_HEAD, "A-WALL")
        leaded_glass(msp, (a, HY0 - 0.5), (b, HY0 - 0.5), NAVE_SILL, NAVE_HEAD, 2, 5)
    a, b = WEST_WINDOW
    dxfkit.reveals(msp, (HX0, a), (HX0, b), (-1.0, 0.0), WEST_SILL, WEST_HEAD, "A-WALL")
    leaded_glass(msp, (HX0 - 0.5, a), (HX0 - 0.5, b), WEST_SILL, WEST_HEAD, 4, 6)
    # Main hall floor and ceiling: polyfaces of 5 ft tiles and panels
    grid = [(HX0 + 5 * i, HY0 + 5 * j, HX0 + 5 * (i + 1), HY0 + 5 * (j + 1))
            for j in range(10) for i in range(16)]
    msp.polyface([rect(*g, 0.0) for g in grid], "A-FLOR")
    msp.polyface([rect(*g, HH, up=False) for g in grid], "A-CLNG")
    wainscot(msp, doors.values())
    # Wing rooms
    for name, (x0, x1, door, windows, _) in WING.items():
        ops = [Opening("S", *door, 0.0, DOOR_H)]
        ops += [Opening("N", a, b, 3.0, 7.0) for a, b in windows]
        dxfkit.room_walls(msp, x0, WY0, x1, WY1, 0.0, WH, ops, "A-WALL")
        for a, b in windows:
            dxfkit.reveals(msp, (a, WY1), (b, WY1), (0.0, 1.0), 3.0, 7.0, "A-WALL",
                           glazing="A-GLAZ")
        msp.polyface([rect(x0, WY0, x1, WY1, 0.0)], "A-FLOR")
        msp.face(rect(x0, WY0, x1, WY1, WH, up=False), "A-CLNG")
    # Exterior faces: the hall rises above the wing, whose roof meets it at 11 ft
    out = [Opening("S", a, b, NAVE_SILL, NAVE_HEAD) for a, b in NAVE_WINDOWS]
    out.append(Opening("W", *WEST_WINDOW, WEST_SILL, WEST_HEAD))
    out.append(Opening("N", 0.0, HX1 + 1.0, 0.0, WH + 1.0))
    dxfkit.room_walls(msp, 0.0, 0.0, HX1 + 1.0, HY1 + 1.0, 0.0, HH + 1.0, out,
                      "A-WALL-EXTR", inward=False)
    out = [Opening("N", a, b, 3.0, 7.0) for w in WING.values() for a, b in w[3]]
    out.append(Opening("S", 0.0, HX1 + 1.0, 0.0, WH + 1.0))
    dxfkit.room_walls(msp, 0.0, HY1 + 1.0, HX1 + 1.0, WY1 + 1.0, 0.0, WH + 1.0, out,
                      "A-WALL-EXTR", inward=False)
    msp.face(rect(0.0, 0.0, HX1 + 1.0, HY1 + 1.0, HH + 1.0), "A-ROOF")
    msp.face(rect(0.0, HY1 + 1.0, HX1 + 1.0, WY1 + 1.0, WH + 1.0), "A-ROOF")


def wainscot(msp: dxfkit.Sheet, doors) -> None:
    """Raised panels, 3.6 ft wide, along the hall's south, west and north
    walls (the chancel's east wall is bare), clear of the doorways."""
    for i in range(20):
        a, b = HX0 + 0.2 + 4 * i, HX0 + 3.8 + 4 * i
        box(msp, a, HY0, 0.5, b, HY0 + 0.1, 3.5, "A-WALL", skip=("south",))
        if all(b < d0 - 0.2 or a > d1 + 0.2 for d0, d1 in doors):
            box(msp, a, HY1 - 0.1, 0.5, b, HY1, 3.5, "A-WALL", skip=("north",))
    for j in range(12):
        a, b = HY0 + 0.2 + 4 * j, HY0 + 3.8 + 4 * j
        box(msp, HX0, a, 0.5, HX0 + 0.1, b, 3.5, "A-WALL", skip=("west",))


def leaded_glass(msp: dxfkit.Sheet, a, b, bottom: float, top: float,
                 cols: int, rows: int) -> None:
    """A window's glass as one MESH of cols x rows panes, in the wall's middle."""
    vertices = []
    for j in range(rows + 1):
        z = bottom + (top - bottom) * j / rows
        for i in range(cols + 1):
            f = i / cols
            vertices.append((a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), z))
    faces = [[j * (cols + 1) + i, j * (cols + 1) + i + 1, (j + 1) * (cols + 1) + i + 1,
              (j + 1) * (cols + 1) + i] for j in range(rows) for i in range(cols)]
    msp.mesh(vertices, faces, "A-GLAZ")


def nave(msp: dxfkit.Sheet) -> None:
    """Columns, trusses, pews and the chancel."""
    for y in (12.0, 40.0):
        for x in COLUMN_XS:
            box(msp, x - 1.2, y - 1.2, 0.0, x + 1.2, y + 1.2, 1.0, "A-COLS", skip=("bottom",))
            msp.column((x, y), 1.0, 1.0, 33.0, "A-COLS")
            box(msp, x - 1.2, y - 1.2, 34.0, x + 1.2, y + 1.2, HH, "A-COLS", skip=("top",))
    # Trusses under the ceiling: a tie beam wall to wall and three posts
    for x in TRUSS_XS:
        box(msp, x - 0.4, HY0, 30.0, x + 0.4, HY1, 31.0, "A-ROOF", skip=("south", "north"))
        for y in (13.5, 26.0, 38.5):
            box(msp, x - 0.3, y - 0.3, 31.0, x + 0.3, y + 0.3, HH, "A-ROOF",
                skip=("bottom", "top"))
    # Pews facing east, in MINSERT rows either side of the centre aisle
    for y in (14.0, 28.0):
        msp.insert("PEW", (PEW_FRONT, y, 0.0), "I-FURN-SEAT", rotation=90.0,
                   grid=(PEW_ROWS, 1, PEW_PITCH, 10.0))
    # The chancel: a raised stage (polyface), two SOLID steps, altar, organ
    x0, y0, x1, y1, h = STAGE
    msp.polyface([rect(x0, y0, x1, y1, h),
                  [(x0, y1, 0), (x0, y0, 0), (x0, y0, h), (x0, y1, h)],
                  [(x0, y0, 0), (x1, y0, 0), (x1, y0, h), (x0, y0, h)],
                  [(x1, y1, 0), (x0, y1, 0), (x0, y1, h), (x1, y1, h)]], "A-FLOR-STAG")
    msp.solid(x0 - 3.0, 22.0, x0 - 1.5, 30.0, 0.0, h / 2, "A-STRS")
    msp.solid(x0 - 1.5, 22.0, x0, 30.0, h / 2, h / 2, "A-STRS")
    box(msp, 72.0, 23.0, h, 76.0, 29.0, h + 3.5, "I-FURN", skip=("bottom",))
    for rank, x in enumerate((79.5, 78.8, 78.1, 77.4)):
        for i in range(14):
            y = 12.2 + 2.0 * i + 0.7 * rank
            length = 6.0 + 10.0 * (1.0 - abs(y - 26.0) / 16.0) - 1.2 * rank
            msp.column((x, y), 0.3, h, length, "Q-CASE")
    for y in (21.0, 40.5):
        msp.insert("CHAIR", (68.0, y, h), "I-FURN-SEAT", rotation=270.0,
                   grid=(2, 4, 2.0, 2.2))
    # Extra chairs along the south wall, facing into the hall
    msp.insert("CHAIR", (62.0, 4.5, 0.0), "I-FURN-SEAT", rotation=180.0,
               grid=(1, 16, 1.0, 3.5))


def side_rooms(msp: dxfkit.Sheet) -> None:
    """The kitchen's fittings, the vestry table, the office desk, the sacristy cases."""
    # Kitchen: base cabinets and countertop, wall cabinets, appliances, island, table
    box(msp, 2.0, 70.0, 0.0, 20.0, 72.0, 2.9, "Q-CASE", skip=("bottom", "north", "top"))
    box(msp, 1.9, 69.9, 2.9, 20.1, 72.0, 3.0, "Q-CASE", skip=("north",))
    msp.insert("CAB-DOOR", (2.1, 70.0, 0.4), "Q-CASE", grid=(1, 12, 1.0, 1.5))
    box(msp, 2.0, 71.0, 4.5, 20.0, 72.0, 7.0, "Q-CASE", skip=("north",))
    msp.insert("CAB-DOOR", (2.1, 71.0, 4.65), "Q-CASE", grid=(1, 12, 1.0, 1.5))
    msp.insert("REFRIGERATOR", (21.0, 69.4, 0.0), "Q-APPL")
    msp.insert("RANGE", (25.0, 69.5, 0.0), "Q-APPL")
    box(msp, 8.0, 60.0, 0.0, 16.0, 63.0, 3.0, "Q-CASE", skip=("bottom",))
    round_table(msp, 24.0, 59.0, 1.8, 2.5)
    for facing in (0.0, 90.0, 180.0, 270.0):
        a = math.radians(facing)
        chair_at(msp, 24.0 - 2.6 * math.cos(a), 59.0 - 2.6 * math.sin(a), facing)
    # Vestry: a long table with four chairs a side (MINSERT rows)
    box(msp, 34.0, 60.0, 2.4, 46.0, 64.0, 2.55, "I-FURN")
    for x, y in ((34.2, 60.2), (45.6, 60.2), (34.2, 63.6), (45.6, 63.6)):
        box(msp, x, y, 0.0, x + 0.2, y + 0.2, 2.4, "I-FURN", skip=("bottom", "top"))
    msp.insert("CHAIR", (35.0, 65.0, 0.0), "I-FURN-SEAT", grid=(1, 4, 1.0, 2.8))
    msp.insert("CHAIR", (45.0, 59.0, 0.0), "I-FURN-SEAT", rotation=180.0,
               grid=(1, 4, 1.0, 2.8))
    # Office: a desk, its chair, a bookcase; sacristy: a vestment case
    box(msp, 53.0, 64.0, 2.4, 58.0, 66.5, 2.5, "I-FURN")
    for x in (53.0, 57.8):
        box(msp, x, 64.0, 0.0, x + 0.2, 66.5, 2.4, "I-FURN", skip=("bottom", "top"))
    msp.insert("CHAIR", (55.5, 66.8, 0.0), "I-FURN-SEAT")
    box(msp, 51.0, 60.0, 0.0, 52.0, 64.0, 6.5, "Q-CASE", skip=("bottom",))
    box(msp, 79.0, 55.0, 0.0, 81.0, 66.0, 7.0, "Q-CASE", skip=("bottom", "east"))
    msp.insert("CAB-DOOR", (79.0, 65.9, 1.0), "Q-CASE", rotation=270.0,
               grid=(1, 7, 1.0, 1.55))


def chair_at(msp: dxfkit.Sheet, cx: float, cy: float, facing: float) -> None:
    """A CHAIR centred on (cx, cy), its sitter facing `facing` degrees from +x."""
    rotation = (facing + 90.0) % 360.0   # the block's sitter faces -y
    a = math.radians(rotation)
    centre = (0.75 * math.cos(a) - 0.75 * math.sin(a), 0.75 * math.sin(a) + 0.75 * math.cos(a))
    msp.insert("CHAIR", (cx - centre[0], cy - centre[1], 0.0), "I-FURN-SEAT",
               rotation=rotation)


def round_table(msp: dxfkit.Sheet, cx: float, cy: float, radius: float, h: float) -> None:
    """A round table: a 12-sided top (one MESH of n-gons) on a pedestal."""
    n = 12
    ring = [(cx + radius * math.cos(2 * math.pi * i / n), cy + radius * math.sin(2 * math.pi * i / n))
            for i in range(n)]
    vertices = [(x, y, h - 0.15) for x, y in ring] + [(x, y, h) for x, y in ring]
    faces = [list(range(n, 2 * n)), list(reversed(range(n)))]
    faces += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    msp.mesh(vertices, faces, "I-FURN")
    box(msp, cx - 0.25, cy - 0.25, 0.0, cx + 0.25, cy + 0.25, h - 0.15, "I-FURN",
        skip=("bottom", "top"))


def lights(msp: dxfkit.Sheet, aisle: dict | None = None) -> None:
    """Pendants, spots and downlights in the hall; troffers and under-cabinet
    lights in the wing.

    aisle : circuit (C01, C02) -> (TYPE, rotation) of that aisle's pendants
            (the photometric variant's wall washers, samples/hall/photometric.py);
            None: "pendant", unturned
    """
    rows = {6.0: "C02", 19.0: None, 33.0: None, 46.0: "C01"}
    for y, circuit in rows.items():
        for x in (10.0, 20.0, 30.0, 40.0, 50.0, 60.0):
            c = circuit or ("C03" if x >= 35.0 else "C04")
            kind, rotation = (aisle or {}).get(circuit, ("pendant", 0.0))
            dxfkit.fixture(msp, "PENDANT", (x, y, 16.0), c, kind, rotation)
            rod_to_ceiling(msp, x, y, 17.2)
    for y0, circuit in ((14.0, "C07"), (24.0, "C06"), (34.0, "C05")):
        for y in (y0, y0 + 4.0):
            dxfkit.fixture(msp, "SPOT", (50.0, y, HH), circuit, "spot")
    for x in (70.0, 78.0):
        for y in (16.0, 26.0, 36.0):
            dxfkit.fixture(msp, "DOWNLIGHT", (x, y, HH), "C08", "downlight")
    for name, (x0, x1, _, _, circuit) in WING.items():
        n = 3 if name == "kitchen" else 2 if name == "vestry" else 1
        for i in range(n):
            x = x0 + (x1 - x0) * (i + 0.5) / n
            dxfkit.fixture(msp, "TROFFER-2X4", (x, (WY0 + WY1) / 2, WH), circuit,
                           "2x4-troffer")
    for x in (4.0, 8.0, 12.0, 16.0):
        dxfkit.fixture(msp, "UNDERCAB", (x + 1.5, 71.5, 4.5), "C13", "undercabinet")


def rod_to_ceiling(msp: dxfkit.Sheet, x: float, y: float, z: float) -> None:
    """A pendant's rod from its shade up to the ceiling."""
    box(msp, x - 0.05, y - 0.05, z, x + 0.05, y + 0.05, HH, "E-LITE", skip=("bottom", "top"))


def draw(kit: dxfkit.Kit, aisle: dict | None = None) -> None:
    define_blocks(kit)
    shell(kit.model)
    nave(kit.model)
    side_rooms(kit.model)
    lights(kit.model, aisle)


# ---------------------------------------------------------------- side files

def path_records() -> list[dict]:
    """Down the centre aisle to the chancel, then into the kitchen."""
    e = EYE
    door = sum(WING["kitchen"][2]) / 2
    stops = [
        Stop((4.0, 26.0, e), (70.0, 26.0, e + 2.0), 3.0,
             {"C03": 1.0, "C04": 1.0, "C05": 0.0, "C06": 0.0, "C07": 0.0}),
        Stop((58.0, 26.0, e), (76.0, 26.0, e), 5.0,
             {"C03": 0.3, "C04": 0.3, "C05": 1.0, "C06": 1.0, "C07": 1.0}),
        Stop((61.0, 30.0, e), (61.0, 50.0, e)),
        Stop((61.0, 44.0, e), (door, 47.0, e)),
        Stop((door, 47.0, e), (door, 60.0, e), 0.0, {"C12": 1.0, "C13": 1.0}),
        Stop((door, 54.0, e), (19.0, 54.5, e)),
        Stop((19.0, 54.5, e), (19.0, 66.0, e)),
        Stop((19.0, 60.0, e), (19.0, 70.0, e)),
        Stop((19.0, 66.0, e), (10.0, 70.0, 3.5), 4.0, {"C12": 0.4}),
    ]
    return dxfkit.tour(stops, speed=4.5)


def lum_types() -> list[dict]:
    return [
        {"type": "pendant", "lumens": 2500.0, "color": [1.0, 0.92, 0.82],
         "distribution": {"kind": "diffuse"}},
        {"type": "spot", "lumens": 1500.0, "color": [1.0, 0.95, 0.9],
         "distribution": {"kind": "spot", "hotspot": 25.0, "falloff": 45.0}},
        {"type": "downlight", "lumens": 1100.0, "color": [1.0, 0.9, 0.78],
         "distribution": {"kind": "diffuse"}},
        {"type": "2x4-troffer", "lumens": 3200.0, "color": [1.0, 0.94, 0.86],
         "distribution": {"kind": "diffuse"}},
        {"type": "undercabinet", "lumens": 400.0, "color": [1.0, 0.93, 0.84],
         "distribution": {"kind": "diffuse"}},
    ]


def generate(outdir: str) -> str:
    """Write the sample into outdir; return the summary line."""
    kit = dxfkit.Kit("ft")
    draw(kit)
    base = os.path.join(outdir, NAME)
    dxfkit.save(kit.doc, base + ".dxf")
    dxfkit.write_path(base + ".path", PROGRAM, "ft", path_records())
    dxfkit.write_lum(base + ".lum", PROGRAM, lum_types(),
                     [{"name": c, "level": 1.0, "label": label}
                      for c, label in CIRCUITS.items()])
    dxfkit.write_scmap(base + ".scmap", PROGRAM, dxfkit.SCMAP_RULES)
    return dxfkit.summary(NAME, kit.model, f"{1 + len(WING)} rooms, {len(CIRCUITS)} circuits")


if __name__ == "__main__":
    print(generate(dxfkit.output_dir(os.path.dirname(os.path.abspath(__file__)))),
          file=sys.stderr)
