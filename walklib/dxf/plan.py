"""A 2D floor plan made into a 3D model: plan2dxf's work.

Most architects' drawings are plans: the lines of walls, door swings and
glass at z = 0, no faces. This module reads such a plan, recognises what its
lines draw by their layers (a .planmap, formats/planmap.py: the user's rules,
then the built-in NCS/AIA defaults plan_defaults.planmap), and builds the
storey they describe as faces, which plan2dxf writes as a 3D DXF for the rest
of the chain. In the plan's own units throughout; the settings are metres.

Walls. The wall layers' lines, arcs and polylines are healed and joined into
the wall poché, the closed regions between a wall's faces: line ends within
the heal tolerance are snapped together or onto the line they stop short of,
the lines noded (shapely's snap-rounding noding, which also splits
self-intersecting lines) and polygonized; two open ends of parallel lines
that stop within a wall thickness of each other (a wall's faces ending at a
doorway with no jamb line drawn) are closed. The faces of the result that
are thin (that vanish when shrunk by half the largest wall thickness) are
the poché; the others are the rooms between the walls. A wall line that
bounds no poché (a plan drawn with single lines, or a single line among
double ones) becomes a wall of the default thickness about it; a short
overshoot past a wall's corner is dropped.

Openings. A wall end (a short edge of the poché whose neighbours run back
along the wall) faces a gap: the strip in front of it, up to the widest
opening, runs to the next wall. A gap bridged by a door symbol (a door
layer's swing arc or leaf within a wall thickness of it) or an opening
layer's line is a doorway up to the door head, with the wall closed above
it; one that glass crosses, or one marked on an opening layer with no swing
arc in an outside wall, is a window from the sill to the window head, wall
below and above. A gap whose lines draw two leaves side by side, offset
across the wall and staggered along it, with no swing arc, is a sliding
door, whatever the layer and the wall (`is_sliding`). Glass drawn along a
continuous wall is a window cut into it. A gap that nothing bridges stays
open to the full height: the walls just end there. A door swing at no gap
(a door in a run of glass, or between glass and a wall: the Barcelona
Pavilion's entrances) draws its own doorway (`free_doors`): the line of
its shut leaves, carried on to the wall, column or glass that each end
stops short of; it is open to the door head, with glass above where the
drawing runs glass across it and nothing (a full-height glass door) where
the glass stops at it. Glass that stands free (outside every wall) is
glazing from the floor to the storey height, stopping at such doorways;
the two lines of a pane, within 0.1 m of each other, make one face.

Columns, floor, ceiling, rooms. Closed outlines (or lines that enclose
regions) on column layers are extruded to the storey height. The floor is
the region of the floor and footprint layers, else the outline of the
walls; the ceiling (at the storey height, facing down) the region of the
ceiling, roof and overhead-projection layers, else the floor; wall and
column tops that no ceiling covers are capped. The rooms are the regions
the walls, openings, columns and glass enclose.

Pools. The closed outlines of pool and water layers, and the regions that
the floor layers and the walls surround but do not pave (the pavilion's
two pools, which its tiles stop at), are left out of the floor; a pool's
floor lies the pool depth below, with sides down to it (depth 0: nothing
there, a void).

Storeys. Several plans, the lowest first, one plan whose layer names tag
two or more storeys (L1-A-WALL, L2-A-WALL: `LEVEL_TAG`), or one plan
repeated, are stacked a storey height and a slab thickness apart (`storeys_to_model`).
The slab between two storeys is the lower one's ceiling and the upper
one's floor, less an opening over each stair the lower plan draws (the
regions its stair layers outline or enclose). Where the stair's lines cut
it into three or more treads of one size in a row, they become steps that
rise evenly from the lower floor to the upper one, towards +x (else +y)
along the flight, so that the tour can walk up them.

Units come from $INSUNITS unless the geometry contradicts it: the walls'
thickness, the door swings' width and the plan's size are tried in each
unit, and a header whose unit makes them implausible (a house plan whose
walls would be 4 mm thick) is overruled, with a message; an explicit unit
overrides both.
"""
from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import linemerge, polygonize

from formats import jsonl, planmap
from walklib import cli
from walklib.dxf import drawing, dxfscene
from walklib.dxf import units as drawing_units
from walklib.geom.sets import DisjointSets

# The built-in rules, package data beside this module
DEFAULTS = "plan_defaults.planmap"

# The two lines of one pane of glass are at most this far apart (m)
GLASS_PAIR_M = 0.1
# How far beyond a wall's face a point is looked for outside the building (m)
PROBE_M = 0.3
# The narrowest gap between walls that can be an opening (m)
MIN_OPENING_M = 0.25
# A door's end meets a wall or glass this far beside its way, when nothing lies on it (m)
BESIDE_M = 0.15
# Straight lines are parallel within this angle
PARALLEL = math.radians(2.0)
# A wall end's neighbouring edges run back along the wall within this angle
JAMB_ANGLE = math.radians(30.0)
# Two open line ends are a wall's faces when they leave in directions this close
END_ANGLE = math.radians(15.0)

# What a plausible plan measures in metres, to test a unit against (the door
# widths and the units tried are the 3D drawings' own, walklib/dxf/units.py)
WALL_THICKNESS_RANGE_M = (0.05, 1.0)
PLAN_SIZE_RANGE_M = (2.0, 2000.0)

# The layers of the 3D model: name -> ACI colour (samples/dxfkit.py's colours)
LAYERS = {"A-WALL": 8, "A-WALL-HEAD": 9, "A-WALL-SILL": 9, "A-WALL-JAMB": 9,
          "A-GLAZ": 140, "A-COLS": 252, "A-FLOR": 40, "A-FLOR-EDGE": 40, "A-FLOR-POOL": 150,
          "A-FLOR-STRS": 42, "A-CLNG": 254}
INSUNITS_CODES = {name: code for code, name in dxfscene.INSUNITS_NAMES.items()}
IMPERIAL = {"in", "ft", "mi", "yd", "uin", "mil"}


@dataclass(frozen=True)
class Settings:
    """How a plan becomes 3D. Lengths in metres, areas in square metres.

    storey_height      : walls, columns and free glass rise to it; the ceiling is there
    door_head          : the top of a doorway
    sill, window_head  : the bottom and top of a window
    wall_thickness     : the thickness given to a wall drawn as a single line
    max_wall_thickness : the thickest wall; thinner regions between wall lines are poché
    max_opening        : the widest gap in a wall that can be an opening
    heal_tolerance     : line ends this close are joined
    min_room_area      : the smallest enclosed region counted as a room
    arc_angle          : the largest angle (degrees) one straight piece of an arc spans
    pool_depth         : a pool's floor lies this far below the storey's floor (0: no
                         floor there at all)
    slab_thickness     : the slab between one storey's ceiling and the next one's floor
    """

    storey_height: float = 3.0
    door_head: float = 2.1
    sill: float = 0.9
    window_head: float = 2.1
    wall_thickness: float = 0.15
    max_wall_thickness: float = 0.5
    max_opening: float = 5.0
    heal_tolerance: float = 0.01
    min_room_area: float = 1.0
    arc_angle: float = 15.0
    pool_depth: float = 0.6
    slab_thickness: float = 0.3


@lru_cache(maxsize=None)
def default_rules() -> planmap.PlanMap:
    """The built-in NCS/AIA layer rules and name heuristics."""
    data = resources.files(__package__).joinpath(DEFAULTS).read_bytes()
    return planmap.read(data, name=DEFAULTS)


# ---------------------------------------------------------------- reading the plan

@dataclass
class Curve:
    """One curve of the plan in world (x, y).

    points : (n, 2) float; a closed curve repeats its first point last
    arc    : drawn as an arc (an ARC, or a polyline with bulges): a door swing
    radius : an ARC's radius, else None
    centre : an ARC's centre (2,), else None
    """

    role: str
    layer: str
    kind: str
    points: np.ndarray
    closed: bool
    arc: bool
    radius: float | None
    centre: np.ndarray | None = None

    @property
    def line(self) -> LineString:
        return LineString(self.points)


@dataclass
class Plan:
    """The curves of a plan by role, and what was left out, by layer.

    ignored   : layer -> (rule label, Counter of DXF types) for ignored entities
    unmatched : layer -> Counter of DXF types of curves no rule matched
    roles     : layer -> (rule label, role) of the layers that hold curves in use
    """

    curves: dict[str, list[Curve]] = field(default_factory=lambda: defaultdict(list))
    ignored: dict[str, tuple[str, Counter]] = field(default_factory=dict)
    unmatched: dict[str, Counter] = field(default_factory=lambda: defaultdict(Counter))
    roles: dict[str, tuple[str, str]] = field(default_factory=dict)
    layers_seen: Counter = field(default_factory=Counter)


# A storey's tag at the start of a layer's name (after any external-reference
# prefix): L1-A-WALL, L02_A-DOOR, LEVEL 2-WALLS, FL3 A-GLAZ, 01-A-WALL
LEVEL_TAG = re.compile(r"^(?:(?:L|LV|LVL|LEVEL|FL|FLR|FLOOR|STOREY|STORY)[ _-]?(\d{1,3})"
                       r"|(\d{1,2}))[ _-](?=\S)", re.IGNORECASE)
UNTAGGED = "no storey tag (the plan's layers are tagged by storey)"


def level_of(layer: str) -> tuple[int | None, str]:
    """A layer's storey tag and its name without it (None and the name when untagged)."""
    bare = planmap.bare_layer(layer)
    m = LEVEL_TAG.match(bare)
    if not m:
        return None, layer
    return int(m.group(1) or m.group(2)), bare[m.end():]


def plan_levels(doc) -> list[int]:
    """The storeys that the layer names of a drawing's entities tag, lowest
    first, when they tag two or more."""
    layers = {e.dxf.layer for e in doc.modelspace()} | \
        {e.dxf.layer for block in doc.blocks if not block.name.startswith("*")
         for e in block}
    levels = sorted({n for layer in layers for n in [level_of(layer)[0]] if n is not None})
    return levels if len(levels) >= 2 else []


def read_plan(doc, rules: planmap.PlanMap, msgs: cli.Messages, arc_angle: float,
              level: int | None = None) -> Plan:
    """Every curve of the drawing, inserts included, sorted by its layer's role;
    with `level`, only those of the layers tagged with that storey (`LEVEL_TAG`),
    matched by their names without the tag."""
    from ezdxf import path as ezpath

    plan = Plan()
    styles = dxfscene.Styles(doc)
    segments = max(1, math.ceil(90.0 / arc_angle - 1e-9))   # per quarter circle
    for entity, ctx, cell in dxfscene.walk(doc, msgs):
        if cell is not None:
            continue
        kind = entity.dxftype()
        layer = styles.layer(entity, ctx)
        named = layer
        if level is not None:
            tag, named = level_of(layer)
            if tag is None:
                plan.ignored.setdefault(layer, (UNTAGGED, Counter()))[1][kind] += 1
                continue
            if tag != level:
                continue
        is_curve = kind in dxfscene.CURVE_TYPES and kind not in ("XLINE", "RAY") and not (
            kind == "POLYLINE" and (entity.is_poly_face_mesh or entity.is_polygon_mesh))
        if is_curve:
            plan.layers_seen[layer] += 1
        rule = rules.rule_for(named, ctx.block if ctx else None, styles.colour(entity, ctx, layer))
        if not is_curve or (rule is not None and rule.role == "ignore"):
            label = rule.label if rule is not None and rule.role == "ignore" else "not a curve"
            plan.ignored.setdefault(layer, (label, Counter()))[1][kind] += 1
            continue
        if rule is None:
            plan.unmatched[layer][kind] += 1
            continue
        curve = _curve(entity, ctx, rule.role, layer, ezpath, segments)
        if curve is None:
            plan.ignored.setdefault(layer, ("empty curve", Counter()))[1][kind] += 1
            continue
        plan.curves[rule.role].append(curve)
        plan.roles[layer] = (rule.label, rule.role)
    return plan


def _curve(entity, ctx, role, layer, ezpath, segments) -> Curve | None:
    """One DXF curve as a Curve in world (x, y), arcs cut into `segments` a quarter."""
    kind = entity.dxftype()
    if kind == "LINE":
        xyz = np.array([tuple(entity.dxf.start), tuple(entity.dxf.end)], dtype=np.float64)
    else:
        path = ezpath.make_path(entity)
        xyz = np.array([tuple(v) for v in path.flattening(1e300, segments)], dtype=np.float64)
    if len(xyz) < 2:
        return None
    scale = 1.0
    if ctx is not None:
        m = ctx.world_from_block
        xyz = xyz @ m[:3, :3] + m[3, :3]
        scale = math.sqrt(abs(np.linalg.det(m[:2, :2])))
    pts = xyz[:, :2]
    if kind in ("LINE", "ARC"):
        closed = False
    elif kind in ("LWPOLYLINE", "POLYLINE"):
        closed = bool(entity.is_closed) or np.array_equal(pts[0], pts[-1])
    else:   # a circle, or an ellipse or spline that comes back to its start
        size = float(np.ptp(pts, axis=0).max())
        closed = kind == "CIRCLE" or bool(np.allclose(pts[0], pts[-1], rtol=0.0,
                                                      atol=1e-9 * max(size, 1.0)))
    if closed and not np.array_equal(pts[0], pts[-1]):
        pts = np.vstack([pts, pts[:1]])
    arc = kind == "ARC" or (kind in ("LWPOLYLINE", "POLYLINE") and entity.has_arc)
    radius = float(entity.dxf.radius) * scale if kind == "ARC" else None
    centre = None
    if kind == "ARC":
        c = np.array([tuple(entity.ocs().to_wcs(entity.dxf.center))], dtype=np.float64)
        if ctx is not None:
            c = c @ ctx.world_from_block[:3, :3] + ctx.world_from_block[3, :3]
        centre = c[0, :2]
    return Curve(role, layer, kind, pts, closed, arc, radius, centre)


# ---------------------------------------------------------------- units

@dataclass
class UnitsChoice:
    """The plan's units and why: the header's, one the geometry says, or the user's."""

    units: str
    header: str
    note: str | None = None   # a sentence when the header was overruled or missing


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cum, 0.5 * cum[-1])])


def wall_spacing(walls: list[Curve]) -> float | None:
    """The typical distance between a wall line and the parallel line beside it.

    For each straight piece of the wall lines, the nearest other piece that
    is parallel, overlaps it along its length and lies within 2% of the
    plan's size; the length-weighted median of those distances, or None for
    a plan with no such pairs (one drawn in single lines).
    """
    pieces = [(p, q) for c in walls for p, q in zip(c.points[:-1], c.points[1:])
              if np.hypot(*(q - p)) > 0.0]
    if len(pieces) < 2:
        return None
    ends = np.array(pieces)                                     # (m, 2, 2)
    size = float(np.hypot(*(ends.reshape(-1, 2).max(0) - ends.reshape(-1, 2).min(0))))
    reach = 0.02 * size
    lines = [LineString(e) for e in ends]
    tree = shapely.STRtree(lines)
    found, weights = [], []
    for i, (p, q) in enumerate(ends):
        u = (q - p) / np.hypot(*(q - p))
        length = np.hypot(*(q - p))
        best = None
        for j in tree.query(lines[i], predicate="dwithin", distance=reach):
            if j == i:
                continue
            a, b = ends[j]
            v = b - a
            lv = np.hypot(*v)
            if abs(u[0] * v[1] - u[1] * v[0]) > math.sin(PARALLEL) * lv:
                continue
            s0, s1 = sorted(((a - p) @ u, (b - p) @ u))
            if min(s1, length) - max(s0, 0.0) <= 0.0:
                continue
            d = abs(u[0] * (a - p)[1] - u[1] * (a - p)[0])
            if d > 1e-9 * size and (best is None or d < best):
                best = d
        if best is not None:
            found.append(best)
            weights.append(length)
    if not found:
        return None
    return _weighted_median(np.array(found), np.array(weights))


def choose_units(plan: Plan, header: str, override: str | None) -> UnitsChoice:
    """The plan's units: the override, else the header unless the geometry contradicts it.

    Each unit is scored by how many of the plan's measures (wall thickness,
    door swing width, overall size) it makes plausible, the first two
    counting double; the header's unit stands when none scores higher.
    """
    if override:
        return UnitsChoice(override, header)
    walls = plan.curves.get("wall", [])
    thickness = wall_spacing(walls)
    radii = [c.radius for role in ("door", "opening") for c in plan.curves.get(role, [])
             if c.radius is not None]
    door = float(np.median(radii)) if radii else None
    allpts = np.concatenate([c.points for c in walls]) if walls else np.zeros((0, 2))
    size = float(np.hypot(*(allpts.max(0) - allpts.min(0)))) if len(allpts) else None
    measures = [(thickness, WALL_THICKNESS_RANGE_M, 2), (door, drawing_units.DOOR_WIDTH, 2),
                (size, PLAN_SIZE_RANGE_M, 1)]

    def score(units: str) -> int:
        mpu = jsonl.UNITS_M[units]
        return sum(w for value, (lo, hi), w in measures
                   if value is not None and lo <= value * mpu <= hi)

    said = []
    if thickness is not None:
        said.append(f"walls {thickness:.4g} thick")
    if door is not None:
        said.append(f"door swings {door:.4g} wide")
    candidates = ([header] if header != "unitless" else []) + \
        [u for u in drawing_units.CANDIDATES if u != header]
    best = max(candidates, key=lambda u: score(u))
    if header != "unitless" and score(header) >= score(best):
        return UnitsChoice(header, header)
    if score(best) == 0:
        return UnitsChoice("m", header, "$INSUNITS is not set and the geometry does not say; "
                           "taking metres (give --units NAME)")
    why = " and ".join(said) or f"a plan {size:.4g} across"
    name = drawing_units.NAMES.get(best, best)
    said_by = "$INSUNITS is not set; " if header == "unitless" else \
        f"the header says {header}, but "
    return UnitsChoice(best, header, f"{said_by}{why} say {name}: reading the plan in {best} "
                       "(--units overrides)")


# ---------------------------------------------------------------- the walls' poché

@dataclass
class Walls:
    """The wall poché and what healing it took.

    poche  : the walls' plan regions (shapely Polygon or MultiPolygon)
    single : the wall lines drawn single, given the default thickness
    counts : healing counts, name -> n
    """

    poche: shapely.Geometry
    single: shapely.Geometry
    counts: Counter


def _ends(lines: list[np.ndarray]) -> list[tuple[int, int]]:
    """(line, 0 or -1) of every end of the open lines."""
    return [(i, k) for i, pts in enumerate(lines)
            if not np.array_equal(pts[0], pts[-1]) for k in (0, -1)]


def _snap_ends(lines: list[np.ndarray], tol: float, counts: Counter) -> None:
    """Move line ends within tol of each other to their mean, then ends within
    tol of another line onto it (in place)."""
    ends = _ends(lines)
    if not ends:
        return
    points = [Point(lines[i][k]) for i, k in ends]
    tree = shapely.STRtree(points)
    left, right = tree.query(points, predicate="dwithin", distance=tol)
    sets = DisjointSets(len(ends))
    for a, b in zip(left, right):
        sets.join(int(a), int(b))
    groups = sets.groups()
    for members in groups.values():
        xy = np.array([lines[ends[e][0]][ends[e][1]] for e in members])
        if len(members) > 1 and (xy != xy[0]).any():
            mean = xy.mean(axis=0)
            for e in members:
                lines[ends[e][0]][ends[e][1]] = mean
            counts["wall line ends snapped together"] += len(members)
    # Ends that stop short of (or just past) another line: onto it
    shapes = [LineString(pts) for pts in lines]
    tree = shapely.STRtree(shapes)
    alone = [e for members in groups.values() if len(members) == 1 for e in members]
    for e in alone:
        i, k = ends[e]
        p = Point(lines[i][k])
        near = [(shapes[j].distance(p), int(j)) for j in
                tree.query(p, predicate="dwithin", distance=tol) if j != i]
        near = [(d, j) for d, j in near if d > 0.0]
        if near:
            _, j = min(near)
            q = shapes[j].interpolate(shapes[j].project(p))
            lines[i][k] = (q.x, q.y)
            counts["wall line ends moved onto the line they stop at"] += 1


def _node(lines, grid: float) -> list[LineString]:
    """The lines noded at every crossing and touch (snap-rounded to `grid`)."""
    merged = shapely.unary_union([LineString(p) for p in lines], grid_size=grid)
    return [g for g in getattr(merged, "geoms", [merged]) if not g.is_empty]


def _free_ends(noded: list[LineString]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(point, unit direction away from it along its line) of every end met once."""
    degree: Counter = Counter()
    for g in noded:
        c = g.coords
        degree[c[0]] += 1
        degree[c[-1]] += 1
    out = []
    for g in noded:
        c = np.asarray(g.coords)
        for end, nxt in ((c[0], c[1]), (c[-1], c[-2])):
            if degree[tuple(end)] == 1:
                v = nxt - end
                out.append((end, v / np.hypot(*v)))
    return out


def _close_open_ends(noded: list[LineString], tmax: float) -> list[LineString]:
    """Segments joining pairs of open ends that are a wall's two faces ending.

    Two ends pair when they are within tmax of each other and their lines
    leave them in the same direction; the nearest pairs first.
    """
    ends = _free_ends(noded)
    if len(ends) < 2:
        return []
    points = [Point(p) for p, _ in ends]
    left, right = shapely.STRtree(points).query(points, predicate="dwithin", distance=tmax)
    pairs = []
    for a, b in zip(left, right):
        a, b = int(a), int(b)
        (pa, da), (pb, db) = ends[a], ends[b]
        d = float(np.hypot(*(pa - pb)))
        if a < b and d > 0.0 and da @ db > math.cos(END_ANGLE):
            pairs.append((d, a, b))
    used: set[int] = set()
    out = []
    for _, a, b in sorted(pairs):
        if a not in used and b not in used:
            used.update((a, b))
            out.append(LineString([ends[a][0], ends[b][0]]))
    return out


def build_walls(walls: list[Curve], tol: float, tmax: float, tdef: float) -> Walls:
    """The wall poché from the wall lines (module doc: Walls).

    tol, tmax, tdef: heal tolerance, largest and default wall thickness, in
    plan units.
    """
    counts: Counter = Counter()
    grid = tol / 4.0
    lines = [c.points.copy() for c in walls]
    counts["self-intersecting wall lines noded"] = sum(
        1 for c in walls if len(c.points) > 2 and not c.line.is_simple)
    _snap_ends(lines, tol, counts)
    noded = _node(lines, grid)
    jambs = _close_open_ends(noded, tmax)
    if jambs:
        counts["open wall ends closed"] = len(jambs)
        noded = _node([np.asarray(g.coords) for g in noded + jambs], grid)
    faces = list(polygonize(noded))
    thin = [f for f in faces if f.buffer(-tmax / 2.0).is_empty]
    poche = shapely.unary_union(thin) if thin else Polygon()
    # Lines that bound no poché: drawn single, given the default thickness
    rim = poche.boundary.buffer(2.0 * grid) if thin else Polygon()
    lone = [g for g in noded if not rim.covers(g)]
    chains = linemerge(lone) if lone else MultiLineString()
    chains = [g for g in getattr(chains, "geoms", [chains]) if not g.is_empty]
    kept = []
    for g in chains:
        if g.length <= tmax and thin and (Point(g.coords[0]).distance(poche) <= 2 * grid
                                          or Point(g.coords[-1]).distance(poche) <= 2 * grid):
            counts["wall line overshoots dropped"] += 1
            continue
        kept.append(g)
    if kept:
        counts["wall lines drawn single (given the default thickness)"] = len(kept)
    single = shapely.unary_union([g.buffer(tdef / 2.0, cap_style="flat", join_style="mitre")
                                  for g in kept]) if kept else Polygon()
    poche = shapely.unary_union([poche, single]).buffer(0)
    counts = Counter({k: n for k, n in counts.items() if n})
    return Walls(_clean(poche, grid, simplify=True), single, counts)


def _clean(geom, grid: float, simplify: bool = False) -> shapely.Geometry:
    """The polygons of geom larger than a grid cell; with `simplify`, first
    without the zigzags of snap-rounding (vertices within half the grid of
    the line through their neighbours). Only regions drawn in the plan are
    simplified: the regions built from them must meet them exactly."""
    if simplify:
        geom = geom.simplify(grid / 2.0)
    parts = [p for p in _polygons(geom) if p.area > grid * grid]
    return shapely.unary_union(parts) if parts else Polygon()


def _polygons(geom) -> list[Polygon]:
    """The polygons of a shapely geometry, in its order."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    return [p for g in geom.geoms for p in _polygons(g)]


def _lines(geom) -> list[LineString]:
    """The line strings of a shapely geometry, in its order."""
    if geom.is_empty:
        return []
    if isinstance(geom, LineString):
        return [geom]
    if hasattr(geom, "geoms"):
        return [l for g in geom.geoms for l in _lines(g)]
    return []


def regions(curves: list[Curve], grid: float, bounds=None) -> shapely.Geometry:
    """The region that closed curves outline or lines enclose (floor, ceiling, columns).

    bounds: lines (the walls' faces, glass) that may close the curves'
    regions: a tile pattern stops at the walls. A region they help close
    counts when the curves run along its boundary and it is no larger than
    the largest region the curves enclose by themselves (a tile cut by a
    wall, not the pool beside the paving).
    """
    shapes = [Polygon(c.points) for c in curves if c.closed and len(c.points) >= 4]
    open_lines = [c.points for c in curves if not c.closed]
    if open_lines:
        faces = list(polygonize(_node(open_lines, grid)))
        extra = [np.asarray(g.coords) for g in _lines(bounds)] if bounds is not None else []
        if extra:
            largest = max((f.area for f in faces), default=0.0)
            own = [LineString(p) for p in open_lines]
            tree = shapely.STRtree(own)
            for f in polygonize(_node(open_lines + extra, grid)):
                rim = f.boundary
                if f.area <= largest and any(
                        rim.intersection(own[int(j)].buffer(grid)).length > 2.0 * grid
                        for j in tree.query(rim, predicate="dwithin", distance=grid)):
                    faces.append(f)
        shapes += faces
    shapes = [s.buffer(0) for s in shapes]
    return _clean(shapely.unary_union(shapes), grid, simplify=True) if shapes else Polygon()


# ---------------------------------------------------------------- openings

@dataclass
class Opening:
    """A doorway or window: its plan region and heights, in plan units.

    region : the gap's (or the cut's) plan polygon
    mid    : (2, 2) float, the glazing line's ends across it
    across : the wall's thickness there
    kind   : "door" or "window"
    cut    : a window cut into a continuous wall (not a gap in it)
    free   : a doorway that its door symbol draws where no wall is (in glass, or
             between glass and a wall): `mid` is its line, `region` a sliver about it
    transom: a free doorway with glass drawn across it: glass above the head
    lintel : a free doorway between walls or columns, glass at neither end: wall above
    sliding: a doorway whose leaves are drawn side by side, offset (a sliding door)
    """

    region: Polygon
    mid: np.ndarray
    across: float
    kind: str = ""
    cut: bool = False
    sill: float = 0.0
    head: float = 0.0
    free: bool = False
    transom: bool = False
    lintel: bool = False
    sliding: bool = False


def wall_ends(poche, tmax: float, grid: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(a, b, n) of every wall end: a short edge a -> b of the poché, no
    longer than tmax, whose neighbours both run back along the wall for
    longer than the wall is thick (a post is no wall end); n is its unit
    normal pointing away from the wall."""
    out = []
    cos_jamb = math.cos(JAMB_ANGLE)
    for poly in _polygons(poche):
        poly = orient(poly, 1.0)
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)[:-1]
            k = len(c)
            for i in range(k):
                a, b = c[i], c[(i + 1) % k]
                length = float(np.hypot(*(b - a)))
                if not 2.0 * grid < length <= tmax * 1.05:
                    continue
                n = np.array([b[1] - a[1], a[0] - b[0]]) / length
                before = a - c[i - 1]
                after = c[(i + 2) % k] - b
                if before @ n > cos_jamb * max(np.hypot(*before), length) and \
                        after @ n < -cos_jamb * max(np.hypot(*after), length):
                    out.append((a, b, n))
    return out


def find_gaps(poche, obstacles, tmax: float, narrowest: float, widest: float,
              grid: float) -> list[Opening]:
    """The gaps in the walls: from each wall end, the strip in front of it up
    to the first wall or column within `widest`, if that is at least
    `narrowest` away (two facing ends give one gap)."""
    gaps: list[Opening] = []
    for a, b, n in wall_ends(poche, tmax, grid):
        t = (b - a) / np.hypot(*(b - a))
        a_in, b_in = a + grid * t, b - grid * t
        strip = Polygon([a_in + grid * n, b_in + grid * n, b_in + widest * n, a_in + widest * n])
        hit = strip.intersection(obstacles)
        if hit.is_empty:
            continue
        coords = np.concatenate([np.asarray(p.exterior.coords) for p in _polygons(hit)]
                                or [np.zeros((0, 2))])
        if not len(coords):
            continue
        depth = float(((coords - a) @ n).min())
        if depth < narrowest:
            continue
        region = Polygon([a, b, b + depth * n, a + depth * n])
        mid0 = 0.5 * (a + b)
        twin = next((g for g in gaps if g.region.intersection(region).area
                     > 0.5 * min(g.region.area, region.area)), None)
        if twin is not None:
            twin.region = twin.region.union(region)
            continue
        gaps.append(Opening(region, np.array([mid0, mid0 + depth * n]),
                            float(np.hypot(*(b - a)))))
    return gaps


def glass_in_walls(glass: list[LineString], poche, tmax: float, grid: float) -> list[Opening]:
    """Windows cut into a continuous wall where glass runs along inside it."""
    out = []
    inside = poche.buffer(-grid)
    for line in glass:
        for piece in _lines(line.intersection(inside)):
            c = np.asarray(piece.coords)
            for p, q in zip(c[:-1], c[1:]):
                length = float(np.hypot(*(q - p)))
                if length < tmax:
                    continue
                u = (q - p) / length
                v = np.array([-u[1], u[0]])
                box = Polygon([p - tmax * v, q - tmax * v, q + tmax * v, p + tmax * v])
                mid = Point(0.5 * (p + q))
                part = next((r for r in _polygons(poche.intersection(box)) if r.covers(mid)
                             or r.distance(mid) <= grid), None)
                if part is not None:
                    out.append(Opening(part, np.array([p, q]), part.area / length, cut=True))
    return out


def _assign(curves: list[Curve], gaps: list[Opening], grid: float) -> tuple[dict, list[Curve]]:
    """Each marker curve to its gap: gap index -> its curves, and the curves
    near no gap. A curve belongs to the nearest gap within that gap's wall
    thickness; of gaps it touches alike, to the one that holds more of it
    (then, for a swing arc, the one whose width is nearest its radius)."""
    by_gap: dict[int, list[Curve]] = defaultdict(list)
    away: list[Curve] = []
    if not gaps:
        return by_gap, list(curves)
    tree = shapely.STRtree([g.region for g in gaps])
    reach = max(g.across for g in gaps) + grid
    for c in curves:
        line = c.line
        near = []
        for j in tree.query(line, predicate="dwithin", distance=reach):
            gap = gaps[int(j)]
            d = gap.region.distance(line)
            if d <= gap.across + grid:
                width = float(np.hypot(*(gap.mid[1] - gap.mid[0])))
                held = line.intersection(gap.region.buffer(gap.across)).length
                fit = abs(width - c.radius) if c.radius is not None else 0.0
                near.append((round(d / grid), -held, fit, int(j)))
        if near:
            by_gap[min(near)[-1]].append(c)
        else:
            away.append(c)
    return by_gap, away


# ---------------------------------------------------------------- doors where no wall is

def _merge_collinear(segments: list[np.ndarray], tol: float) -> list[np.ndarray]:
    """Segments that lie on one line and meet (within tol) joined end to end:
    the two leaves of a double door."""
    segs = [s.copy() for s in segments]
    merged = True
    while merged:
        merged = False
        for i in range(len(segs)):
            for j in range(i + 1, len(segs)):
                a, b = segs[i], segs[j]
                u = a[1] - a[0]
                length = float(np.hypot(*u))
                if length == 0.0:
                    continue
                u = u / length
                off = [abs(u[0] * (p - a[0])[1] - u[1] * (p - a[0])[0]) for p in b]
                if max(off) > tol:
                    continue
                s = sorted([0.0, length, float((b[0] - a[0]) @ u), float((b[1] - a[0]) @ u)])
                ta = sorted((0.0, length))
                tb = sorted((float((b[0] - a[0]) @ u), float((b[1] - a[0]) @ u)))
                if tb[0] > ta[1] + tol or ta[0] > tb[1] + tol:
                    continue
                segs[i] = np.array([a[0] + s[0] * u, a[0] + s[-1] * u])
                del segs[j]
                merged = True
                break
            if merged:
                break
    return segs


def door_lines(curves: list[Curve], per_m: float) -> list[np.ndarray]:
    """The closed position of each door its swing draws: hinge to the tip of
    the shut leaf, (2, 2) float; the two leaves of a double door make one.

    A swing is an ARC of a door's width (or half a wide double door's) and
    of 45 to 180 degrees; of its two ends, the leaf drawn open ends at one
    (the door layer's lines come nearest it), the shut leaf at the other.
    """
    lo, hi = drawing_units.DOOR_WIDTH
    leaves = [c.line for c in curves if c.radius is None]
    leaf_union = shapely.unary_union(leaves) if leaves else None
    out = []
    for c in curves:
        if c.radius is None or not 0.4 * lo * per_m <= c.radius <= 1.5 * hi * per_m:
            continue
        p0, p1 = c.points[0], c.points[-1]
        chord = float(np.hypot(*(p1 - p0)))
        sweep = 2.0 * math.degrees(math.asin(min(1.0, chord / (2.0 * c.radius))))
        if not 45.0 <= sweep <= 180.0 + 1e-6:
            continue
        if leaf_union is not None:
            shut = p0 if leaf_union.distance(Point(p0)) > leaf_union.distance(Point(p1)) else p1
        else:
            shut = p1
        out.append(np.array([c.centre, shut]))
    return _merge_collinear(out, 0.05 * per_m)


def free_doors(curves: list[Curve], obstacles, glass, reach: float, per_m: float,
               grid: float) -> tuple[list[Opening], list[Curve]]:
    """Doorways that door symbols draw where the walls leave no gap for them
    (module doc: Openings): each shut door's line, carried on at either end
    to the wall, column or glass it stops short of (at most `reach` away),
    when both ends meet one. Returns them and the curves still at no doorway.
    One with glass at neither end (a gap the walls' ends did not show) gets
    a lintel: wall above its head."""
    if not curves or obstacles.is_empty:
        return [], list(curves)
    shapely.prepare(obstacles)
    out, used = [], set()
    for line in door_lines(curves, per_m):
        u = line[1] - line[0]
        length = float(np.hypot(*u))
        if length == 0.0:
            continue
        u = u / length
        ends = []
        for p, d in ((line[0], -u), (line[1], u)):
            start = p - d * min(length / 4.0, 0.05 * per_m)
            ray = LineString([start, p + reach * d])
            hit = ray.intersection(obstacles)
            if hit.is_empty:
                # else the nearest thing just beside its way (glass between mullions
                # drawn on a layer of no use)
                hit = ray.buffer(BESIDE_M * per_m, cap_style="flat").intersection(obstacles)
                if hit.is_empty:
                    ends.append(None)
                    continue
            pts = np.asarray(shapely.get_coordinates(hit))
            ends.append(p + float(max(((pts - p) @ d).min(), 0.0)) * d)
        if ends[0] is None or ends[1] is None:
            continue
        mid = np.array([ends[0], ends[1]])
        width = float(np.hypot(*(mid[1] - mid[0])))
        sliver = LineString(mid).buffer(grid, cap_style="flat")
        inner = LineString([mid[0] + 0.1 * width * u, mid[1] - 0.1 * width * u])
        transom = glass is not None and not glass.is_empty and \
            glass.intersection(inner.buffer(GLASS_PAIR_M * per_m)).length > 0.5 * inner.length
        in_glass = glass is not None and not glass.is_empty and any(
            glass.distance(Point(e)) <= BESIDE_M * per_m for e in mid)
        out.append(Opening(sliver, mid, 0.0, kind="door", free=True, transom=transom,
                           lintel=not in_glass and not transom))
        zone = LineString(mid).buffer(length)
        used.update(i for i, c in enumerate(curves) if zone.covers(c.line))
    return out, [c for i, c in enumerate(curves) if i not in used]


def _inner(mid: np.ndarray, margin: float) -> LineString:
    """The line p -> q less `margin` at either end (at least its middle third)."""
    p, q = mid
    length = float(np.hypot(*(q - p)))
    m = min(margin, length / 3.0)
    u = (q - p) / length if length else np.zeros(2)
    return LineString([p + m * u, q - m * u])


def is_sliding(g: Opening, curves: list[Curve], grid: float) -> bool:
    """Whether the curves in a gap draw a sliding door: two leaves, lines
    along the gap each over a quarter to 0.85 of its width, offset from each
    other across the wall and staggered along it (one starts at least a
    tenth of the width after the other, before or where that one ends); no
    swing arc. A pane or sill drawn across the whole width is no leaf."""
    if any(c.arc for c in curves):
        return False
    p, q = g.mid
    width = float(np.hypot(*(q - p)))
    if width == 0.0:
        return False
    u = (q - p) / width
    v = np.array([-u[1], u[0]])
    zone = g.region.buffer(grid + 0.25 * g.across)
    spans = []
    for c in curves:
        for piece in _lines(c.line.intersection(zone)):
            pts = np.asarray(piece.coords)
            for a, b in zip(pts[:-1], pts[1:]):
                d = b - a
                length = float(np.hypot(*d))
                if length < 0.2 * width or \
                        abs(u[0] * d[1] - u[1] * d[0]) > math.sin(PARALLEL) * length:
                    continue
                s0, s1 = sorted((float((a - p) @ u) / width, float((b - p) @ u) / width))
                spans.append((s0, s1, float((0.5 * (a + b) - p) @ v)))
    leaves = [s for s in spans if 0.25 <= s[1] - s[0] <= 0.85]
    return any(b[0] - a[0] >= 0.1 and b[0] <= a[1] + 0.05 and abs(a[2] - b[2]) > 2.0 * grid
               for a in leaves for b in leaves)


# ---------------------------------------------------------------- free glass

def pane_lines(glass: list[LineString], pair: float) -> list[np.ndarray]:
    """One line per pane: straight pieces of glass that are parallel, within
    `pair` of each other and overlapping, merged into their mean line.

    Returns (2, 2) float segments, in the order of their first piece.
    """
    pieces = [(p, q) for g in glass for line in _lines(g)
              for p, q in zip(np.asarray(line.coords)[:-1], np.asarray(line.coords)[1:])
              if np.hypot(*(q - p)) > 0.0]
    if not pieces:
        return []
    shapes = [LineString(pq) for pq in pieces]
    sets = DisjointSets(len(pieces))
    left, right = shapely.STRtree(shapes).query(shapes, predicate="dwithin", distance=pair)
    for a, b in zip(left, right):
        a, b = int(a), int(b)
        if a >= b:
            continue
        (p, q), (r, s) = pieces[a], pieces[b]
        u = (q - p) / np.hypot(*(q - p))
        v = s - r
        if abs(u[0] * v[1] - u[1] * v[0]) <= math.sin(PARALLEL) * np.hypot(*v):
            sets.join(a, b)
    out = []
    for members in sets.groups().values():
        p, q = pieces[members[0]]
        u = (q - p) / np.hypot(*(q - p))
        v = np.array([-u[1], u[0]])
        ends = np.array([pt for i in members for pt in pieces[i]])
        along = (ends - p) @ u
        weights = np.repeat([np.hypot(*(pieces[i][1] - pieces[i][0])) for i in members], 2)
        offset = float(((ends - p) @ v * weights).sum() / weights.sum())
        spans = sorted((min(along[2 * k], along[2 * k + 1]), max(along[2 * k], along[2 * k + 1]))
                       for k in range(len(members)))
        merged = [list(spans[0])]
        for s0, s1 in spans[1:]:
            if s0 <= merged[-1][1] + pair:
                merged[-1][1] = max(merged[-1][1], s1)
            else:
                merged.append([s0, s1])
        base = p + offset * v
        out += [np.array([base + s0 * u, base + s1 * u]) for s0, s1 in merged]
    return out


# ---------------------------------------------------------------- the model

@dataclass
class Model:
    """The storey in 3D and what it took, in plan units.

    faces  : (layer, (k, 3) float vertices) in drawing order; a face runs
             counter-clockwise seen from its front
    report : what plan2dxf prints (see `describe`), and the plan regions of
             its rooms (largest first), openings and the gaps left open
    """

    units: UnitsChoice
    faces: list[tuple[str, np.ndarray]]
    report: dict


def _vertical(p, q, z0: float, z1: float) -> np.ndarray:
    """The rectangle over p -> q from z0 to z1, facing (q - p) x z."""
    return np.array([(*p, z0), (*q, z0), (*q, z1), (*p, z1)], dtype=np.float64)


def _simple_pieces(poly: Polygon) -> list[Polygon]:
    """A polygon with holes cut into pieces without holes, by lines across
    each hole parallel to y (a DXF face has no holes)."""
    from shapely.ops import split
    if not poly.interiors:
        return [poly]
    x = poly.interiors[0].centroid.x
    y0, y1 = poly.bounds[1] - 1.0, poly.bounds[3] + 1.0
    pieces = [p for p in _polygons(split(poly, LineString([(x, y0), (x, y1)])))]
    return [q for p in pieces for q in _simple_pieces(p)]


def _horizontal(geom, z: float, up: bool) -> list[np.ndarray]:
    """The region as faces at height z, facing up or down."""
    out = []
    for poly in _polygons(geom):
        for piece in _simple_pieces(poly):
            ring = np.asarray(orient(piece, 1.0).exterior.coords)[:-1]
            if len(ring) < 3:
                continue
            face = np.column_stack([ring, np.full(len(ring), z)])
            out.append(face if up else face[::-1].copy())
    return out


def _ring_edges(geom):
    """(p, q) of every boundary edge, each polygon oriented so that its inside
    is on the left: the face over p -> q faces away from it."""
    for poly in _polygons(geom):
        poly = orient(poly, 1.0)
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)
            yield from zip(c[:-1], c[1:])


def _wall_faces(body, openings: list[Opening], top: float, grid: float):
    """(layer, face) of the walls' vertical faces: full height, and below the
    sill and above the head along each opening."""
    # An edge is cut where it meets an opening's outline; a piece belongs to
    # the opening whose outline (give or take the grid) holds its middle
    grown = [o.region.buffer(grid, join_style="mitre") for o in openings]
    tree = shapely.STRtree(grown) if grown else None
    for p, q in _ring_edges(body):
        edge = LineString([p, q])
        length = edge.length
        cuts = {0.0, 1.0}
        hits = [int(j) for j in tree.query(edge)] if tree is not None else []
        for j in hits:
            meet = edge.intersection(openings[j].region.boundary)
            for pt in np.asarray(shapely.get_coordinates(meet)):
                cuts.add(float(np.clip((pt - p) @ (q - p) / (length * length), 0.0, 1.0)))
        ts = sorted(cuts)
        for t0, t1 in zip(ts[:-1], ts[1:]):
            if (t1 - t0) * length <= grid:
                continue
            a, b = p + t0 * (q - p), p + t1 * (q - p)
            mid = Point(0.5 * (a + b))
            at = next((openings[j] for j in hits if grown[j].covers(mid)), None)
            if at is None:
                yield "A-WALL", _vertical(a, b, 0.0, top)
                continue
            if at.sill > 0.0:
                yield "A-WALL-SILL", _vertical(a, b, 0.0, at.sill)
            if at.head < top:
                yield "A-WALL-HEAD", _vertical(a, b, at.head, top)


def _opening_faces(o: Opening, walls, top: float, grid: float):
    """(layer, face) of one opening: its jambs, head soffit, sill and glass."""
    inside = o.region
    for piece in _lines(o.region.boundary.intersection(walls.buffer(grid, join_style="mitre"))):
        c = np.asarray(piece.coords)
        for p, q in zip(c[:-1], c[1:]):
            length = float(np.hypot(*(q - p)))
            if length <= 2.0 * grid:
                continue
            n = np.array([q[1] - p[1], p[0] - q[0]]) / length
            if not inside.covers(Point(0.5 * (p + q) + 2.0 * grid * n)):
                p, q = q, p
            yield "A-WALL-JAMB", _vertical(p, q, o.sill, o.head)
    if o.head < top:
        for face in _horizontal(o.region, o.head, up=False):
            yield "A-WALL-HEAD", face
    if o.sill > 0.0:
        for face in _horizontal(o.region, o.sill, up=True):
            yield "A-WALL-SILL", face
    if o.kind == "window":
        yield "A-GLAZ", _vertical(o.mid[0], o.mid[1], o.sill, o.head)


def _exterior(o: Opening, filled, probe: float) -> bool:
    """Whether the opening's wall has the outside on one side."""
    (p, q) = o.mid
    axis = q - p
    length = float(np.hypot(*axis))
    if length == 0.0:
        return False
    t = np.array([-axis[1], axis[0]]) / length
    c = np.asarray(o.region.centroid.coords[0])
    reach = 0.5 * o.across + probe
    return any(not filled.covers(Point(c + s * reach * t)) for s in (-1.0, 1.0))


def _filled(geom) -> shapely.Geometry:
    """Each polygon with its holes filled."""
    return shapely.unary_union([Polygon(p.exterior) for p in _polygons(geom)])


def _lengths_by_layer(curves: list[Curve], region) -> tuple[dict[str, float], dict[str, float]]:
    """Each layer's total curve length and the length of it within region."""
    total: dict[str, float] = defaultdict(float)
    kept: dict[str, float] = defaultdict(float)
    shapely.prepare(region)
    for c in curves:
        line = c.line
        total[c.layer] += line.length
        if not region.is_empty:
            kept[c.layer] += line.length if region.covers(line) else \
                line.intersection(region).length
    return dict(total), dict(kept)


@dataclass
class Bridged:
    """The walls with their openings, in plan units.

    poche     : the wall poché less the windows cut into it
    openings  : the doorways and windows (gaps bridged, and cuts)
    open_gaps : the regions of the gaps that nothing bridges
    panes     : (2, 2) float lines of the free-standing glass
    enclosure : everything that bounds a room: poché, openings, columns, glass
    away      : the door and opening symbols at no gap
    """

    poche: shapely.Geometry
    openings: list[Opening]
    open_gaps: list[Polygon]
    panes: list[np.ndarray]
    enclosure: shapely.Geometry
    away: list[Curve]


def bridge(curves: dict, poche, columns, settings: Settings, per_m: float,
           grid: float) -> Bridged:
    """The openings of the walls (module doc: Openings) and the free glass."""
    tmax = settings.max_wall_thickness * per_m
    # Glass cut into continuous walls; the gaps in the walls and what bridges them
    glass = [c.line for c in curves.get("glazing", [])]
    glass_union = shapely.unary_union(glass) if glass else LineString()
    cut = glass_in_walls(glass, poche, tmax, grid)
    if cut:
        poche = _clean(poche.difference(shapely.unary_union([o.region for o in cut])), grid)
    gaps = find_gaps(poche, shapely.unary_union([poche, columns]), tmax,
                     MIN_OPENING_M * per_m, settings.max_opening * per_m, grid)
    gaps = [g for g in gaps if not any(g.region.intersection(o.region).area
                                       > 0.5 * g.region.area for o in cut)]
    doors, doors_away = _assign(curves.get("door", []), gaps, grid)
    marks, marks_away = _assign(curves.get("opening", []), gaps, grid)
    glazed = {i for i, g in enumerate(gaps)
              if glass and g.region.buffer(-grid).intersects(glass_union)}
    bridged = [i for i in range(len(gaps)) if i in glazed or i in doors or i in marks]
    # Door symbols at no gap: doorways where they stand (in glass, or between
    # glass and a wall)
    away = doors_away + marks_away
    stops = shapely.unary_union([poche, columns, glass_union.buffer(grid)]
                                + [gaps[i].region for i in bridged])
    free, away = free_doors(away, stops, glass_union, tmax, per_m, grid)
    # Glass outside every wall and opening stands free
    taken = shapely.unary_union([poche.buffer(grid)] + [gaps[i].region.buffer(grid)
                                                        for i in bridged]
                                + [o.region.buffer(grid) for o in cut]
                                + [_inner(o.mid, GLASS_PAIR_M * per_m).buffer(
                                    GLASS_PAIR_M * per_m, cap_style="flat") for o in free])
    panes = pane_lines(_lines(glass_union.difference(taken)), GLASS_PAIR_M * per_m) \
        if glass else []
    enclosure = shapely.unary_union([poche, columns] + [gaps[i].region for i in bridged]
                                    + [o.region for o in cut]
                                    + [LineString(p).buffer(grid) for p in panes]
                                    + [o.region for o in free])
    # Each bridged gap a door or a window, with its heights
    filled = _filled(enclosure)
    for i in bridged:
        g = gaps[i]
        g.sliding = is_sliding(g, doors.get(i, []) + marks.get(i, []) +
                               [c for c in curves.get("glazing", [])
                                if g.region.buffer(grid).intersects(c.line)], grid)
        if g.sliding:
            g.kind = "door"
        elif i in glazed:
            g.kind = "window"
        elif i in doors or any(c.arc for c in marks.get(i, [])):
            g.kind = "door"
        else:
            g.kind = "window" if _exterior(g, filled, PROBE_M * per_m) else "door"
    for o in cut:
        o.kind = "window"
    openings = [gaps[i] for i in bridged] + cut + free
    top = settings.storey_height
    for o in openings:
        sill, head = (0.0, settings.door_head) if o.kind == "door" else \
            (settings.sill, settings.window_head)
        o.sill, o.head = min(sill, top) * per_m, min(head, top) * per_m
    return Bridged(poche, openings, [g.region for i, g in enumerate(gaps) if i not in bridged],
                   panes, enclosure, away)


@dataclass
class Storey:
    """One storey built from its plan, in plan units, its floor at z = 0.

    faces   : walls, openings, glass, columns, caps, pools (no floor or ceiling)
    floor   : the floor's region (less the pools); ceiling : the ceiling's region
    stairs  : the stair regions; treads : for each, its treads (Polygons) or []
    """

    units: UnitsChoice
    faces: list[tuple[str, np.ndarray]]
    floor: shapely.Geometry
    ceiling: shapely.Geometry
    stairs: list[Polygon]
    treads: list[list[Polygon]]
    report: dict
    grid: float


def build_storey(doc, name: str, settings: Settings, rules: planmap.PlanMap,
                 units_override: str | None, msgs: cli.Messages,
                 level: int | None = None) -> Storey:
    """The storey one plan draws (module doc), its floor at z = 0; with `level`,
    the storey its layers tagged so draw."""
    plan = read_plan(doc, rules, msgs, settings.arc_angle, level)
    if level is not None:
        name = f"{name} (storey {level}'s layers)"
    if not plan.curves.get("wall"):
        seen = ", ".join(f"{layer} ({n})" for layer, n in sorted(plan.layers_seen.items())) \
            or "none"
        raise cli.StageError(
            f"{name}: no wall lines: no layer with lines matched a wall rule (layers with "
            f"lines: {seen}); map yours in a --rules file, one line a layer, e.g. "
            '{"layer":"MYWALLS","role":"wall"} (schemas/planmap.md)')
    units = choose_units(plan, dxfscene.units_of(doc), units_override)
    per_m = 1.0 / jsonl.UNITS_M.get(units.units, 1.0)
    tol = settings.heal_tolerance * per_m
    grid = tol / 4.0
    top = settings.storey_height * per_m
    curves = plan.curves

    # The walls' poché, healed; columns; openings and glass
    walls = build_walls(curves["wall"], tol, settings.max_wall_thickness * per_m,
                        settings.wall_thickness * per_m)
    columns = _clean(regions(curves.get("column", []), grid).difference(walls.poche), grid)
    b = bridge(curves, walls.poche, columns, settings, per_m, grid)

    # Rooms, floor, pools and ceiling
    min_area = settings.min_room_area * per_m * per_m
    rooms = [r for poly in _polygons(b.enclosure) for hole in poly.interiors
             for r in _polygons(Polygon(hole).difference(b.enclosure)) if r.area >= min_area]
    bounds = shapely.unary_union([b.poche.boundary, *(LineString(p) for p in b.panes)])
    drawn = regions(curves.get("floor", []), grid, bounds)
    floor = _clean(shapely.unary_union([drawn, _filled(b.enclosure)]), grid)
    solid = shapely.unary_union([b.poche, columns])
    pools_drawn = regions(curves.get("pool", []), grid)
    voids = [] if drawn.is_empty else [
        r for poly in _polygons(floor) for hole in poly.interiors
        for r in _polygons(Polygon(hole).difference(floor)) if r.area >= min_area]
    water = _clean(shapely.unary_union([pools_drawn, *voids]).difference(solid), grid)
    floor = _clean(floor.difference(water), grid)
    ceiling = regions(curves.get("ceiling", []), grid)
    ceiling_from = "ceiling layers" if not ceiling.is_empty else "the floor"
    if ceiling.is_empty:
        ceiling = floor
    stairs, treads = stair_regions(curves.get("stair", []), grid)

    # The faces: walls, openings, glass, columns, tops and pools
    walled = [o for o in b.openings if not o.free]
    body = _clean(shapely.unary_union([b.poche] + [o.region for o in walled]), grid)
    faces: list[tuple[str, np.ndarray]] = list(_wall_faces(body, walled, top, grid))
    for o in walled:
        faces += list(_opening_faces(o, b.poche, top, grid))
    faces += [("A-GLAZ", _vertical(o.mid[0], o.mid[1], o.head, top)) for o in b.openings
              if o.free and o.transom and o.head < top]
    for o in b.openings:
        if o.free and o.lintel and o.head < top:
            lintel = LineString(o.mid).buffer(settings.wall_thickness * per_m / 2.0,
                                              cap_style="flat", join_style="mitre")
            faces += [("A-WALL-HEAD", _vertical(p, q, o.head, top)) for p, q in _ring_edges(lintel)]
            faces += [("A-WALL-HEAD", f) for f in _horizontal(lintel, o.head, up=False)]
    faces += [("A-GLAZ", _vertical(p, q, 0.0, top)) for p, q in b.panes]
    faces += [("A-COLS", _vertical(p, q, 0.0, top)) for p, q in _ring_edges(columns)]
    faces += [("A-WALL", f) for f in _horizontal(body.difference(ceiling), top, up=True)]
    faces += [("A-COLS", f) for f in _horizontal(columns.difference(ceiling), top, up=True)]
    depth = settings.pool_depth * per_m
    if depth > 0.0:
        faces += [("A-FLOR-POOL", f) for f in _horizontal(water, -depth, up=True)]
        faces += [("A-FLOR-POOL", _vertical(q, p, -depth, 0.0)) for p, q in _ring_edges(water)]

    # What it took: the wall lines on a wall's face (or a single line's wall), and the rest
    used_region = shapely.unary_union([b.poche.boundary.buffer(2.0 * tol),
                                       walls.single.buffer(2.0 * tol)] +
                                      [o.region.buffer(2.0 * tol) for o in walled])
    total, used = _lengths_by_layer(curves["wall"], used_region)
    kinds = Counter(o.kind for o in b.openings)
    cut = sum(1 for o in b.openings if o.cut)
    report = {
        "roles": plan.roles, "ignored": plan.ignored, "unmatched": dict(plan.unmatched),
        "wall_length": total, "wall_length_used": used, "healing": walls.counts,
        "doors": kinds["door"], "windows": kinds["window"] - cut, "windows_cut": cut,
        "doors_free": sum(1 for o in b.openings if o.free),
        "doors_sliding": sum(1 for o in b.openings if o.sliding),
        "open_gaps": len(b.open_gaps), "openings": b.openings, "open_gap_regions": b.open_gaps,
        "panes": len(b.panes),
        "pane_length": sum(float(np.hypot(*(q - p))) for p, q in b.panes),
        "columns": len(_polygons(columns)),
        "rooms": sorted(rooms, key=lambda r: -r.area),
        "pools": sorted(_polygons(water), key=lambda r: -r.area),
        "pools_drawn": len(_polygons(pools_drawn)),
        "floor_from": ("floor layers and " if not drawn.is_empty else "") +
                      "the outline of the walls",
        "ceiling_from": ceiling_from, "floor_area": floor.area, "ceiling_area": ceiling.area,
        "markers_away": _by_layer(b.away),
    }
    return Storey(units, faces, floor, ceiling, stairs, treads, report, grid)


def stair_regions(curves: list[Curve], grid: float) -> tuple[list[Polygon], list[list[Polygon]]]:
    """The stairs a plan draws: each region the stair lines outline or
    enclose, and its treads: the pieces its lines cut it into, when there
    are at least three of them, in a row, of about one size."""
    whole = regions(curves, grid)
    stairs = sorted(_polygons(whole), key=lambda p: (p.bounds[0], p.bounds[1]))
    lines = [c.points for c in curves if not c.closed] + \
        [c.points for c in curves if c.closed]
    faces = list(polygonize(_node(lines, grid))) if lines else []
    treads = []
    for st in stairs:
        inside = [f for f in faces if f.area < 0.5 * st.area and
                  st.buffer(2.0 * grid).covers(f)]
        areas = np.array([f.area for f in inside])
        if len(inside) < 3 or areas.max() > 2.0 * np.median(areas):
            treads.append([])
            continue
        c = np.array([f.centroid.coords[0] for f in inside])
        axis = np.linalg.svd(c - c.mean(0))[2][0]
        if axis[0] < -1e-9 or (abs(axis[0]) <= 1e-9 and axis[1] < 0.0):
            axis = -axis
        order = np.argsort((c - c.mean(0)) @ axis, kind="stable")
        treads.append([inside[i] for i in order])
    return stairs, treads


def _stair_faces(treads: list[Polygon], z0: float, rise: float, up_to: float, grid: float):
    """(layer, face) of a flight of steps: tread i (from the bottom) at
    z0 + (i + 1) rise, its riser from the tread below, its sides down to z0,
    and the last riser up to `up_to` (where the slab's edge takes over)."""
    n = len(treads)
    for i, t in enumerate(treads):
        h = z0 + (i + 1) * rise
        yield from (("A-FLOR-STRS", f) for f in _horizontal(t, h, up=True))
        for p, q in _ring_edges(t):
            mid = Point(0.5 * (p + q))
            if i > 0 and treads[i - 1].distance(mid) <= 2.0 * grid:
                yield "A-FLOR-STRS", _vertical(p, q, h - rise, h)          # riser
            elif i + 1 < n and treads[i + 1].distance(mid) <= 2.0 * grid:
                continue                                                  # under the next
            elif i + 1 == n and _faces_last(t, treads, p, q, grid):
                yield "A-FLOR-STRS", _vertical(p, q, z0, h)
                if up_to > h:
                    yield "A-FLOR-STRS", _vertical(q, p, h, up_to)       # the last riser
            else:
                yield "A-FLOR-STRS", _vertical(p, q, z0, h)


def _faces_last(t: Polygon, treads: list[Polygon], p, q, grid: float) -> bool:
    """Whether edge p -> q of the top tread is its back (the far side from the one below)."""
    if len(treads) < 2:
        return False
    below = np.asarray(treads[-2].centroid.coords[0])
    mine = np.asarray(t.centroid.coords[0])
    run = mine - below
    mid = 0.5 * (np.asarray(p) + np.asarray(q))
    edge = np.asarray(q) - np.asarray(p)
    n = np.array([edge[1], -edge[0]])
    return bool(n @ run > 0.9 * np.hypot(*n) * np.hypot(*run) and (mid - mine) @ run > 0.0)


def plan_to_model(doc, name: str, settings: Settings, rules: planmap.PlanMap,
                  units_override: str | None, msgs: cli.Messages, repeat: int = 1) -> Model:
    """The storey a plan draws as faces (module doc); `repeat` stacks it that many times."""
    return storeys_to_model([(doc, name)], settings, rules, units_override, msgs, repeat)


def storeys_to_model(plans: list, settings: Settings, rules: planmap.PlanMap,
                     units_override: str | None, msgs: cli.Messages, repeat: int = 1) -> Model:
    """The storeys that plans draw, (doc, name) each from the bottom up, stacked
    (module doc: Storeys); one plan with `repeat` N is N storeys alike."""
    built, names = [], []
    for doc, name in plans:
        for level in plan_levels(doc) or [None]:
            built.append(build_storey(doc, name, settings, rules, units_override, msgs, level))
            names.append(name)
    units = built[0].units
    for name, st in zip(names[1:], built[1:]):
        if st.units.units != units.units:
            raise cli.StageError(
                f"{name}: this storey's plan is in {st.units.units} but the first one's in "
                f"{units.units}; give --units NAME")
    if repeat > 1 and len(built) > 1:
        raise cli.StageError(f"{names[0]}: its layers are tagged by storey already; --storeys "
                             "stacks a plan of one storey", cli.EXIT_USAGE)
    storeys = [st for st in built for _ in range(repeat)] if len(built) == 1 else built
    per_m = 1.0 / jsonl.UNITS_M.get(units.units, 1.0)
    height = settings.storey_height * per_m
    pitch = height + settings.slab_thickness * per_m
    faces: list[tuple[str, np.ndarray]] = []
    flights = 0
    stair_report = []
    for k, st in enumerate(storeys):
        z = k * pitch
        faces += [(layer, f + (0.0, 0.0, z)) for layer, f in st.faces]
        grid = st.grid
        below = storeys[k - 1] if k > 0 else None
        above = storeys[k + 1] if k + 1 < len(storeys) else None
        # The floor: the ground's, or the slab over the storey below, less the stairs' openings
        holes = shapely.unary_union(below.stairs) if below is not None else Polygon()
        if below is None:
            faces += [("A-FLOR", f) for f in _horizontal(st.floor, 0.0, up=True)]
        else:
            slab = _clean(shapely.unary_union([below.ceiling, st.floor]).difference(holes), grid)
            faces += [("A-CLNG", f) for f in _horizontal(slab, z - pitch + height, up=False)]
            faces += [("A-FLOR", f) for f in _horizontal(slab, z, up=True)]
            if pitch > height:
                faces += [("A-FLOR-EDGE", _vertical(p, q, z - pitch + height, z))
                          for p, q in _ring_edges(slab)]
        if above is None:
            faces += [("A-CLNG", f) for f in _horizontal(st.ceiling, z + height, up=False)]
        # Steps up to the storey above, where the stair's treads are drawn
        for region, treads in zip(st.stairs, st.treads):
            if above is None:
                continue
            if treads:
                rise = pitch / (len(treads) + 1)
                faces += list(_stair_faces(treads, z, rise, z + height, grid))
                flights += 1
            stair_report.append((k, len(treads), region.area))
    report = dict(built[0].report)
    report["faces"] = Counter(layer for layer, _ in faces)
    report["storeys"] = [st.report for st in storeys]
    report["storey_count"] = len(storeys)
    report["stairs"] = stair_report
    report["flights"] = flights
    report["pitch"] = pitch
    return Model(units, faces, report)


def _by_layer(curves: list[Curve]) -> dict[str, Counter]:
    out: dict[str, Counter] = defaultdict(Counter)
    for c in curves:
        out[c.layer][c.kind] += 1
    return dict(out)


# ---------------------------------------------------------------- output

def model_dxf(model: Model) -> bytes:
    """The model as a 3D DXF: vertical quads as 3DFACEs, horizontal regions
    as MESH faces, on the layers named for what they are, with $INSUNITS."""
    doc = drawing.new_drawing("R2013")
    units = model.units.units
    doc.header["$INSUNITS"] = INSUNITS_CODES.get(units, 0)
    doc.header["$MEASUREMENT"] = 0 if units in IMPERIAL else 1
    for layer, aci in LAYERS.items():
        doc.layers.add(layer, color=aci)
    msp = doc.modelspace()
    for layer, face in model.faces:
        points = [tuple(float(x) for x in v) for v in face]
        if len(points) <= 4 and _is_vertical(face):
            msp.add_3dface(points, dxfattribs={"layer": layer})
        else:
            mesh = msp.add_mesh(dxfattribs={"layer": layer})
            with mesh.edit_data() as data:
                data.vertices = points
                data.faces = [tuple(range(len(points)))]
    return drawing.drawing_bytes(doc)


def _is_vertical(face: np.ndarray) -> bool:
    return bool(np.ptp(face[:, 2]) > 0.0)


def describe(model: Model, settings: Settings) -> list[str]:
    """plan2dxf's summary lines: units, layers, healing, openings, rooms, what was left out;
    for each storey drawn by a plan of its own."""
    lines = []
    if model.units.note:
        lines.append(f"units: {model.units.note}")
    reports = model.report.get("storeys", [model.report])
    distinct = list({id(r): r for r in reports}.values())
    for k, r in enumerate(distinct):
        said = _describe_storey(r, model, settings)
        lines += [f"storey {k + 1}: {line}" for line in said] if len(distinct) > 1 else said
    mpu = jsonl.UNITS_M.get(model.units.units, 1.0)
    n = model.report.get("storey_count", 1)
    if n > 1:
        lines.append(f"storeys: {n}" + (" alike" if len(distinct) == 1 else "") +
                     f", one every {model.report['pitch'] * mpu:.3g} m (storey height "
                     f"{settings.storey_height:g} m and a slab {settings.slab_thickness:g} m)")
    for k, treads, area in model.report.get("stairs", []):
        lines.append(f"stair on storey {k + 1}: opening of {area * mpu * mpu:.1f} m^2 in the "
                     "slab above" + (f", {treads} treads as steps up to it" if treads else
                                     " (no treads drawn: no steps)"))
    lines.append("faces: " + ", ".join(f"{layer} {n}" for layer, n in
                                       sorted(model.report["faces"].items())))
    return lines


def _describe_storey(r: dict, model: Model, settings: Settings) -> list[str]:
    mpu = jsonl.UNITS_M.get(model.units.units, 1.0)
    lines = []
    by_role: dict[str, list[str]] = defaultdict(list)
    for layer, (label, role) in sorted(r["roles"].items()):
        by_role[role].append(layer)
    lines.append("layers: " + "; ".join(f"{role} {', '.join(by_role[role])}"
                                         for role in planmap.ROLES if by_role.get(role)))
    total = sum(r["wall_length"].values())
    used = sum(r["wall_length_used"].values())
    lines.append(f"wall lines: {used * mpu:.1f} m of {total * mpu:.1f} m "
                 f"({100.0 * used / total:.1f}%) became walls")
    for layer in sorted(r["wall_length"]):
        left = r["wall_length"][layer] - r["wall_length_used"].get(layer, 0.0)
        if left * mpu > 0.01:
            lines.append(f"wall lines left out: {layer}: {left * mpu:.2f} m (inside a wall "
                         "or an overshoot)")
    for what, n in sorted(r["healing"].items()):
        lines.append(f"healed: {what}: {n}")
    lines.append(f"openings: {r['doors']} doors ({r['doors_free']} drawn where no wall is, in "
                 f"glass or between glass and a wall; {r['doors_sliding']} sliding), "
                 f"{r['windows'] + r['windows_cut']} windows "
                 f"({r['windows_cut']} cut into a continuous wall), {r['open_gaps']} gaps "
                 "with nothing to bridge them left open")
    if r["panes"]:
        lines.append(f"free-standing glass: {r['panes']} panes, {r['pane_length'] * mpu:.1f} m, "
                     "floor to ceiling")
    if r["columns"]:
        lines.append(f"columns: {r['columns']}")
    areas = [room.area for room in r["rooms"]]
    lines.append(f"rooms: {len(areas)} enclosed regions of at least "
                 f"{settings.min_room_area:g} m^2" +
                 (f" ({', '.join(f'{a * mpu * mpu:.1f}' for a in areas[:12])}"
                  f"{', ...' if len(areas) > 12 else ''} m^2)" if areas else ""))
    if r["pools"]:
        pools = [p.area * mpu * mpu for p in r["pools"]]
        lines.append(f"pools: {len(pools)} ({', '.join(f'{a:.1f}' for a in pools)} m^2; "
                     f"{r['pools_drawn']} drawn on pool layers, the others unpaved regions the "
                     "floor layers surround), " +
                     (f"their floor {settings.pool_depth:g} m down" if settings.pool_depth > 0
                      else "no floor"))
    lines.append(f"floor from {r['floor_from']} ({r['floor_area'] * mpu * mpu:.1f} m^2), "
                 f"ceiling at {settings.storey_height:g} m from {r['ceiling_from']} "
                 f"({r['ceiling_area'] * mpu * mpu:.1f} m^2)")
    for layer, kinds in sorted(r["markers_away"].items()):
        lines.append(f"left out: {layer}: {_counted(kinds)} (door or opening symbols at no "
                     "gap in a wall)")
    for layer, (label, kinds) in sorted(r["ignored"].items()):
        lines.append(f"ignored: {layer}: {_counted(kinds)} ({label})")
    for layer, kinds in sorted(r["unmatched"].items()):
        lines.append(f"ignored: {layer}: {_counted(kinds)} (no rule matches the layer)")
    return lines


def _counted(kinds: Counter) -> str:
    return ", ".join(f"{n} {kind}" for kind, n in sorted(kinds.items()))


__all__ = ["Settings", "default_rules", "read_plan", "choose_units", "build_walls",
           "plan_to_model", "storeys_to_model", "build_storey", "model_dxf", "describe",
           "Model", "Storey", "LAYERS"]
