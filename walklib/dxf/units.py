"""The units of a drawing, from its $INSUNITS or, without one, from its geometry.

A DXF file that sets no $INSUNITS (or sets it to 0, unitless) still shows
its scale: rooms are some 2.2 to 5 m high, doors about 2 m by 0.9 m, a
building under 300 m tall, and nothing drawn is smaller than a millimetre.
Each candidate unit (mm, cm, m, in, ft) is scored by how much of the model
is of storey height once its numbers are read in that unit:

- air: at points of a grid over the plan, the vertical gaps between one
  horizontal face and the next one above it (floor to ceiling, ceiling to
  the floor above, floor to a table top), each gap weighted by its length,
  so the air of the rooms counts, not the thin gaps of slabs and shelves;
  the fraction of that air in gaps of storey height;
- walls: the fraction of the area of vertical faces whose vertical extent
  is of storey height.

The score is the mean of the two. A unit in which the model would be over
300 m tall or have features under 1 mm scores 0. The units' ratios (2.54
between cm and in, 3.28 between ft and m, 10 and more between the others)
all exceed the width of the storey band (5 / 2.2 = 2.27), so one gap or
wall is of storey height in at most one unit: the scores split the model
between the units, and the one with the largest share wins when it has at
least PLAUSIBLE of it and MARGIN times the runner-up's. Otherwise nothing
is assumed and the model stays unitless. Doors (vertical quads about 2 m
by 0.9 m) are named in the evidence, not scored: furniture panels match
them too often in the wrong unit.

The same score checks a header that is set: when another unit is clearly
right (the guess picks it, with MARGIN over the header's unit), the stage
warns and keeps the header's unit (a header is the drawing's own word;
--units overrides it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formats.jsonl import UNITS_M
from walklib import cli
from walklib.geom.polygon import newell_normals

CANDIDATES = ("mm", "cm", "m", "in", "ft")
NAMES = {"mm": "millimetres", "cm": "centimetres", "m": "metres", "in": "inches",
         "ft": "feet"}
STOREY = (2.2, 5.0)             # metres: floor to ceiling
DOOR_HEIGHT = (1.9, 2.4)        # metres
DOOR_WIDTH = (0.6, 1.2)         # metres
MAX_HEIGHT = 300.0              # metres: no building is taller
MIN_FEATURE = 0.001             # metres: the first percentile of edge lengths
PLAUSIBLE = 0.05                # the least score a unit needs
MARGIN = 1.5                    # how many times the runner-up's score it needs
GRID = 128                      # air samples along the plan's longer side
MOST_HORIZONTAL = 4096          # the largest horizontal faces that are rastered
MOST_MEASURED = 200_000         # faces measured for walls, doors and edges (evenly spaced)
POINTS_AT_ONCE = 1 << 20        # grid points tested against rings in one batch


@dataclass
class Measures:
    """What the score reads of a model, in model units.

    size    : (3,) extent of the model
    feature : the first percentile of edge lengths
    gaps    : vertical gaps between horizontal faces, one per grid point and gap
    walls   : (n, 2) vertical extent and area of each vertical face
    doors   : (n, 2) height and width of each vertical quad
    """

    size: np.ndarray
    feature: float
    gaps: np.ndarray
    walls: np.ndarray
    doors: np.ndarray


def measure(polygons: list[np.ndarray], by_size: dict | None = None,
            normals: np.ndarray | None = None) -> Measures:
    """The measures of (k, 3) float planar polygons in world coordinates.

    Walls, doors and edges are read from at most MOST_MEASURED polygons,
    evenly spaced in the list, each vertex count at once in numpy.
    by_size : the same polygons already stacked, k -> (their places in the
    list, ascending; (m, k, 3) vertices), and normals their Newell normals
    ((n, 3), as geom.polygon.newell_normals gives them), where the caller
    has them: the same measures, without stacking them again.
    """
    if not polygons:
        empty = np.zeros((0, 2))
        return Measures(np.zeros(3), 0.0, np.zeros(0), empty, empty)
    step = max(1, -(-len(polygons) // MOST_MEASURED))
    lows, highs, edges, walls, doors = [], [], [], [], []
    for k, v in _sampled(polygons, step, by_size):            # v: (n, k, 3)
        lows.append(v.min(axis=(0, 1)))
        highs.append(v.max(axis=(0, 1)))
        edges.append(np.linalg.norm(np.roll(v, -1, axis=1) - v, axis=2).ravel())
        normal = newell_normals(v)                              # twice the vector area
        twice_area = np.linalg.norm(normal, axis=1)
        upright = (np.abs(normal[:, 2]) < 0.02 * twice_area) & (twice_area > 0.0)
        extent = np.ptp(v[upright, :, 2], axis=1)
        area = twice_area[upright] / 2.0
        walls.append(np.column_stack([extent, area]))
        if k == 4:
            tall = extent > 0.0
            doors.append(np.column_stack([extent[tall], area[tall] / extent[tall]]))
    size = np.max(highs, axis=0) - np.min(lows, axis=0)
    lengths = np.concatenate(edges)
    lengths = lengths[lengths > 0.0]
    feature = float(np.percentile(lengths, 1)) if len(lengths) else 0.0
    return Measures(size, feature, _air_gaps(polygons, size, normals), np.concatenate(walls),
                    np.concatenate(doors) if doors else np.zeros((0, 2)))


def _sampled(polygons: list[np.ndarray], step: int, by_size: dict | None):
    """(k, (n, k, 3)) for every step-th polygon, by vertex count in the order
    of each count's first sampled polygon, polygons in list order."""
    if by_size is None:
        sample = polygons[::step]
        index: dict[int, list[int]] = {}
        for i, v in enumerate(sample):
            index.setdefault(len(v), []).append(i)
        return [(k, np.stack([sample[i] for i in rows])) for k, rows in index.items()]
    blocks = []
    for k, (places, v) in by_size.items():
        chosen = places % step == 0
        if chosen.any():
            blocks.append((int(places[chosen][0]), k, v[chosen]))
    return [(k, v) for _, k, v in sorted(blocks, key=lambda b: b[0])]


def _air_gaps(polygons: list[np.ndarray], size: np.ndarray,
              normals: np.ndarray | None = None) -> np.ndarray:
    """Gaps between horizontal faces stacked over the points of a plan grid."""
    if normals is None:
        normals = newell_normals(polygons)
    length = np.linalg.norm(normals, axis=1)
    flat = np.flatnonzero((np.abs(normals[:, 2]) > 0.98 * length) & (length > 0.0))
    if len(flat) < 2:
        return np.zeros(0)
    flat = flat[np.argsort(-length[flat], kind="stable")][:MOST_HORIZONTAL]
    rings = [polygons[i][:, :2] for i in flat]
    levels = np.array([polygons[i][:, 2].mean() for i in flat])
    low = np.min([r.min(axis=0) for r in rings], axis=0)
    high = np.max([r.max(axis=0) for r in rings], axis=0)
    spacing = float((high - low).max()) / GRID
    if not spacing > 0.0:
        return np.zeros(0)
    cells, heights = [], []
    by_size: dict[int, list[int]] = {}
    for i, ring in enumerate(rings):
        by_size.setdefault(len(ring), []).append(i)
    for index in by_size.values():
        ring = np.stack([rings[i] for i in index])                    # (n, k, 2)
        first = np.ceil((ring.min(axis=1) - low) / spacing - 0.5).astype(np.int64)
        last = np.floor((ring.max(axis=1) - low) / spacing - 0.5).astype(np.int64)
        sound = ~(last < first).any(axis=1)
        ring, first, last, z = ring[sound], first[sound], last[sound], levels[index][sound]
        width = last[:, 0] - first[:, 0] + 1
        points = width * (last[:, 1] - first[:, 1] + 1)
        # The grid points of at most POINTS_AT_ONCE of the rings' points at a time
        end = np.cumsum(points)
        lo = 0
        while lo < len(ring):
            hi = max(lo + 1, int(np.searchsorted(end, end[lo] - points[lo] + POINTS_AT_ONCE,
                                                 side="right")))
            cell, inside = _grid_inside(ring[lo:hi], first[lo:hi], width[lo:hi],
                                        points[lo:hi], low, spacing)
            owner = np.repeat(np.arange(lo, hi), points[lo:hi])
            cells.append(cell[inside])
            heights.append(z[owner[inside]])
            lo = hi
    if not cells:
        return np.zeros(0)
    cell, z = np.concatenate(cells), np.concatenate(heights)
    order = np.lexsort((z, cell))
    cell, z = cell[order], z[order]
    gaps = (z[1:] - z[:-1])[cell[1:] == cell[:-1]]
    return gaps[gaps > 1e-4 * max(float(size[2]), spacing)]


def _grid_inside(ring: np.ndarray, first: np.ndarray, width: np.ndarray, points: np.ndarray,
                 low: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The plan-grid cells over (n, k, 2) rings of one size, each ring's
    box of cells from `first` (its lower corner), `width` cells wide and
    `points` cells in all, row by row: (cell numbers, inside its ring)."""
    owner = np.repeat(np.arange(len(ring)), points)
    step = np.arange(len(owner)) - np.repeat(np.cumsum(points) - points, points)
    gx = first[owner, 0] + step % width[owner]
    gy = first[owner, 1] + step // width[owner]
    x, y = low[0] + (gx + 0.5) * spacing, low[1] + (gy + 0.5) * spacing
    inside = np.zeros(len(owner), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(ring.shape[1]):
            x0, y0 = ring[owner, j, 0], ring[owner, j, 1]
            nxt = (j + 1) % ring.shape[1]
            x1, y1 = ring[owner, nxt, 0], ring[owner, nxt, 1]
            crosses = ((y0 > y) != (y1 > y)) & (y0 != y1)
            inside ^= crosses & (x < x0 + (x1 - x0) * (y - y0) / (y1 - y0))
    return gx * (GRID + 2) + gy, inside


def _within(values: np.ndarray, band: tuple[float, float], metres: float) -> np.ndarray:
    return (values * metres >= band[0]) & (values * metres <= band[1])


def score(m: Measures, metres: float) -> float:
    """How much of the model is of storey height with `metres` to its unit (0 to 1)."""
    if m.size[2] * metres > MAX_HEIGHT or m.feature * metres < MIN_FEATURE:
        return 0.0
    air = m.gaps[_within(m.gaps, STOREY, metres)].sum() / m.gaps.sum() if m.gaps.sum() else 0.0
    wall_area = m.walls[:, 1].sum()
    walls = (m.walls[_within(m.walls[:, 0], STOREY, metres), 1].sum() / wall_area
             if wall_area else 0.0)
    return float(air + walls) / 2.0


def _number(x: float) -> str:
    return f"{float(f'{x:.4g}'):g}"


def _mode(values: np.ndarray, weights: np.ndarray) -> float:
    """The value (to 4 significant digits) that carries the most weight."""
    keys = np.array([float(f"{v:.4g}") for v in values])
    unique, index = np.unique(keys, return_inverse=True)
    return float(unique[np.argmax(np.bincount(index, weights))])


def evidence(m: Measures, unit: str) -> str:
    """What the geometry shows in `unit`, in model numbers: storey, door, size."""
    metres = UNITS_M[unit]
    out = []
    storey = m.gaps[_within(m.gaps, STOREY, metres)]
    if len(storey):
        out.append(f"storey height {_number(_mode(storey, storey))}")
    else:
        walls = m.walls[_within(m.walls[:, 0], STOREY, metres)]
        if len(walls):
            out.append(f"walls {_number(_mode(walls[:, 0], walls[:, 1]))} high")
    doors = m.doors[_within(m.doors[:, 0], DOOR_HEIGHT, metres)
                    & _within(m.doors[:, 1], DOOR_WIDTH, metres)]
    if len(doors):
        height = _mode(doors[:, 0], np.ones(len(doors)))
        width = _mode(doors[:, 1], (np.abs(doors[:, 0] - height) <= 1e-3 * height) * 1.0)
        out.append(f"door {_number(height)} x {_number(width)}")
    out.append(f"{_number(m.size[2])} high overall")
    return ", ".join(out)


@dataclass
class Guess:
    """The unit the geometry points to (None: none, or no clear one), and why."""

    unit: str | None
    scores: dict[str, float]
    why: str


def guess(m: Measures) -> Guess:
    """The candidate unit with the clear largest score, if any (see the module)."""
    scores = {u: score(m, UNITS_M[u]) for u in CANDIDATES}
    ranked = sorted(CANDIDATES, key=lambda u: -scores[u])
    best, second = ranked[0], ranked[1]
    size = " x ".join(_number(x) for x in m.size)
    if scores[best] < PLAUSIBLE:
        return Guess(None, scores, f"no storey-height rooms or walls in mm, cm, m, in or ft; "
                                   f"the model is {size}")
    if scores[best] < MARGIN * scores[second]:
        return Guess(None, scores, f"it could be {NAMES[best]} ({evidence(m, best)}) or "
                                   f"{NAMES[second]} ({evidence(m, second)})")
    return Guess(best, scores, evidence(m, best))


def resolve(header: str, polygons: list[np.ndarray], name: str, msgs: cli.Messages,
            by_size: dict | None = None, normals: np.ndarray | None = None
            ) -> tuple[str, str | None]:
    """The model's units and, when they were guessed, the evidence.

    header : the unit $INSUNITS names ("unitless" when it is missing or 0).
    Without a header the geometry decides (one warning line says what and
    how to override it); with one, the header is kept, and a warning line
    says so when the geometry clearly points to another unit (the guess
    would pick it, and over the header's unit by MARGIN). by_size and
    normals: the polygons already stacked, as `measure` takes them.
    """
    m = measure(polygons, by_size, normals)
    g = guess(m)
    if header == "unitless":
        if g.unit is None:
            msgs.warn(f"{name}: $INSUNITS is not set and the geometry does not tell the units "
                      f"({g.why}); the model is unitless; give its units with --units NAME "
                      "(e.g. --units m)")
            return header, None
        msgs.warn(f"{name}: $INSUNITS is not set; the geometry looks like {NAMES[g.unit]} "
                  f"({g.why}); assuming {g.unit}; give --units to override")
        return g.unit, g.why
    if (g.unit is not None and g.unit != header
            and MARGIN * score(m, UNITS_M[header]) <= g.scores[g.unit]):
        msgs.warn(f"{name}: $INSUNITS says {header} but the geometry looks like "
                  f"{NAMES[g.unit]} ({g.why}); keeping {header}; give --units to override")
    return header, None


__all__ = ["CANDIDATES", "Measures", "measure", "score", "evidence", "Guess", "guess",
           "resolve"]
