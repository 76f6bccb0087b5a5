"""Model-space subdivision by axis-aligned planes (Airey, Rohlf & Brooks 1990, Section 3).

The model's box is split recursively in two by axis-aligned planes. The
candidate planes of a node are the planes of the axis-aligned polygons it
holds, strictly inside its box; each is scored

    priority = w_occlusion * occlusion + w_balance * balance + w_split * split

with the three metrics in [0, 1] (schemas/partition.md defines them):

- occlusion: the fraction of the node's cross-section on the plane covered
  by the union of the opaque polygons lying in it (walklib/geom/planeunion.py);
- balance:   1 - |n_below - n_above| / (n_below + n_above), counting the
  polygons wholly on each side (polygons lying in the plane are in neither);
- split:     1 - n_cut / (n - n_on), the share of the polygons not lying in
  the plane that the plane does not cut.

The best plane splits the node when its priority exceeds the threshold; a
node is a leaf (a cell) when no plane does, or when a depth, cell size or
polygon count limit is reached. Of planes of equal priority (within TIE,
1e-9, which rounding of a turned model's coordinates stays far below) the
one holding the polygon that comes first in the model wins (then the lower
axis and offset): the same plane in whatever frame the model is turned
into, where axis and offset would change with the turn.

Polygons are reduced to their bounding boxes, snapped once to the candidate
planes: a coordinate within the tolerance of a plane is moved onto it, so
that walls drawn a rounding error off their plane, or a model 10^6 units
from the origin, classify exactly. A node holds the polygons whose box
reaches into its open interval on every split axis, plus those lying on the
splitting planes that bound it; a polygon cut by a plane goes to both
children.

Scoring is vectorised: balance and split come from the sorted box bounds by
binary search; the occlusion union, the one costly term, is computed only for
candidates whose upper bound (balance and split terms plus the occlusion
weight times the summed clipped area of their opaque polygons) can still beat
the best plane found so far.

The planes are those of a frame: the world's axes, or the model's own.
A building drawn turned on its site has walls in no world axis plane (only
its floors and ceilings would be candidates and its cells would be
storeys). `model_axes` finds the model's own axes (the three perpendicular
families of planes that carry the most polygon area), and `partition_model`
cuts in them when they are turned from the world's by more than the
coplanarity tolerance read as an angle (`frame_for`): the polygons are
turned into the frame (`in_frame`), subdivided there, and the partition
records the frame, so that its boxes and offsets stay in the frame's
coordinates and its consumers turn points in and out in one place
(formats/partition.py, `Partition.to_local`). The axes are found in 3D,
so a model tilted about x or y gets a tilted frame whose z is its own up.
The frame names them after the nearest of x, y, z: a model turned by more
than 45 degrees is cut as the model turned by the nearest quarter turn,
and, its ties broken by polygons rather than offsets, as the unturned
model is (`partition --help`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Iterator, Sequence

import numpy as np

from formats import jsonl, partition, poly
from walklib.geom import planeunion
from walklib.geom.polygon import newell_normals

# The defaults of the partition stage (its man page gives the measurements)
THRESHOLD = 0.55
# Priorities this close are a tie (rounding of a turned model's coordinates
# moves them by about 1e-16): the tie key decides
TIE = 1e-9
MIN_CELL_SIZE_M = 0.1   # metres; Limits.min_cell_size is in model units


@dataclass(frozen=True)
class Weights:
    """The weights of the three terms of a plane's priority."""

    occlusion: float = 0.5
    balance: float = 0.3
    split: float = 0.2

    def record(self) -> dict:
        return {"occlusion": self.occlusion, "balance": self.balance, "split": self.split}


@dataclass(frozen=True)
class Limits:
    """When a node is not split further.

    max_depth     : nodes at this depth are leaves
    min_cell_size : a plane is a candidate only if both children are at
                    least this thick along its axis (model units)
    max_polygons  : a node holding at most this many polygons is a leaf
    tolerance     : coplanarity tolerance as a fraction of the model's
                    bounding-box diagonal
    """

    max_depth: int = 32
    min_cell_size: float = 0.0
    max_polygons: int = 4
    tolerance: float = 1e-6

    def record(self) -> dict:
        return {"max_depth": self.max_depth, "min_cell_size": self.min_cell_size,
                "max_polygons": self.max_polygons, "tolerance": self.tolerance}


@dataclass(frozen=True)
class Plane:
    """A scored candidate plane `axis = offset` of one node."""

    axis: int
    offset: float
    occlusion: float
    balance: float
    split: float
    priority: float
    n_cut: int = 0

    def as_split(self) -> partition.Split:
        return partition.Split(self.axis, self.offset, self.priority,
                               self.occlusion, self.balance, self.split)


class Model:
    """The polygons prepared for subdivision: snapped boxes, planes, shapes.

    lo, hi   : (n, 3) float, each polygon's bounding box, snapped to the planes
    on_plane : (n, 3) int, index into offsets[axis] of the plane a polygon
               lies in along each axis, -1 where it does not lie in one
    offsets  : three sorted (m_axis,) float arrays, the distinct planes
    opaque   : (n,) bool, whether a polygon occludes
    area     : (n,) float, the polygon's area (0 where it lies in no plane)
    bounds   : (2, 3) float, the model's box (zeros for an empty model)
    tol      : the absolute coplanarity tolerance, model units
    """

    def __init__(self, polygons: Sequence[np.ndarray], opaque: Sequence[bool],
                 tolerance: float = 1e-6):
        n = len(polygons)
        self.opaque = np.asarray(opaque, dtype=bool).reshape(n)
        if n:
            lo = np.array([p.min(axis=0) for p in polygons], dtype=np.float64)
            hi = np.array([p.max(axis=0) for p in polygons], dtype=np.float64)
            self.bounds = np.array([lo.min(axis=0), hi.max(axis=0)])
        else:
            lo = hi = np.zeros((0, 3))
            self.bounds = np.zeros((2, 3))
        # Tolerance relative to the model's size, never below rounding at its offset
        diagonal = float(np.linalg.norm(self.bounds[1] - self.bounds[0]))
        magnitude = float(np.abs(self.bounds).max()) if n else 0.0
        self.tol = tolerance * diagonal + 64 * np.finfo(float).eps * magnitude
        self.origin = self.bounds[0]
        self.offsets: list[np.ndarray] = []
        self.on_plane = np.full((n, 3), -1, dtype=np.int64)
        for axis in range(3):
            planes = self._snap_axis(lo, hi, axis)
            self.offsets.append(planes)
        self.lo, self.hi = lo, hi
        # Shapes of the polygons lying in a plane, in the model's local frame
        self.area = np.zeros(n)
        self.shapes: dict[tuple[int, int], object] = {}
        for i, axis in zip(*np.nonzero(self.on_plane >= 0)):
            local = polygons[i] - self.origin
            shape = planeunion.flat_shape(local, int(axis))
            self.shapes[(int(i), int(axis))] = shape
            self.area[i] = max(self.area[i], shape.area)
        # Each plane's first polygon (its index in the model's order): what breaks a
        # tie between planes, the same in any frame the model is turned into
        self.first_on = []
        for axis in range(3):
            first = np.full(len(self.offsets[axis]), n, dtype=np.int64)
            on = np.flatnonzero(self.on_plane[:, axis] >= 0)
            np.minimum.at(first, self.on_plane[on, axis], on)
            self.first_on.append(first)

    def tie_key(self, axis: int, plane: int) -> tuple:
        """Of two planes of equal priority the one with the smaller key wins: the
        plane holding the polygon that comes first, then the axis and offset."""
        return (int(self.first_on[axis][plane]), axis, float(self.offsets[axis][plane]))

    def _snap_axis(self, lo: np.ndarray, hi: np.ndarray, axis: int) -> np.ndarray:
        """Cluster the flat polygons' coordinates into planes and snap to them.

        Updates lo, hi and on_plane in place; returns the plane offsets.
        """
        tol = self.tol
        flat = np.nonzero(hi[:, axis] - lo[:, axis] <= tol)[0]
        if len(flat) == 0:
            return np.zeros(0)
        # Group coordinates that lie within the tolerance of their neighbours
        coord = 0.5 * (lo[flat, axis] + hi[flat, axis])
        order = np.argsort(coord, kind="stable")
        sorted_coord = coord[order]
        starts = np.concatenate([[0], np.nonzero(np.diff(sorted_coord) > tol)[0] + 1])
        ends = np.concatenate([starts[1:], [len(sorted_coord)]])
        # Each plane sits at its group's median member, an input value
        planes = sorted_coord[(starts + ends - 1) // 2]
        # Snap every box bound within the tolerance of a plane onto it
        last = len(planes) - 1
        for bound in (lo, hi):
            x = bound[:, axis]
            j = np.searchsorted(planes, x)
            left, right = np.clip(j - 1, 0, last), np.clip(j, 0, last)
            nearest = np.where(np.abs(x - planes[left]) <= np.abs(x - planes[right]), left, right)
            near = np.abs(x - planes[nearest]) <= tol
            x[near] = planes[nearest[near]]
        group = np.repeat(np.arange(len(planes)), ends - starts)
        member = flat[order]
        lo[member, axis] = planes[group]
        hi[member, axis] = planes[group]
        # A polygon lies in a plane when its snapped box is flat there
        flat_now = lo[:, axis] == hi[:, axis]
        ids = np.searchsorted(planes, lo[:, axis])
        ids = np.clip(ids, 0, len(planes) - 1)
        on = flat_now & (planes[ids] == lo[:, axis])
        self.on_plane[on, axis] = ids[on]
        return planes

    def __len__(self) -> int:
        return len(self.lo)


def _balance_split(lo: np.ndarray, hi: np.ndarray, offsets: np.ndarray,
                   n_on: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Balance, split and cut counts of planes at `offsets` along one axis.

    lo, hi  : (n,) float, the node's polygons' snapped bounds on the axis
    offsets : (m,) float; n_on : (m,) int, polygons lying in each plane
    """
    n = len(lo)
    n_le = np.searchsorted(np.sort(hi), offsets, side="right")        # hi <= c
    n_ge = n - np.searchsorted(np.sort(lo), offsets, side="left")     # lo >= c
    n_below = n_le - n_on
    n_above = n_ge - n_on
    n_cut = n - n_le - n_ge + n_on
    sides = n_below + n_above
    balance = np.where(sides > 0, 1.0 - np.abs(n_below - n_above) / np.maximum(sides, 1), 0.0)
    rest = n - n_on
    split = np.where(rest > 0, 1.0 - n_cut / np.maximum(rest, 1), 1.0)
    return balance, split, n_cut


def candidates(model: Model, idx: np.ndarray, box: np.ndarray,
               min_cell_size: float = 0.0) -> list[tuple[int, np.ndarray]]:
    """The candidate planes of a node: (axis, plane ids) for each axis.

    idx : (n,) int, the node's polygons; box : (2, 3) float, its box
    A plane is a candidate when a polygon of the node lies in it and it is
    strictly inside the box (by more than the tolerance and by at least
    min_cell_size on both sides).
    """
    out = []
    margin = max(min_cell_size, 0.0)
    for axis in range(3):
        ids = model.on_plane[idx, axis]
        ids = np.unique(ids[ids >= 0])
        c = model.offsets[axis][ids] if len(ids) else np.zeros(0)
        below, above = c - box[0][axis], box[1][axis] - c
        keep = (below > model.tol) & (above > model.tol) & (below >= margin) & (above >= margin)
        out.append((axis, ids[keep]))
    return out


def _occlusion(model: Model, idx: np.ndarray, box: np.ndarray, axis: int,
               plane: int) -> float:
    """The covered fraction of the node's cross-section at one plane (exact union)."""
    local_box = box - model.origin
    rect = planeunion.rectangle(local_box, axis)
    mine = idx[(model.on_plane[idx, axis] == plane) & model.opaque[idx]]
    shapes = [model.shapes[(int(i), axis)] for i in mine]
    return planeunion.fraction_covered(planeunion.union_within(shapes, rect), rect)


def _occlusion_bounds(model: Model, idx: np.ndarray, box: np.ndarray, axis: int,
                      planes: np.ndarray) -> np.ndarray:
    """An upper bound on each plane's occlusion: summed clipped polygon areas.

    Each opaque polygon in the plane contributes the lesser of its area and
    the area of its box clipped to the cross-section; the sum over-counts
    overlaps, so it bounds the union's area from above.
    """
    u, v = planeunion.PLANE_AXES[axis]
    rect_area = (box[1][u] - box[0][u]) * (box[1][v] - box[0][v])
    if rect_area <= 0.0 or len(planes) == 0:
        return np.zeros(len(planes))
    mine = idx[(model.on_plane[idx, axis] >= 0) & model.opaque[idx]]
    du = np.clip(np.minimum(model.hi[mine, u], box[1][u]) -
                 np.maximum(model.lo[mine, u], box[0][u]), 0.0, None)
    dv = np.clip(np.minimum(model.hi[mine, v], box[1][v]) -
                 np.maximum(model.lo[mine, v], box[0][v]), 0.0, None)
    clipped = np.minimum(du * dv, model.area[mine])
    per_plane = np.bincount(model.on_plane[mine, axis], weights=clipped,
                            minlength=len(model.offsets[axis]))
    # A little slack so that rounding in the union never beats its bound
    return np.minimum(1.0, per_plane[planes] / rect_area * (1.0 + 1e-9) + 1e-12)


def score_planes(model: Model, idx: np.ndarray, box: np.ndarray,
                 weights: Weights = Weights(), min_cell_size: float = 0.0) -> list[Plane]:
    """Every candidate plane of a node with its exact metrics, in tie order.

    The plain path: all occlusion unions are computed. `best_plane` gives the
    same winner with pruning.
    """
    out = []
    for axis, planes, balance, split, n_cut, _ in _scored(model, idx, box, weights,
                                                          min_cell_size):
        for k, plane in enumerate(planes):
            occlusion = _occlusion(model, idx, box, axis, int(plane))
            base = weights.balance * balance[k] + weights.split * split[k]
            out.append(Plane(axis, float(model.offsets[axis][plane]), occlusion,
                             float(balance[k]), float(split[k]),
                             float(weights.occlusion * occlusion + base), int(n_cut[k])))
    return out


def _scored(model, idx, box, weights, min_cell_size):
    """Per axis: plane ids, balance, split, cut counts and base priorities."""
    for axis, planes in candidates(model, idx, box, min_cell_size):
        if len(planes) == 0:
            continue
        on = model.on_plane[idx, axis]
        n_on = np.bincount(on[on >= 0], minlength=len(model.offsets[axis]))[planes]
        offsets = model.offsets[axis][planes]
        balance, split, n_cut = _balance_split(model.lo[idx, axis], model.hi[idx, axis],
                                               offsets, n_on)
        base = weights.balance * balance + weights.split * split
        yield axis, planes, balance, split, n_cut, base


def best_plane(model: Model, idx: np.ndarray, box: np.ndarray, weights: Weights,
               threshold: float, min_cell_size: float = 0.0) -> Plane | None:
    """The winning plane of a node, or None when no plane's priority exceeds
    the threshold. Occlusion unions are computed best upper bound first and
    only while a candidate can still win."""
    rows = []
    for axis, planes, balance, split, n_cut, base in _scored(model, idx, box, weights,
                                                              min_cell_size):
        bound = _occlusion_bounds(model, idx, box, axis, planes)
        for k in range(len(planes)):
            rows.append((weights.occlusion * bound[k] + base[k], axis,
                         float(model.offsets[axis][planes[k]]), int(planes[k]),
                         float(balance[k]), float(split[k]), float(base[k]), int(n_cut[k])))
    # Best upper bound first; equal bounds in tie order (axis, then offset)
    rows.sort(key=lambda r: (-r[0], r[1], r[2]))
    top = None
    found = []
    for upper, axis, offset, plane, balance, split, base, n_cut in rows:
        floor = top - TIE if top is not None else threshold
        if upper < floor or (top is None and upper <= threshold):
            break
        occlusion = _occlusion(model, idx, box, axis, plane)
        priority = weights.occlusion * occlusion + base
        if priority <= threshold:
            continue
        top = priority if top is None else max(top, priority)
        found.append((priority, model.tie_key(axis, plane),
                      Plane(axis, offset, occlusion, balance, split, priority, n_cut)))
    if not found:
        return None
    # Of the planes within TIE of the best, the one the tie key puts first
    return min((f for f in found if f[0] >= top - TIE), key=lambda f: f[1])[2]


@dataclass
class Tree:
    """The result of a subdivision: the nodes in preorder and what stopped it.

    stops : leaves by the reason they were not split ("threshold", "depth",
            "polygons", "no plane")
    """

    bounds: np.ndarray
    nodes: list[partition.Node] = field(default_factory=list)
    stops: dict = field(default_factory=dict)
    polygons_cut: int = 0

    def leaves(self) -> list[partition.Node]:
        return [n for n in self.nodes if n.is_leaf]

    @property
    def depth(self) -> int:
        return max((n.depth for n in self.nodes), default=0)


class Subdivision:
    """One run of the recursive subdivision; `run()` yields per-mille ticks
    of the model's volume finished, so a caller can draw a progress bar."""

    def __init__(self, model: Model, weights: Weights = Weights(), threshold: float = THRESHOLD,
                 limits: Limits = Limits()):
        self.model, self.weights, self.threshold, self.limits = model, weights, threshold, limits
        self.tree = Tree(model.bounds.copy())
        extent = model.bounds[1] - model.bounds[0]
        self._solid = extent > 0.0
        self._volume = float(np.prod(extent[self._solid])) if np.any(self._solid) else 0.0
        self._done = 0.0
        self._ticks = 0
        self._cells = 0

    def run(self) -> Iterator[None]:
        idx = np.arange(len(self.model))
        yield from self._node(idx, self.model.bounds.copy(), 0)
        yield from self._tick_to(1000)

    def _tick_to(self, ticks: int) -> Iterator[None]:
        while self._ticks < ticks:
            self._ticks += 1
            yield None

    def _node(self, idx: np.ndarray, box: np.ndarray, depth: int):
        """Build the subtree of one node in preorder; return its node id."""
        nodes = self.tree.nodes
        node_id = len(nodes)
        nodes.append(None)  # type: ignore[arg-type]
        limits = self.limits
        plane = None
        if depth >= limits.max_depth:
            stop = "depth"
        elif len(idx) <= limits.max_polygons:
            stop = "polygons"
        else:
            plane = best_plane(self.model, idx, box, self.weights, self.threshold,
                               limits.min_cell_size)
            stop = "threshold"
        if plane is None:
            # A leaf: a cell, numbered in preorder
            cell = self._cells
            self._cells += 1
            nodes[node_id] = partition.Node(node_id, depth, box, cell=cell, polygons=len(idx))
            self.tree.stops[stop] = self.tree.stops.get(stop, 0) + 1
            if self._volume > 0.0:
                self._done += float(np.prod((box[1] - box[0])[self._solid])) / self._volume
            yield from self._tick_to(min(999, int(1000 * self._done)))
            return node_id
        # Cut the box at the plane; polygons cut by it go to both children
        axis, c = plane.axis, plane.offset
        lo, hi = self.model.lo[idx, axis], self.model.hi[idx, axis]
        on = (lo == c) & (hi == c)
        below_box, above_box = box.copy(), box.copy()
        below_box[1][axis] = c
        above_box[0][axis] = c
        self.tree.polygons_cut += plane.n_cut
        below = yield from self._node(idx[(lo < c) | on], below_box, depth + 1)
        above = yield from self._node(idx[(hi > c) | on], above_box, depth + 1)
        nodes[node_id] = partition.Node(node_id, depth, box, plane.as_split(), (below, above))
        return node_id


def subdivide(polygons: Sequence[np.ndarray], opaque: Sequence[bool] | None = None,
              weights: Weights = Weights(), threshold: float = THRESHOLD,
              limits: Limits = Limits(), progress=None) -> Tree:
    """Subdivide a model into cells.

    polygons : sequence of (n_i, 3) float vertex arrays
    opaque   : (len(polygons),) bool, which polygons occlude (default: all)
    progress : an optional wrapper of the run's tick iterator (Messages.progress)
    """
    if opaque is None:
        opaque = np.ones(len(polygons), dtype=bool)
    run = Subdivision(Model(polygons, opaque, limits.tolerance), weights, threshold, limits)
    ticks = run.run()
    for _ in (progress(ticks, total=1000, label="volume") if progress else ticks):
        pass
    return run.tree


# Normal directions within this angle (radians) of each other vote together
# for a family of planes; the family's direction is then refined on the
# normals ever nearer it, down to FAMILY_ANGLE
AXIS_ANGLE = 1e-3
FAMILY_ANGLE = 1e-7


def _family(n: np.ndarray, area: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """The direction, either sign, of the unit normals n near `guess` (unit
    (3,)): the leading eigenvector of their area-weighted scatter, found
    again on the normals within a tenth of the angle of each answer (where
    there are any), so that polygons near but not in the family (a curved
    surface's facets) lose their pull."""
    for spread in np.geomspace(2 * AXIS_ANGLE, FAMILY_ANGLE, 6):
        near = np.linalg.norm(np.cross(n, guess), axis=1) <= spread
        if near.any():
            scatter = (n[near] * area[near, None]).T @ n[near]
            guess = np.linalg.eigh(scatter)[1][:, -1]
    return guess


def model_axes(polygons: Sequence[np.ndarray], snap: float = AXIS_ANGLE
               ) -> tuple[np.ndarray, float]:
    """The model's own axes: ((3, 3) rotation whose rows are the axes in world
    coordinates, the angle in degrees by which they are turned from x, y, z).

    A building's walls, floors and ceilings lie in three perpendicular
    families of planes. The first axis is the normal direction (either
    sign) that carries the most polygon area, the second the direction at
    right angles to it that carries the most area modulo a quarter turn,
    the third their cross product; each is found by area-weighted votes in
    AXIS_ANGLE-wide bins and refined on the normals of its family. Of the
    24 frames that name these axes the one nearest x, y, z is returned, and
    a model within `snap` radians of the world's axes gets the identity
    exactly.
    """
    # Normals of the polygons about the model's middle: a model far from the
    # origin loses no digits to its offset
    middle = (0.5 * (np.min([p.min(axis=0) for p in polygons], axis=0) +
                     np.max([p.max(axis=0) for p in polygons], axis=0))
              if len(polygons) else np.zeros(3))
    normals = (newell_normals([np.asarray(p) - middle for p in polygons]) if len(polygons)
               else np.zeros((0, 3)))
    area = np.linalg.norm(normals, axis=1)
    keep = area > 0
    n, area = normals[keep] / area[keep, None], area[keep]
    if not len(n):
        return np.eye(3), 0.0
    # The first axis: the heaviest bin of directions, each turned to its
    # largest component's positive side so that both signs vote together
    signed = n * np.sign(n[np.arange(len(n)), np.argmax(np.abs(n), axis=1)])[:, None]
    bins, owner = np.unique(np.round(signed / AXIS_ANGLE), axis=0, return_inverse=True)
    heaviest = bins[int(np.argmax(np.bincount(owner.ravel(), weights=area)))]
    first = _family(n, area, heaviest / np.linalg.norm(heaviest))
    # The second: across the first, the heaviest angle modulo a quarter turn
    a = np.cross(first, np.eye(3)[int(np.argmin(np.abs(first)))])
    a /= np.linalg.norm(a)
    b = np.cross(first, a)
    across = np.abs(n @ first) <= np.sin(AXIS_ANGLE)
    second = a
    if across.any():
        quarter = np.mod(np.arctan2(n[across] @ b, n[across] @ a), np.pi / 2)
        count = int(round(np.pi / 2 / AXIS_ANGLE))
        k = np.minimum((quarter / (np.pi / 2) * count).astype(np.int64), count - 1)
        votes = np.bincount(k, weights=area[across], minlength=count)
        turn = (int(np.argmax(votes)) + 0.5) * np.pi / 2 / count
        guess = np.cos(turn) * a + np.sin(turn) * b
        # The family's four directions in the plane, folded onto one
        folded = np.mod(quarter - turn + np.pi / 4, np.pi / 2) - np.pi / 4 + turn
        plane = np.cos(folded)[:, None] * a + np.sin(folded)[:, None] * b
        second = _family(plane, area[across], guess)
        second -= (second @ first) * first
        second /= np.linalg.norm(second)
    found = np.array([first, second, np.cross(first, second)])
    # Named as nearly as may be after x, y, z, with their signs
    frame = np.empty((3, 3))
    free = [0, 1, 2]
    for axis in np.argsort(-np.abs(found).max(axis=0)):
        row = max(free, key=lambda r: abs(found[r, axis]))
        free.remove(row)
        frame[axis] = found[row] * np.sign(found[row, axis])
    if np.linalg.det(frame) < 0:
        frame[int(np.argmin(np.abs(np.diag(frame))))] *= -1
    angle = float(np.degrees(np.arccos(np.clip((np.trace(frame) - 1) / 2, -1.0, 1.0))))
    if angle <= np.degrees(snap):
        return np.eye(3), 0.0
    return frame, angle


def frame_for(polygons: Sequence[np.ndarray], tolerance: float
              ) -> tuple[np.ndarray | None, float]:
    """The frame a model is partitioned in, and its turn from x, y, z (degrees).

    The model's own axes when they are turned from the world's by more than
    `tolerance` radians (the coplanarity tolerance, a fraction of the
    model's diagonal: a wall turned by more leaves its world plane by more
    than the tolerance across the model), else None (the world's axes).
    The axes are found to FAMILY_ANGLE, well inside the default tolerance.
    """
    frame, angle = model_axes(polygons, snap=max(tolerance, FAMILY_ANGLE))
    return (None, 0.0) if angle == 0.0 else (frame, angle)


# Coordinates of a turned model this close (a fraction of its size) are one
# coordinate in its frame: a thousand times the rounding of a turn, far
# below the visibility stage's 4e-10
FRAME_SNAP = 1e-12


def in_frame(pf: poly.PolyFile, frame: np.ndarray | None) -> poly.PolyFile:
    """The model with its vertices and normals in a frame's coordinates
    (frame @ p; the model itself when frame is None).

    Turning leaves coordinates that were equal a rounding error apart (a
    wall's foot and the floor); along each axis, coordinates within
    FRAME_SNAP of the model's size (or 64 ulp of their magnitude) of their
    neighbours are made one, the middle member of their run, so that the
    frame's planes hold their polygons exactly again.
    """
    if frame is None or not pf.polygons:
        return pf
    r = np.asarray(frame, dtype=np.float64)
    sizes = [len(p.vertices) for p in pf.polygons]
    v = np.concatenate([np.asarray(p.vertices, dtype=np.float64) for p in pf.polygons]) @ r.T
    size = float(np.max(v.max(axis=0) - v.min(axis=0)))
    eps = max(FRAME_SNAP * size, 64 * np.finfo(float).eps * float(np.abs(v).max()))
    for axis in range(3):
        x = v[:, axis]
        order = np.argsort(x, kind="stable")
        sx = x[order]
        starts = np.concatenate([[0], np.flatnonzero(np.diff(sx) > eps) + 1])
        ends = np.concatenate([starts[1:], [len(sx)]])
        x[order] = np.repeat(sx[(starts + ends - 1) // 2], ends - starts)
    parts = np.split(v, np.cumsum(sizes)[:-1])
    turned = [dataclasses.replace(p, vertices=q, normal=np.asarray(p.normal) @ r.T)
              for p, q in zip(pf.polygons, parts)]
    return dataclasses.replace(pf, polygons=turned)


def default_limits(units: str) -> Limits:
    """The program's default limits for a model in these units (--min-cell-size in metres)."""
    return dataclasses.replace(Limits(), min_cell_size=MIN_CELL_SIZE_M /
                               jsonl.UNITS_M.get(units, 1.0))


def partition_model(pf: poly.PolyFile, opaque: np.ndarray,
                    weights: Weights = Weights(),
                    threshold: float = THRESHOLD,
                    limits: Limits = Limits(), provenance: list | None = None,
                    progress=None, frame: np.ndarray | None = None
                    ) -> tuple[partition.Partition, Tree]:
    """The model's partition and the subdivision's tree (for its statistics).

    opaque : (n,) bool per polygon of pf; progress : as for `subdivide`.
    frame  : (3, 3) rotation to cut in (rows the axes), None for the world's
    """
    local = in_frame(pf, frame)
    tree = subdivide([p.vertices for p in local.polygons], opaque, weights, threshold,
                     limits, progress)
    counts = {"polygons_cut": tree.polygons_cut}
    part = partition.Partition(pf.units, tree.bounds, weights.record(), threshold,
                               limits.record(), tree.nodes, provenance or [], counts,
                               None if frame is None else np.asarray(frame, dtype=np.float64))
    return part, tree
