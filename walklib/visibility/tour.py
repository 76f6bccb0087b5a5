"""A viewer tour through a building, found from its cells and portals.

The walk a visitor would take: start in a room, go to every room that can
be walked to, stand in each long enough for the display to refine, pass
each doorway through its middle, at eye height above the floor underfoot,
at a walking pace, turning smoothly. It is worked out in six steps.

Rooms. Cells are pieces of rooms. A portal piece (one connected part of a
portal, schemas/cell.md) joins its two cells into one group when it covers
at least OPEN_FRACTION of the larger of their two faces on its plane (the
virtual wall between two cells of one room) or is larger than a door: on
a wall (x or y face) wider or taller than the most of `Walker.door_width`
or `Walker.door_height`, on a floor or ceiling (z face) at least a door's
least width both ways (a stair's opening in a slab). The pieces left
between two groups on one plane are joined into openings (a doorway seen
by a stack of cells, such as the steps of a stair, is one opening); an
opening larger than a door joins its groups too, until none does. The
openings left are doorways when they are of door size and closed when
they are smaller (windows, gaps, the hollows of walls). A group is a room
when a person can stand in at least `Walker.min_room_area` of it; the
other groups (the reveal of a doorway through a thick wall, wall hollows,
voids above ceilings) are walked through or never entered.

Standing. Each cell is sampled on a grid of about `Walker.grid`. A sample
stands on the first upward-facing opaque polygon (normal within FLOOR_SLOPE
of vertical; facing either way in a model whose lowest floors face down,
as exports that draw every surface facing out of its zone do:
`floors_face_down`) below the cell's top, when the eye, `Walker.eye_height` above
it, is inside the cell, nothing lies within `Walker.headroom` above the
floor, and nothing within `Walker.clearance` around the eye or the knee
(twice `Walker.step` above the floor).

Walking. A straight walk from one eye position to another is possible when
six lines are free of opaque polygons (the eye line and a knee line, each
at the middle of the body and `Walker.clearance` to either side), and,
every FLOOR_SAMPLE_M along it, the sides of the body are clear from the
eye down to the knee, the first thing straight down from the middle and
from the feet (half the clearance to either side) is a floor, the eye is
within `Walker.step` of its height above it, and no two neighbouring
samples of the middle differ by more than a step. Stairs are walked so; a
storey that is reached only by steps higher than `Walker.step`, a ladder or
a lift is not reached, and its rooms are skipped.

The graph. Its nodes are the standing samples and, at each doorway, three
points at eye height: the middle of the doorway (the middle of its widest
horizontal chord at eye height) and one point straight in front of it on
either side (2 x `Walker.clearance` away, or half the depth of a thin cell
such as a doorway's reveal). Samples of one room (or passage group) are
joined when they are within 2.5 grid steps and the walk between them is
possible; a doorway is crossed only from its point in front, through its
middle, to its point behind, so every crossing is straight through the
middle. Rooms with no sample that the start can walk to are skipped.

The tour. The tour stops in each room at the room's sample nearest the
centre of its samples that the start can reach. From the start room
(`start`, else the largest room, by standing area, of the most rooms that
can walk to each other) it goes to the nearest room not yet visited, by
walking distance (Dijkstra), until none is left; each way is then
straightened by dropping graph nodes while the direct walk stays possible
(doorway points are kept). A model of one room is one stop. At a stop the viewer faces the way it came in, that is into the
room, away from the door (in the start room: towards the farthest point of
the room in view), stands `Walker.stop` seconds, then turns on the spot to
the way out at `Walker.turn_rate`.

Keys. The corners of the way are rounded (`_rounded`); there is a key at
every corner and at most KEY_SPACING_M apart. The gaze at a key looks at
the point of the way `Walker.look_ahead` further on (past the next stop:
straight on into the room), so turns begin before a corner and spread
over the look-ahead; between two keys the gaze turns at most MAX_KEY_TURN,
and a key's time is the walk at `Walker.speed` or the turn at
`Walker.turn_rate`, whichever is longer. The .path format joins the keys
by Catmull-Rom splines; held keys (`_Keys.hold`) keep the eye still while
it turns on the spot.

All lengths of a `Walker` are metres and speeds metres a second, converted
with the model's meters_per_unit; the tour is in model units. The same
inputs give the same tour, and the model turned or tilted gives the same
tour turned: the choices that could go either way by rounding alone are
made to a tolerance (an opening as wide as the least door width to
TOLERANCE_M, a turn of a whole number of CORNER_STEPs to ANGLE_TIE, and of
samples equally near a room's centre, or equally far from the start, the
first).
"""
from __future__ import annotations

import dataclasses
import heapq
import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from formats import cell, jsonl, partition, path, poly
from walklib.geom.planeunion import PLANE_AXES, flat_shape, rectangle
from walklib.geom.polygon import polygon_area
from walklib.geom.rays import RayScene
from walklib.geom.sets import DisjointSets
from walklib.visibility import subdivide

OPEN_FRACTION = 0.5                  # a portal piece this much of its face joins its cells
FLOOR_SLOPE = math.radians(30.0)     # the steepest polygon that is still a floor
FLOOR_BAND_M = 0.5                   # the lowest floors: this far above the lowest
FLOOR_SAMPLE_M = 0.2                 # floor checked this often along a walk
KEY_SPACING_M = 0.5                  # the longest walk between two keys
CORNER_M = 0.5                       # a corner of the way is rounded over this much each side
CORNER_STEP = math.radians(15.0)     # the turn of the way at one key of a rounded corner
MAX_KEY_TURN = math.radians(30.0)    # the largest change of gaze between two keys
NEIGHBOURS = 2.5                     # samples this many grid steps apart may be joined
TOLERANCE_M = 1e-3                   # offsets off surfaces, points taken as one
TILT = 1e-9                          # a frame whose z leaves the world's by more is tilted
HOLD = 1e-3                          # seconds between a key and its copy (_Keys.hold)
ANGLE_TIE = 1e-9                     # turns within this share of a CORNER_STEP of a whole number tie
JITTER = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))  # floor rays retried so


@dataclass(frozen=True)
class Walker:
    """The visitor: body, pace and habits. Lengths in metres, times in seconds.

    eye_height  : the eye above the floor it stands on
    headroom    : clear height above the floor needed to stand
    step        : the highest step (and the eye's play above the floor on stairs)
    clearance   : free radius around the body
    grid        : spacing of the standing samples
    door_width, door_height : (least, most) size of a doorway
    min_room_area : standing area (m^2) a group of cells needs to be a room
    speed       : walking speed (m/s)
    stop        : how long the viewer stands in each room (s)
    turn_rate   : the fastest turn of the gaze (degrees a second)
    look_ahead  : how far along the way the gaze looks
    fov         : vertical field of view of the keys (degrees)
    """

    eye_height: float = 1.6
    headroom: float = 1.8
    step: float = 0.3
    clearance: float = 0.25
    grid: float = 0.5
    door_width: tuple[float, float] = (0.6, 2.5)
    door_height: tuple[float, float] = (1.8, 2.6)
    min_room_area: float = 1.0
    speed: float = 1.2
    stop: float = 3.0
    turn_rate: float = 90.0
    look_ahead: float = 1.5
    fov: float = 60.0


@dataclass
class Room:
    """A room: its cells, its standing area (m^2), where the tour stops in it."""

    id: int
    cells: list[int]
    area: float
    stop: np.ndarray | None = None     # (3,) eye at the stop; None when skipped


@dataclass
class Tour:
    """The tour: path events and what they visit.

    events   : path.Key and path.Stop records in time order
    rooms    : every room, numbered by its lowest cell
    order    : the ids of the rooms visited, in the order of the stops
    skipped  : the ids of the rooms that cannot be walked to from the start
    doorways : (3,) middle of each doorway crossed, in the order crossed
    floors_face_down : whether the model's floors were found drawn facing
               down (`floors_face_down`)
    length   : metres walked
    counts   : informative counts (standing samples, walk edges, doorways,
               doorways that cannot be walked through, closed openings)
    """

    events: list
    rooms: list[Room]
    order: list[int]
    skipped: list[int]
    doorways: list[np.ndarray]
    length: float
    counts: dict = field(default_factory=dict)
    floors_face_down: bool = False


class TourError(ValueError):
    """A model in which no tour can be made (no floor to stand on, a bad start)."""


# ---------------------------------------------------------------- the building

def floors_face_down(polygons: list[poly.Polygon], normal: np.ndarray, mpu: float) -> bool:
    """Whether the model draws its floors facing down, out of their rooms.

    Energy-model exports (EnergyPlus, ESP-r) draw every surface facing out
    of its zone, so a floor faces down. The lowest floors tell: of the
    floor-like (within FLOOR_SLOPE of horizontal) polygons whose lowest
    vertex lies within FLOOR_BAND_M of the lowest such vertex, more area
    facing down than up. Such a model stands on horizontal polygons facing
    either way (after repair a floor between two storeys is drawn once,
    as the floor above or as the ceiling below).
    """
    low = [(float(p.vertices[:, 2].min()), normal[p.id, 2] > 0, p) for p in polygons
           if abs(normal[p.id, 2]) >= math.cos(FLOOR_SLOPE)]
    if not low:
        return False
    top = min(z for z, _, _ in low) + FLOOR_BAND_M / mpu
    area = {True: 0.0, False: 0.0}
    for z, up, p in low:
        if z <= top:
            area[up] += polygon_area(p.vertices)
    return area[False] > area[True]


class Building:
    """The model as a walker meets it: cell boxes, opaque polygons and floors.

    Every length here is in model units: `walker` is the Walker scaled by
    the model's meters_per_unit.
    """

    def __init__(self, part: partition.Partition, cf: cell.CellFile, pf: poly.PolyFile,
                 opaque: np.ndarray, walker: Walker):
        if cf.shard is not None:
            raise TourError(f"the .cell file is a shard (cells {cf.shard[0]}..{cf.shard[1]});"
                            " merge the shards first")
        self.boxes = np.array([leaf.box for leaf in part.leaves()]).reshape(-1, 2, 3)
        if len(self.boxes) != len(cf.cells):
            raise TourError(f"the .partition has {len(self.boxes)} cells, the .cell file "
                            f"{len(cf.cells)}")
        self.part = part
        self.mpu = jsonl.UNITS_M.get(pf.units, 1.0)
        self.walker = in_units(walker, self.mpu)
        self.tol = TOLERANCE_M / self.mpu
        kept = [p for p, o in zip(pf.polygons, opaque) if o]
        self.scene = RayScene.from_polygons((p.id, p.vertices) for p in kept)
        size = max((p.id for p in pf.polygons), default=-1) + 2   # id -1 (a miss) is last
        self.normal = np.zeros((size, 3))
        self.point = np.zeros((size, 3))
        for p in kept:
            self.normal[p.id] = p.normal / np.linalg.norm(p.normal)
            self.point[p.id] = p.vertices[0]
        self.floors_face_out = floors_face_down(kept, self.normal, self.mpu)
        up = self.normal[:, 2] >= math.cos(FLOOR_SLOPE)
        self.is_floor = (up | (self.normal[:, 2] <= -math.cos(FLOOR_SLOPE))
                         if self.floors_face_out else up)

    def clear(self, origins: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        """(n,) bool: no opaque polygon on origin + t vector, 0 < t < 1."""
        return ~self.scene.occluded(origins, vectors, 1.0)

    def _floor_z(self, ids: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Height of the planes of polygons `ids` above the points xy (n, 2)."""
        n, p = self.normal[ids], self.point[ids]
        return p[:, 2] - (n[:, 0] * (xy[:, 0] - p[:, 0]) + n[:, 1] * (xy[:, 1] - p[:, 1])) \
            / n[:, 2]

    def _down(self, origins: np.ndarray, reach: float, through: bool) -> np.ndarray:
        """Floor heights below points, NaN where none (one pass, no retries).

        through : pass ceilings, undersides and walls to the first floor
        below (where a person might stand); otherwise the first thing below
        must be the floor (where a person walks).
        """
        z = np.full(len(origins), np.nan)
        todo = np.arange(len(origins))
        o = origins.copy()
        left = np.full(len(origins), float(reach))
        down = np.array([0.0, 0.0, -1.0])
        for _ in range(8 if through else 1):
            if not len(todo):
                break
            hits = self.scene.intersect(o[todo], np.tile(down, (len(todo), 1)), left[todo])
            found = (hits.polygon >= 0) & self.is_floor[hits.polygon]
            z[todo[found]] = self._floor_z(hits.polygon[found], o[todo[found], :2])
            again = (hits.polygon >= 0) & ~found & (hits.t + self.tol < left[todo])
            step = hits.t[again] + self.tol
            todo = todo[again]
            o[todo, 2] -= step
            left[todo] -= step
        return z

    def floor_below(self, points: np.ndarray, reach: float, through: bool = False) -> np.ndarray:
        """(n,) float: the floor's height below each point within `reach`, NaN if none.

        A ray that finds no floor is cast again a tolerance to each side, so
        that a ray down the seam of two floor polygons does not slip through.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        z = self._down(points, reach, through)
        for dx, dy in JITTER:
            miss = np.flatnonzero(np.isnan(z))
            if not len(miss):
                break
            moved = points[miss] + np.array([dx, dy, 0.0]) * self.tol
            z[miss] = self._down(moved, reach, through)
        return z

    def walkable(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(m,) bool: a person can walk straight from eye a to eye b (module doc)."""
        w = self.walker
        a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
        d = b - a
        h = np.hypot(d[:, 0], d[:, 1])
        ok = (h <= self.tol) & (np.abs(d[:, 2]) <= self.tol)
        idx = np.flatnonzero(h > self.tol)
        if not len(idx):
            return ok
        a, b, d, h = a[idx], b[idx], d[idx], h[idx]
        side = np.stack([-d[:, 1], d[:, 0], np.zeros(len(h))], axis=1) * (w.clearance / h)[:, None]
        knee = np.array([0.0, 0.0, 2.0 * w.step - w.eye_height])
        origins = np.concatenate([a, a + side, a - side, a + knee, a + side + knee,
                                  a - side + knee])
        free = self.clear(origins, np.tile(d, (6, 1))).reshape(6, -1).all(axis=0)
        # Every FLOOR_SAMPLE_M: the body's sides clear from the eye down to the
        # knee, the floor below the middle and the feet (half the clearance out)
        n = np.maximum(1, np.ceil(h / (FLOOR_SAMPLE_M / self.mpu))).astype(np.int64)
        seg = np.repeat(np.arange(len(h)), n)
        first = np.cumsum(n) - n
        frac = (np.arange(n.sum()) - first[seg] + 0.5) / n[seg]
        middle = a[seg] + frac[:, None] * d[seg]
        sides = np.concatenate([middle + side[seg], middle - side[seg]])
        free &= self._all(np.tile(seg, 2), len(h),
                          self.clear(sides, np.tile(knee, (len(sides), 1))))
        points = np.concatenate([middle, middle + 0.5 * side[seg], middle - 0.5 * side[seg]])
        floor = self.floor_below(points, w.eye_height + w.step)
        fine = np.abs(points[:, 2] - w.eye_height - floor) <= w.step
        under = self._all(np.tile(seg, 3), len(h), fine)
        # No step higher than a step along the middle
        f = floor[:len(seg)]
        before = np.where(np.arange(len(seg)) == first[seg], a[seg, 2] - w.eye_height,
                          np.roll(f, 1))
        last = first + n - 1
        under &= self._all(seg, len(h), np.abs(f - before) <= w.step)
        under &= np.abs(f[last] - (b[:, 2] - w.eye_height)) <= w.step
        ok[idx] = free & under
        return ok

    @staticmethod
    def _all(which: np.ndarray, n: int, values: np.ndarray) -> np.ndarray:
        """(n,) bool: all values of each of n segments (which: the segment of each)."""
        out = np.ones(n, dtype=bool)
        np.logical_and.at(out, which, values)
        return out


def in_units(walker: Walker, meters_per_unit: float) -> Walker:
    """The walker with its lengths (and speed) in model units."""
    lengths = ("eye_height", "headroom", "step", "clearance", "grid", "speed", "look_ahead")
    changes = {k: getattr(walker, k) / meters_per_unit for k in lengths}
    changes["door_width"] = tuple(x / meters_per_unit for x in walker.door_width)
    changes["door_height"] = tuple(x / meters_per_unit for x in walker.door_height)
    changes["min_room_area"] = walker.min_room_area / meters_per_unit ** 2
    return dataclasses.replace(walker, **changes)


# ---------------------------------------------------------------- rooms and doorways

@dataclass
class Opening:
    """A connected hole in one plane between two cells or two groups of cells.

    axis, offset : the plane; shape : shapely Polygon in the plane's (u, v)
    below, above : the cells (for a portal piece) or groups on either side
    """

    axis: int
    offset: float
    shape: shapely.Polygon
    below: int
    above: int


def portal_pieces(b: Building, cf: cell.CellFile) -> list[Opening]:
    """The connected pieces of every portal, each once (the lower cell of two writes it)."""
    pieces = []
    for c in cf.cells:
        for portal in c.portals:
            axis, side = "xyz".index(portal.face[1]), int(portal.face[0] == "+")
            # Loops by the even-odd rule: outer boundaries less their holes
            region = shapely.Polygon()
            for loop in portal.loops:
                region = shapely.symmetric_difference(region, flat_shape(loop, axis))
            offset = float(b.boxes[c.cell][side][axis])
            for nb in portal.neighbors:
                if nb < c.cell:
                    continue
                shared = shapely.intersection(region, rectangle(b.boxes[nb], axis))
                below, above = (c.cell, nb) if side else (nb, c.cell)
                pieces += [Opening(axis, offset, g, below, above) for g in _polygons(shared)]
    return pieces


def _polygons(geometry) -> list[shapely.Polygon]:
    return [g for g in getattr(geometry, "geoms", [geometry])
            if isinstance(g, shapely.Polygon) and not g.is_empty]


def _size(w: Walker, o: Opening, tol: float) -> str:
    """What an opening is by its size: "open", "door" or "closed" (module doc).

    Sizes within tol of a bound count as that bound: a door drawn exactly
    as wide as the least (0.6 m) is a door in any frame, not as rounding
    of its turned coordinates decides."""
    u0, v0, u1, v1 = o.shape.bounds
    width, height = u1 - u0, v1 - v0
    if o.axis == 2:
        return "open" if min(width, height) >= w.door_width[0] - tol else "closed"
    if width < w.door_width[0] - tol or height < w.door_height[0] - tol:
        return "closed"
    return "open" if width > w.door_width[1] + tol or height > w.door_height[1] + tol \
        else "door"


def rooms_and_doors(b: Building, cf: cell.CellFile) -> tuple[np.ndarray, list[Opening], int]:
    """(group of each cell (its lowest cell), the door-sized openings, closed openings).

    A portal piece that covers OPEN_FRACTION of the larger face, or is
    larger than a door, joins its cells. The pieces left between two
    groups on one plane are then joined into openings (a doorway seen by a
    stack of cells, such as the steps of a stair, is one opening of their
    pieces), and the openings larger than a door join their groups too,
    until none does.
    """
    w = b.walker
    pieces = portal_pieces(b, cf)
    sets = DisjointSets(len(b.boxes))     # a group's root is its lowest cell
    rest = []
    for p in pieces:
        face = max(rectangle(b.boxes[p.below], p.axis).area,
                   rectangle(b.boxes[p.above], p.axis).area)
        if p.shape.area >= OPEN_FRACTION * face or _size(w, p, b.tol) == "open":
            sets.join(p.below, p.above)
        else:
            rest.append(p)
    while True:
        planes: dict[tuple, list[shapely.Polygon]] = {}
        for p in rest:
            key = (p.axis, p.offset, sets.find(p.below), sets.find(p.above))
            if key[2] != key[3]:
                planes.setdefault(key, []).append(p.shape)
        openings = [Opening(axis, offset, g, below, above)
                    for (axis, offset, below, above), shapes in sorted(planes.items(),
                                                                        key=lambda kv: kv[0])
                    for g in _polygons(shapely.union_all(shapes))]
        wide = [o for o in openings if _size(w, o, b.tol) == "open"]
        if not wide:
            break
        for o in wide:
            sets.join(o.below, o.above)
    group = np.array([sets.find(i) for i in range(len(b.boxes))], dtype=np.int64)
    doors = [o for o in openings if _size(w, o, b.tol) == "door"]
    return group, doors, len(openings) - len(doors)


@dataclass
class Doorway:
    """A doorway's three points at eye height: in front, its middle, behind."""

    opening: Opening
    before: np.ndarray
    middle: np.ndarray
    after: np.ndarray


def _on_plane(o: Opening, u: float, v: float) -> np.ndarray:
    p = np.zeros(3)
    ua, va = PLANE_AXES[o.axis]
    p[o.axis], p[ua], p[va] = o.offset, u, v
    return p


def doorways(b: Building, openings: list[Opening]) -> tuple[list[Doorway], int]:
    """The doorways a person can walk through, and the number of those they cannot."""
    w = b.walker
    found, blocked = [], 0
    for o in openings:
        normal = np.zeros(3)
        normal[o.axis] = 1.0
        u0, v0, u1, v1 = o.shape.bounds
        top = _on_plane(o, 0.5 * (u0 + u1), v1 - b.tol)
        # In front and behind: twice the clearance, or half a thin cell's depth
        reach = []
        for sign in (-1.0, 1.0):
            c = b.part.locate(top + sign * b.tol * normal)
            depth = b.boxes[c][1][o.axis] - b.boxes[c][0][o.axis] if c is not None else 0.0
            reach.append(sign * min(2.0 * w.clearance, 0.5 * depth))
        # The floor on both sides, from under the lintel
        floors = b.floor_below(np.array([top + r * normal for r in reach]),
                               v1 - v0 + w.step, through=True)
        if np.isnan(floors).any() or abs(floors[0] - floors[1]) > w.step \
                or v0 > floors.max() + w.step:
            blocked += 1
            continue
        eye = float(floors.max()) + w.eye_height
        # The middle of the widest chord at eye height
        chord = shapely.intersection(o.shape, shapely.LineString([(u0 - 1.0, eye),
                                                                  (u1 + 1.0, eye)]))
        parts = [g for g in getattr(chord, "geoms", [chord])
                 if isinstance(g, shapely.LineString) and not g.is_empty]
        if eye + b.tol >= v1 or not parts:
            blocked += 1
            continue
        widest = max(parts, key=lambda g: (g.length, -g.bounds[0]))
        if widest.length < w.door_width[0] - b.tol:
            blocked += 1
            continue
        middle = _on_plane(o, 0.5 * (widest.bounds[0] + widest.bounds[2]), eye)
        ends = np.array([middle + r * normal for r in reach])
        heights = b.floor_below(ends, w.eye_height + w.step)
        ends[:, 2] = heights + w.eye_height
        if np.isnan(heights).any() or \
                not b.walkable(np.array([ends[0], middle]), np.array([middle, ends[1]])).all():
            blocked += 1
            continue
        found.append(Doorway(o, ends[0], middle, ends[1]))
    return found, blocked


# ---------------------------------------------------------------- standing

@dataclass
class Stands:
    """Standing samples: eye (k, 3); cell and area (m^2 of the cell each
    stands for), (k,) each."""

    eye: np.ndarray
    cell: np.ndarray
    area: np.ndarray


def standing(b: Building) -> Stands:
    """Where in each cell a person can stand (module doc)."""
    w = b.walker
    points, cells, areas = [], [], []
    for c, box in enumerate(b.boxes):
        size = box[1] - box[0]
        nx, ny = (max(1, int(round(s / w.grid))) for s in size[:2])
        xs = box[0][0] + (np.arange(nx) + 0.5) * size[0] / nx
        ys = box[0][1] + (np.arange(ny) + 0.5) * size[1] / ny
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        top = np.full(gx.size, box[1][2] - b.tol)
        points.append(np.stack([gx.ravel(), gy.ravel(), top], axis=1))
        cells.append(np.full(gx.size, c, dtype=np.int64))
        areas.append(np.full(gx.size, size[0] * size[1] / (nx * ny) * b.mpu ** 2))
    points, cells, areas = np.concatenate(points), np.concatenate(cells), np.concatenate(areas)
    reach = b.boxes[cells, 1, 2] - b.boxes[cells, 0, 2] + w.eye_height
    floor = np.full(len(points), np.nan)
    for r in np.unique(reach):   # one cast per cell height
        at = reach == r
        floor[at] = b.floor_below(points[at], r, through=True)
    eye = points.copy()
    eye[:, 2] = floor + w.eye_height
    keep = np.isfinite(floor)
    keep[keep] = (eye[keep, 2] >= b.boxes[cells[keep], 0, 2]) & \
        (eye[keep, 2] < b.boxes[cells[keep], 1, 2])
    idx = np.flatnonzero(keep)
    # Headroom above the floor, clearance around the eye and the knee
    feet = eye[idx] - np.array([0.0, 0.0, w.eye_height - b.tol])
    ok = b.clear(feet, np.tile([0.0, 0.0, w.headroom - b.tol], (len(idx), 1)))
    angles = np.arange(8) * (math.pi / 4)
    around = np.stack([np.cos(angles), np.sin(angles), np.zeros(8)], axis=1) * w.clearance
    for lift in (0.0, 2.0 * w.step - w.eye_height):
        origins = np.repeat(eye[idx] + np.array([0.0, 0.0, lift]), 8, axis=0)
        ok &= b.clear(origins, np.tile(around, (len(idx), 1))).reshape(-1, 8).all(axis=1)
    idx = idx[ok]
    return Stands(eye[idx], cells[idx], areas[idx])


# ---------------------------------------------------------------- the graph

def _pairs(points: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """All pairs i < j of points within radius of each other (by spatial hashing)."""
    if len(points) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    key = np.floor(points / radius).astype(np.int64)
    key -= key.min(axis=0) - 1
    dims = key.max(axis=0) + 2
    code = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    order = np.argsort(code, kind="stable")
    ordered = code[order]
    pi, pj = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                near = code + (dx * dims[1] + dy) * dims[2] + dz
                lo = np.searchsorted(ordered, near, "left")
                count = np.searchsorted(ordered, near, "right") - lo
                i = np.repeat(np.arange(len(points)), count)
                start = np.repeat(lo - (np.cumsum(count) - count), count)
                j = order[start + np.arange(count.sum())]
                keep = (i < j) & (np.linalg.norm(points[i] - points[j], axis=1) <= radius)
                pi.append(i[keep])
                pj.append(j[keep])
    i, j = np.concatenate(pi), np.concatenate(pj)
    order = np.lexsort((j, i))
    return i[order], j[order]


class Graph:
    """The walk graph: standing samples, then three nodes per doorway."""

    def __init__(self, b: Building, stands: Stands, doors: list[Doorway], group: np.ndarray):
        k = len(stands.eye)
        door_points = [p for d in doors for p in (d.before, d.middle, d.after)]
        self.pos = np.concatenate([stands.eye, np.array(door_points).reshape(-1, 3)])
        node_group = [group[stands.cell]]
        for d in doors:
            node_group.append([group[b.part.locate(d.before)], -1,
                               group[b.part.locate(d.after)]])
        self.group = np.concatenate(node_group).astype(np.int64)
        self.fixed = np.arange(len(self.pos)) >= k   # doorway points stay on the way
        self.middle = {k + 3 * n + 1: d for n, d in enumerate(doors)}
        # Edges within a group, checked, then through each doorway
        i, j = _pairs(self.pos, NEIGHBOURS * b.walker.grid)
        same = (self.group[i] == self.group[j]) & (self.group[i] >= 0)
        i, j = i[same], j[same]
        ok = b.walkable(self.pos[i], self.pos[j])
        i, j = i[ok], j[ok]
        through = np.arange(len(doors)) * 3 + k
        i = np.concatenate([i, through, through + 1])
        j = np.concatenate([j, through + 1, through + 2])
        weight = np.linalg.norm(self.pos[i] - self.pos[j], axis=1)
        self.n_edges = len(i)
        self.adjacent: list[list[tuple[float, int]]] = [[] for _ in range(len(self.pos))]
        for a, c, wt in zip(i.tolist(), j.tolist(), weight.tolist()):
            self.adjacent[a].append((wt, c))
            self.adjacent[c].append((wt, a))
        sets = DisjointSets(len(self.pos))
        for a, c in zip(i.tolist(), j.tolist()):
            sets.join(a, c)
        self.component = np.array([sets.find(n) for n in range(len(self.pos))])

    def nearest(self, source: int, targets: set[int]) -> list[int]:
        """The shortest walk from source to the nearest of targets, as nodes."""
        dist = {source: 0.0}
        before: dict[int, int] = {}
        heap = [(0.0, source)]
        while heap:
            d, n = heapq.heappop(heap)
            if d > dist[n]:
                continue
            if n in targets:
                way = [n]
                while way[-1] != source:
                    way.append(before[way[-1]])
                return way[::-1]
            for wt, m in self.adjacent[n]:
                if d + wt < dist.get(m, math.inf):
                    dist[m] = d + wt
                    before[m] = n
                    heapq.heappush(heap, (d + wt, m))
        raise TourError("no walk left to a room the start was found to reach")

    def straightened(self, b: Building, way: list[int]) -> list[int]:
        """The way with graph nodes dropped while the direct walk stays possible."""
        out = [way[0]]
        i = 0
        while i < len(way) - 1:
            j = i + 1
            while j + 1 < len(way) and not self.fixed[way[j]] \
                    and b.walkable(self.pos[way[i]], self.pos[way[j + 1]])[0]:
                j += 1
            out.append(way[j])
            i = j
        return out


# ---------------------------------------------------------------- the tour

def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _level(v: np.ndarray) -> np.ndarray:
    """The horizontal part of a direction, unit length (x when it has none)."""
    h = np.array([v[0], v[1], 0.0])
    return _unit(h) if np.linalg.norm(h) > 0 else np.array([1.0, 0.0, 0.0])


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


def _turn(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """The gaze a fraction s of the way from a to b: about the vertical, the
    shorter way round (anticlockwise when opposite), the elevation linear."""
    az_a, az_b = math.atan2(a[1], a[0]), math.atan2(b[1], b[0])
    turn = (az_b - az_a + math.pi) % (2 * math.pi) - math.pi
    if turn <= -math.pi + 1e-12:
        turn = math.pi
    el_a = math.atan2(a[2], math.hypot(a[0], a[1]))
    el_b = math.atan2(b[2], math.hypot(b[0], b[1]))
    az, el = az_a + s * turn, el_a + s * (el_b - el_a)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _turn_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle the gaze sweeps turning from a to b as _turn does (in 8 chords)."""
    return sum(_angle(_turn(a, b, k / 8), _turn(a, b, (k + 1) / 8)) for k in range(8))


def _first_least(values: np.ndarray, tol: float) -> int:
    """The first index whose value is within tol of the least: of samples
    equally near (two either side of a room's centre), the first, in any frame
    the model is turned into, not the one rounding of its coordinates favours."""
    values = np.asarray(values, dtype=np.float64)
    return int(np.flatnonzero(values <= values.min() + tol)[0])


def _rounded(b: Building, points: list[np.ndarray]) -> list[np.ndarray]:
    """The way with its corners rounded.

    A corner B between A and C becomes a quadratic Bezier curve from B - r
    u_in to B + r u_out (r at most CORNER_M and half of each leg), as keys
    CORNER_STEP of turn apart, when the walk across it is possible (r is
    halved up to three times until it is, else the corner stays sharp). The
    spline through the keys then keeps to the walking speed round a corner
    as along a straight, and the curve stays within the corner's triangle.
    """
    out = [points[0]]
    for p in points[1:]:                     # doorways back to back share a point
        if np.linalg.norm(p - out[-1]) > b.tol:
            out.append(p)
    points, out = out, [out[0]]
    for a, c, d in zip(points, points[1:], points[2:]):
        legs = float(np.linalg.norm(c - a)), float(np.linalg.norm(d - c))
        turn = _angle(c - a, d - c)
        r = min(CORNER_M / b.mpu, 0.5 * legs[0], 0.5 * legs[1])
        curve = [c]
        # A turn of a whole number of CORNER_STEPs (45 or 90 degrees on a grid)
        # takes that many keys in any frame, not one more where rounding says
        steps = turn / CORNER_STEP - ANGLE_TIE
        for _ in range(4 if steps >= 1.0 else 0):
            p0, p2 = c + r / legs[0] * (a - c), c + r / legs[1] * (d - c)
            if b.walkable(p0, p2)[0]:
                s = np.arange(int(math.ceil(steps)) + 1)[:, None]
                s = s / s[-1]
                curve = list((1 - s) ** 2 * p0 + 2 * s * (1 - s) * c + s ** 2 * p2)
                break
            r *= 0.5
        out += curve
    if len(points) > 1:
        out.append(points[-1])
    return out


class _Keys:
    """Keys being laid: eye, gaze and time of each, and where the viewer stands.

    Times are absolute (schemas/path.md): a key after a stop comes the
    stop's duration later than the walk alone would put it.
    """

    def __init__(self, walker: Walker, spacing: float, tol: float):
        self.w = walker
        self.spacing = spacing
        self.tol = tol
        self.eye: list[np.ndarray] = []
        self.gaze: list[np.ndarray] = []
        self.t: list[float] = []
        self.stops: dict[int, float] = {}    # key index -> seconds stood there

    def add(self, eye: np.ndarray, gaze: np.ndarray) -> None:
        """A key after the last: its time the walk or the turn, the longer."""
        if not self.t:
            self.t.append(0.0)
        else:
            walk = float(np.linalg.norm(eye - self.eye[-1])) / self.w.speed
            turn = _angle(gaze, self.gaze[-1]) / math.radians(self.w.turn_rate)
            pause = self.stops.get(len(self.t) - 1, 0.0)
            self.t.append(self.t[-1] + pause + max(walk, turn, HOLD))
        self.eye.append(eye)
        self.gaze.append(gaze)

    def hold(self) -> None:
        """A copy of the last key HOLD later. The spline's tangent at a key
        comes from its neighbours: a copy beside the keys where the viewer
        stops and starts keeps the walk into and out of a stop straight at
        the walking speed, and still while it turns."""
        self.add(self.eye[-1].copy(), self.gaze[-1].copy())

    def stand(self) -> None:
        """Stand still at the last key for the walker's stop."""
        self.stops[len(self.t) - 1] = self.w.stop

    def turn_to(self, gaze: np.ndarray) -> None:
        """Turn on the spot at the last key to a gaze, MAX_KEY_TURN a key at most."""
        start = self.gaze[-1]
        n = int(math.ceil(_turn_angle(start, gaze) / MAX_KEY_TURN - 1e-9))
        if n:
            self.hold()
        for k in range(1, n + 1):
            self.add(self.eye[-1].copy(), _turn(start, gaze, k / n))
        if n:
            self.hold()

    def walk(self, points: list[np.ndarray], onward: np.ndarray) -> float:
        """Walk along a polyline (points apart) from the last key; return its length.

        The gaze looks `look_ahead` further along the way, and past its end
        straight on along `onward`, so that the viewer arrives facing it.
        """
        pts = np.array(points)
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(lengths)])

        def at(s: float) -> np.ndarray:
            if s >= along[-1]:
                return pts[-1] + (s - along[-1]) * onward
            k = min(int(np.searchsorted(along, s, side="right")) - 1, len(lengths) - 1)
            return pts[k] + (s - along[k]) / lengths[k] * (pts[k + 1] - pts[k])

        def gaze(s: float) -> np.ndarray:
            return _unit(at(s + self.w.look_ahead) - at(s))

        # A key at every corner and at most `spacing` apart, more where the gaze turns
        stations = [0.0]
        for k, length in enumerate(lengths):
            n = max(1, int(math.ceil(length / self.spacing - 1e-9)))
            stations += [float(along[k]) + float(length) * (q + 1) / n for q in range(n)]
        stations[-1] = float(along[-1])
        for _ in range(8):
            finer = [stations[0]]
            for s0, s1 in zip(stations, stations[1:]):
                if s1 - s0 > 8 * self.tol and _angle(gaze(s0), gaze(s1)) > MAX_KEY_TURN:
                    finer.append(0.5 * (s0 + s1))
                finer.append(s1)
            if len(finer) == len(stations):
                break
            stations = finer
        self.turn_to(gaze(0.0))
        for s in stations[1:]:
            self.add(at(s), gaze(s))
        return float(along[-1])

    def events(self) -> list:
        """The path's key and stop records in time order."""
        out = []
        for k, (t, eye, gaze) in enumerate(zip(self.t, self.eye, self.gaze)):
            out.append(path.Key(round(t, 6), eye, self.w.fov, gaze=gaze))
            if k in self.stops:
                out.append(path.Stop(round(t, 6), self.stops[k]))
        return out


def _start(graph: Graph, stands: Stands, stand_room: np.ndarray, area: list[float],
           start) -> tuple[int, int]:
    """(start room, the graph component the tour walks in).

    area  : each room's standing area
    start : None (the default of the module doc), a room id, or (3,) a point
    (the room of the standing sample nearest to it).
    """
    comp = graph.component[:len(stand_room)]
    in_room = np.flatnonzero(stand_room >= 0)
    reach: dict[int, set[int]] = {}
    for s in in_room.tolist():
        reach.setdefault(int(comp[s]), set()).add(int(stand_room[s]))

    def widest(components) -> int:
        return min(components, key=lambda c: (-len(reach[c]), min(reach[c]), c))

    if start is None:
        home = widest(reach)
        return min(reach[home], key=lambda r: (-area[r], r)), home
    if isinstance(start, (int, np.integer)):
        if not 0 <= start < len(area):
            raise TourError(f"--start {start}: no such room (rooms 0..{len(area) - 1})")
        return int(start), widest({int(c) for c in comp[in_room[stand_room[in_room] == start]]})
    gap = np.linalg.norm(stands.eye[in_room] - np.asarray(start, dtype=np.float64), axis=1)
    nearest = in_room[_first_least(gap, 1e-9 * float(gap.max()))]
    return int(stand_room[nearest]), int(comp[nearest])


def plan(part: partition.Partition, cf: cell.CellFile, pf: poly.PolyFile, opaque: np.ndarray,
         walker: Walker = Walker(), start=None) -> Tour:
    """The tour of a model (module doc).

    opaque : (p,) bool per polygon of pf (walklib.visibility.cells.opaque_mask)
    start  : None, a room id, or a point in model units

    A partition with a frame is toured in the frame's coordinates (the
    model turned into them, its z axis up) and the tour turned back. Where
    the frame is tilted (its z axis is not the world's), the keys carry the
    frame's z axis as their up, so that the eye height is above the model's
    floors and the view stands upright on them.
    """
    if part.frame is None:
        return _plan(part, cf, pf, opaque, walker, start)
    if start is not None and not isinstance(start, (int, np.integer)):
        start = part.to_local(start)
    local = _plan(dataclasses.replace(part, frame=None), cf,
                  subdivide.in_frame(pf, part.frame), opaque, walker, start)
    back = part.to_world
    if np.abs(np.asarray(part.frame)[2] - (0.0, 0.0, 1.0)).max() > TILT:
        local = dataclasses.replace(local, events=[
            dataclasses.replace(e, up=np.array([0.0, 0.0, 1.0]))
            if isinstance(e, path.Key) and e.up is None else e for e in local.events])
    events = [dataclasses.replace(e, **{k: back(getattr(e, k)) for k in
                                        ("eye", "look_at", "gaze", "up")
                                        if getattr(e, k) is not None})
              if isinstance(e, path.Key) else e for e in local.events]
    rooms = [dataclasses.replace(r, stop=None if r.stop is None else back(r.stop))
             for r in local.rooms]
    return dataclasses.replace(local, events=events, rooms=rooms,
                               doorways=[back(d) for d in local.doorways])


def _plan(part: partition.Partition, cf: cell.CellFile, pf: poly.PolyFile, opaque: np.ndarray,
          walker: Walker = Walker(), start=None) -> Tour:
    """The tour in the partition's coordinates (a partition without a frame)."""
    b = Building(part, cf, pf, opaque, walker)
    group, openings, closed = rooms_and_doors(b, cf)
    stands = standing(b)
    if not len(stands.eye):
        raise TourError("nowhere to stand: no floor-like opaque polygon with "
                        f"{walker.headroom:g} m of headroom inside a cell")
    doors, blocked = doorways(b, openings)
    graph = Graph(b, stands, doors, group)
    # Rooms: the groups with enough standing area, numbered by their lowest cell
    stand_group = group[stands.cell]
    area = {int(g): float(stands.area[stand_group == g].sum()) for g in np.unique(stand_group)}
    rooms: list[Room] = []
    room_of: dict[int, int] = {}
    for g in sorted(area):
        if area[g] >= walker.min_room_area:
            room_of[g] = len(rooms)
            rooms.append(Room(len(rooms), np.flatnonzero(group == g).tolist(), area[g]))
    if not rooms:
        raise TourError(f"no room: no group of cells holds {walker.min_room_area:g} m^2 "
                        "to stand on")
    stand_room = np.array([room_of.get(int(g), -1) for g in stand_group], dtype=np.int64)
    first, home = _start(graph, stands, stand_room, [r.area for r in rooms], start)
    # Where to stop in each room: the sample nearest the centre of those reached
    comp = graph.component[:len(stands.eye)]
    stop_node: dict[int, int] = {}
    for room in rooms:
        there = np.flatnonzero((stand_room == room.id) & (comp == home))
        if len(there):
            eyes = stands.eye[there]
            node = int(there[_first_least(np.linalg.norm(eyes - eyes.mean(axis=0), axis=1),
                                          b.tol)])
            stop_node[room.id] = node
            room.stop = graph.pos[node].copy()
    skipped = [r.id for r in rooms if r.id not in stop_node]
    # The start room: face its farthest sample in view
    here = stop_node[first]
    there = np.flatnonzero((stand_room == first) & (comp == home))
    eye = graph.pos[here]
    seen = there[b.clear(np.tile(eye, (len(there), 1)), stands.eye[there] - eye)
                 | (there == here)]
    far = seen[_first_least(-np.hypot(*(stands.eye[seen, :2] - eye[:2]).T), b.tol)]
    keys = _Keys(b.walker, KEY_SPACING_M / b.mpu, b.tol)
    keys.add(eye.copy(), _level(stands.eye[far] - eye))
    keys.stand()
    # Nearest room not yet visited, until none is left
    order, crossed, length = [first], [], 0.0
    left = {node: room for room, node in stop_node.items() if room != first}
    while left:
        way = graph.straightened(b, graph.nearest(here, set(left)))
        points = _rounded(b, [graph.pos[n] for n in way])
        length += keys.walk(points, _level(points[-1] - points[-2]))
        keys.stand()
        crossed += [graph.middle[n].middle for n in way if n in graph.middle]
        here = way[-1]
        order.append(left.pop(here))
    counts = {"standing samples": len(stands.eye), "walk edges": graph.n_edges,
              "doorways": len(doors), "doorways not walkable": blocked,
              "closed openings": closed}
    return Tour(keys.events(), rooms, order, skipped, crossed, length * b.mpu, counts,
                b.floors_face_out)
