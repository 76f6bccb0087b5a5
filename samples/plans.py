"""2D floor plans of the samples, drawn as an architect's CAD plan draws them.

    python samples/plans.py threeroom|office|office-storeys|glass-hall|sliding|pool [OUTDIR]

writes OUTDIR/NAME.plan.dxf (OUTDIR defaults to the sample's folder;
office-storeys writes office.0.plan.dxf, office.1.plan.dxf, ... one a
storey, samples/plans for the small plans): the
same walls, doorways and windows as the sample's 3D model (its generator's
own dimensions), as lines at z = 0 with no thickness, for plan2dxf to make
3D again and the result to be compared with the sample. The 3D generators
are not touched.

- threeroom: single-line walls (the 3D model's walls are sheets of no
  thickness): the 2 x 2 outline as one closed polyline and the two inner
  walls broken at their doorways, each doorway with a swing arc and its
  leaf on A-DOOR. Decametres, like the sample.
- office: the ground storey in double lines, one rectangle a room at its
  clear size (6 in partitions, 12 in outside walls), the corridor's and the
  building's outlines, each broken at its doorways and windows with a jamb
  line across the wall at either side; a door swing and leaf (two for the
  lobby's double door) on A-DOOR at every doorway, a glass line on A-GLAZ
  across the middle of every window, the lobby's round columns as CIRCLEs
  on A-COLS, and the flight rising from the storey (none on the top one)
  on A-FLOR-STRS: its two sides and a line at every riser, the treads of
  the 3D sample's steps. Inches, like the sample. Any storey of the
  office (office_plan(k)); office-storeys draws them all.

Small plans of what a plan can draw, in metres, each with its known answer
(the constants beside it):
- glass-hall: a walled hall split by a glass wall with a double door in it
  where the glass stops (the Barcelona Pavilion's entrances); with
  `transom`, the glass runs on across the doorway.
- sliding: an outside wall with two openings: a sliding door (two leaves
  offset across the wall, staggered, on A-GLAZ) and a window (one pane).
- pool: a walled room on a paved terrace (tiles on A-FLOR) round an
  unpaved basin, and a pool drawn on A-FLOR-POOL inside the room.
"""
from __future__ import annotations

import math
import os
import sys

from samples import dxfkit
from samples.office import generate as office
from samples.threeroom import generate as threeroom

PLAN_LAYERS = {"A-WALL": 8, "A-DOOR": 30, "A-GLAZ": 140, "A-COLS": 252, "A-FLOR": 40,
               "A-FLOR-POOL": 150, "A-FLOR-STRS": 42}


class PlanSheet:
    """Model space of a plan drawing: 2D lines, arcs and circles on layers."""

    def __init__(self, units: str):
        self.doc = dxfkit.new_drawing(units, PLAN_LAYERS)
        self.msp = self.doc.modelspace()

    def line(self, p, q, layer: str = "A-WALL") -> None:
        self.msp.add_line((p[0], p[1], 0.0), (q[0], q[1], 0.0), dxfattribs={"layer": layer})

    def outline(self, points, layer: str = "A-WALL") -> None:
        """A closed LWPOLYLINE through (x, y) points."""
        self.msp.add_lwpolyline(list(points), close=True, dxfattribs={"layer": layer})

    def door(self, hinge, closed_to, open_to, layer: str = "A-DOOR") -> None:
        """A door leaf drawn open from `hinge` towards `open_to`, and its swing:
        the quarter arc from the open leaf's tip to `closed_to`, the tip of
        the leaf when shut."""
        radius = math.dist(hinge, closed_to)
        a_closed = math.degrees(math.atan2(closed_to[1] - hinge[1], closed_to[0] - hinge[0]))
        a_open = math.degrees(math.atan2(open_to[1] - hinge[1], open_to[0] - hinge[0]))
        # The counter-clockwise arc between the two leaf positions, a quarter turn
        start, end = (a_closed, a_open) if (a_open - a_closed) % 360.0 <= 180.0 \
            else (a_open, a_closed)
        self.msp.add_arc((hinge[0], hinge[1], 0.0), radius, start % 360.0, end % 360.0,
                         dxfattribs={"layer": layer})
        tip = (hinge[0] + radius * math.cos(math.radians(a_open)),
               hinge[1] + radius * math.sin(math.radians(a_open)))
        self.line(hinge, tip, layer)

    def rectangle(self, x0, y0, x1, y1, layer: str) -> None:
        self.outline([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], layer)

    def save(self, path: str) -> None:
        dxfkit.save(self.doc, path)


# ---------------------------------------------------------------- the three rooms

def threeroom_plan() -> PlanSheet:
    """The paper's Figure 3 in single lines (module doc)."""
    sheet = PlanSheet("dam")
    sheet.outline([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)])
    a, b = threeroom.DOOR_SOUTH
    sheet.line((0.0, 1.0), (a, 1.0))
    sheet.line((b, 1.0), (2.0, 1.0))
    sheet.door((a, 1.0), (b, 1.0), (a, 1.0 + (b - a)))
    a, b = threeroom.DOOR_NORTH
    sheet.line((1.0, 1.0), (1.0, a))
    sheet.line((1.0, b), (1.0, 2.0))
    sheet.door((1.0, a), (1.0, b), (1.0 + (b - a), a))
    return sheet


# ---------------------------------------------------------------- the office's ground storey

def _side(sheet: PlanSheet, p, q, gaps, across) -> None:
    """One side p -> q of a rectangle (axis-aligned), broken at each gap
    (lo, hi along it), with a jamb line `across` (a vector through the
    wall; none where it is zero) at either end of every gap."""
    axis = 0 if p[1] == q[1] else 1
    lo, hi = sorted((p[axis], q[axis]))

    def at(u):
        pt = list(p)
        pt[axis] = u
        return tuple(pt)

    u = lo
    for g0, g1 in sorted(gaps):
        sheet.line(at(u), at(g0))
        for g in (g0, g1) if across != (0.0, 0.0) else ():
            sheet.line(at(g), (at(g)[0] + across[0], at(g)[1] + across[1]))
        u = g1
    sheet.line(at(u), at(hi))


def _rectangle(sheet: PlanSheet, box, gaps: dict, depth: dict) -> None:
    """A rectangle's four sides ('S', 'E', 'N', 'W'), each with its gaps and
    the wall thickness behind it (outward from the rectangle)."""
    x0, y0, x1, y1 = box
    sides = {"S": ((x0, y0), (x1, y0), (0.0, -1.0)), "N": ((x0, y1), (x1, y1), (0.0, 1.0)),
             "W": ((x0, y0), (x0, y1), (-1.0, 0.0)), "E": ((x1, y0), (x1, y1), (1.0, 0.0))}
    for side, (p, q, out) in sides.items():
        d = depth.get(side, 0.0)
        _side(sheet, p, q, gaps.get(side, []), (out[0] * d, out[1] * d))


def office_plan(storey: int = 0) -> PlanSheet:
    """The office's storey in double lines (module doc)."""
    o = office
    sheet = PlanSheet("in")
    rooms = o.rooms_of(storey)
    corridor_doors = {"S": [], "N": []}
    outer_windows = {"S": [], "N": [], "W": [], "E": []}
    ends = ((o.C0 + o.C1) / 2 - o.WIN_W / 2, (o.C0 + o.C1) / 2 + o.WIN_W / 2)
    for room in rooms:
        x0, y0, x1, y1 = room.box
        ext, cor = ("S", "N") if room.side == "S" else ("N", "S")
        doors, windows = o.doors_of(room), o.windows_of(room)
        depth = {ext: o.TE, cor: o.T}
        _rectangle(sheet, room.box, {cor: doors, ext: windows}, depth)
        corridor_doors["S" if room.side == "S" else "N"] += doors
        outer_windows[ext] += windows
        # The doors swing into the room from the corridor face of its wall
        y_face = y1 if room.side == "S" else y0
        inward = -1.0 if room.side == "S" else 1.0
        for a, b in doors:
            leaves = [(a, b)] if b - a <= 1.5 * o.DOOR_W else [(a, (a + b) / 2), (b, (a + b) / 2)]
            for hinge_x, tip_x in leaves:
                width = abs(tip_x - hinge_x)
                sheet.door((hinge_x, y_face), (tip_x, y_face),
                           (hinge_x, y_face + inward * width))
        # A glass line across the middle of each window
        y_glass = y0 - o.TE / 2 if room.side == "S" else y1 + o.TE / 2
        for a, b in windows:
            sheet.line((a, y_glass), (b, y_glass), "A-GLAZ")
        if room.kind == "lobby":
            for u in (60.0, 222.0):
                for v in (80.0, 170.0):
                    sheet.msp.add_circle((x0 + u, y0 + v, 0.0), 8.0,
                                         dxfattribs={"layer": "A-COLS"})
    # The corridor: its outline, with the room doors in its sides and a window at each end
    _rectangle(sheet, (o.X0, o.C0, o.X1, o.C1),
               {"S": corridor_doors["S"], "N": corridor_doors["N"],
                "W": [ends], "E": [ends]}, {"W": o.TE, "E": o.TE})
    for x in (o.X0 - o.TE / 2, o.X1 + o.TE / 2):
        sheet.line((x, ends[0]), (x, ends[1]), "A-GLAZ")
    # The building's outline, broken at every window
    outer_windows["W"].append(ends)
    outer_windows["E"].append(ends)
    _rectangle(sheet, (0.0, 0.0, o.LENGTH, o.WIDTH), outer_windows, {})
    # The flight up to the next storey: its sides and a line at every riser
    lane = o.flight_lane(storey)
    if lane is not None:
        for x in lane:
            sheet.line((x, o.FLIGHT_Y0), (x, o.FLIGHT_Y1), "A-FLOR-STRS")
        for j in range(o.RISERS):
            y = o.FLIGHT_Y0 + j * o.TREAD
            sheet.line((lane[0], y), (lane[1], y), "A-FLOR-STRS")
    return sheet


# ---------------------------------------------------------------- small plans, in metres

HALL = (10.0, 10.0, 0.2)                # the glass hall: outside size, wall thickness
HALL_GLASS_Y = 5.0                      # its glass wall, across it
HALL_DOOR = (4.0, 6.0)                  # the double door's x range in the glass wall


def glass_hall_plan(transom: bool = False) -> PlanSheet:
    """Two rooms, walled round, between them a glass wall and a double door
    where the glass stops (module doc)."""
    sheet = PlanSheet("m")
    w, d, t = HALL
    sheet.rectangle(0.0, 0.0, w, d, "A-WALL")
    sheet.rectangle(t, t, w - t, d - t, "A-WALL")
    y = HALL_GLASS_Y
    a, b = HALL_DOOR
    if transom:
        sheet.line((t, y), (w - t, y), "A-GLAZ")
    else:
        sheet.line((t, y), (a, y), "A-GLAZ")
        sheet.line((b, y), (w - t, y), "A-GLAZ")
    mid = 0.5 * (a + b)
    sheet.door((a, y), (mid, y), (a, y + (mid - a)))
    sheet.door((b, y), (mid, y), (b, y + (b - mid)))
    return sheet


SLIDING = (1.0, 2.8)                    # the sliding door's x range in the south wall
SLIDING_WINDOW = (5.0, 6.5)             # the window's


def sliding_plan() -> PlanSheet:
    """A room 8 x 5 m with 0.3 m walls; in its south wall a sliding door (two
    leaves 0.05 m apart across the wall, each 0.55 of the width) and a
    window (module doc)."""
    sheet = PlanSheet("m")
    t = 0.3
    _rectangle(sheet, (0.0, 0.0, 8.0, 5.0), {"S": [SLIDING, SLIDING_WINDOW]}, {"S": t})
    _side(sheet, (-t, -t), (8.0 + t, -t), [SLIDING, SLIDING_WINDOW], (0.0, 0.0))
    for side in ("W", "N", "E"):
        p, q = {"W": ((-t, -t), (-t, 5.0 + t)), "N": ((-t, 5.0 + t), (8.0 + t, 5.0 + t)),
                "E": ((8.0 + t, -t), (8.0 + t, 5.0 + t))}[side]
        sheet.line(p, q)
    a, b = SLIDING
    leaf = 0.55 * (b - a)
    sheet.line((a, -0.125), (a + leaf, -0.125), "A-GLAZ")
    sheet.line((b - leaf, -0.175), (b, -0.175), "A-GLAZ")
    a, b = SLIDING_WINDOW
    sheet.line((a, -t / 2), (b, -t / 2), "A-GLAZ")
    return sheet


POOL_BASIN = (8.0, 2.0, 14.0, 6.0)      # the unpaved basin in the terrace, x0 y0 x1 y1
POOL_DRAWN = (1.0, 1.0, 3.0, 2.0)       # the pool drawn on A-FLOR-POOL in the room


def pool_plan() -> PlanSheet:
    """A room 5 x 4 m (0.2 m walls) at the west end of a paved terrace
    20 x 8 m whose tiles (1 m squares on A-FLOR) leave a basin unpaved; a
    pool drawn in the room (module doc)."""
    sheet = PlanSheet("m")
    sheet.rectangle(0.0, 0.0, 5.0, 4.0, "A-WALL")
    sheet.rectangle(0.2, 0.2, 4.8, 3.8, "A-WALL")
    x0, y0, x1, y1 = POOL_BASIN
    for i in range(5, 20):
        for j in range(8):
            if not (x0 <= i < x1 and y0 <= j < y1):
                sheet.rectangle(float(i), float(j), i + 1.0, j + 1.0, "A-FLOR")
    sheet.rectangle(*POOL_DRAWN, "A-FLOR-POOL")
    return sheet


PLANS = {"threeroom": threeroom_plan, "office": office_plan, "glass-hall": glass_hall_plan,
         "sliding": sliding_plan, "pool": pool_plan}


def write(name: str, outdir: str, **options) -> str:
    """Write NAME.plan.dxf into outdir; return its path."""
    path = os.path.join(outdir, f"{name}.plan.dxf")
    PLANS[name](**options).save(path)
    return path


def write_storeys(outdir: str, storeys: int = office.STOREYS) -> list[str]:
    """Write the office's storeys, office.K.plan.dxf, into outdir; their paths, lowest first."""
    paths = []
    for k in range(storeys):
        path = os.path.join(outdir, f"office.{k}.plan.dxf")
        office_plan(k).save(path)
        paths.append(path)
    return paths


if __name__ == "__main__":
    names = [*PLANS, "office-storeys"]
    if len(sys.argv) < 2 or sys.argv[1] not in names:
        print(f"usage: python samples/plans.py {'|'.join(names)} [OUTDIR]", file=sys.stderr)
        raise SystemExit(2)
    name = sys.argv[1]
    folder = {"office-storeys": "office", "threeroom": "threeroom", "office": "office"}
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), folder.get(name, "plans"))
    out = dxfkit.output_dir(here, sys.argv[2:])
    for path in write_storeys(out) if name == "office-storeys" else [write(name, out)]:
        print(path, file=sys.stderr)
