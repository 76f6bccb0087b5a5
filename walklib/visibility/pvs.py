"""Potentially visible sets: what can be seen from anywhere inside a cell.

Everything seen from a cell is seen through its portals (walklib/visibility/portals.py),
so both methods start there:

- `sampled` is the paper's point sampling: rays from points on the portals
  into the rest of the model; the first polygon each ray meets is visible.
  Aggressive: a polygon no ray happens to meet is missed.
- `conservative` follows portal sequences (Teller & Sequin 1991): from each
  portal of the source cell, depth first through the cells beyond, each
  further portal clipped to the anti-penumbra of the source portal and the
  portal before it, and the source portal narrowed to the part that sees
  the clipped portal; in each cell reached, the opaque polygons that lie in
  one plane inside it, joined, occlude what lies wholly behind them as
  seen from all of the portal the sequence came in by (or from all of the
  source part it started from), and several such planes together occlude
  what lies in a box they enclose when every line enters the box through
  their cover (occluder fusion: a cubicle's panels). It may keep
  polygons that are hidden but never drops one that is visible: portals
  are replaced by their convex hulls, enclosures are boxes, and every
  test errs toward inclusion. Its result depends on the model alone, not
  on the frame it is drawn in.
- `hybrid` samples, then aims rays at each polygon the conservative set
  keeps and sampling did not meet.

A line of sight from inside the source cell to a polygon outside it leaves
through a portal, so the rays of `sampled` stab the same portal sequences
that `conservative` follows: a sampled PVS is a subset of the conservative
PVS of the same cell. Polygons that meet a cell are always in its PVS.
PVS results are indices into `Geometry.vertices`, ascending.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import shapely

from walklib.geom import planeunion
from walklib.geom.planeunion import PLANE_AXES
from walklib.geom.rays import RayScene
from walklib.visibility.portals import (TOLERANCE, Geometry, Opening, cell_polygons,
                                        openings)

# A ray within SLACK * tol of a portal passes through it (lines of sight, below)
SLACK = 100.0
# Rounding error, as a fraction of the model's size, that the conservative
# search allows four times over in every comparison: local coordinates carry
# about 1e-16 of it (1e-14 after a turn by any angle 1e6 from the origin),
# a long portal sequence's clipping about 1e-13, while no feature of a
# building is near 1e-10 of its size, so no rounding error decides a test
NOISE = 1e-10
# Sequences followed to one portal with one heading before their windows
# (and source parts) are merged into convex hulls
MAX_BRANCHES = 16
# Occluders inside a cell: the opaque polygons lying in one axis plane
# strictly inside it, joined, where they cover at least this share of the
# cell's cross-section there, and need at most MAX_GRID cells of a grid
OCCLUDER_COVER = 0.01
MAX_GRID = 1 << 16
# A polygon lies in an axis plane when it is within the model's tolerance of
# it along the axis and faces along it: its normal's component there exceeds
# this. The extent decides, not the normal: the normal of a sliver triangle
# (a panel's frame strip 0.02 ft wide and 8 ft long, one vertex 3e-6 ft off
# the plane) is turned by 1.6e-4 for an offset well within the tolerance
FLAT_NORMAL = 0.5
# Such a polygon may lie off the plane's offset by up to the tolerance, which
# is this many times the allowance of the search (4 NOISE): within it of an
# occluder plane along its axis a polygon lies in the plane, is part of its
# cover and is neither hidden by it nor enclosed by it
IN_PLANE = TOLERANCE / (4 * NOISE)
# Rays that meet a transparent polygon go on through at most this many
MAX_LAYERS = 16
# Farther than any ray in a model
T_FAR = 1e30


@dataclass
class Visibility:
    """A model prepared for visibility: cells, their polygons and portals.

    members : per cell, (m,) int indices of the polygons that meet it
    portals : per cell, its Openings
    leaks   : Openings that lead out of the model's bounding box
    """

    geo: Geometry
    members: list
    portals: list
    leaks: list
    _stacks: dict = field(default_factory=dict)
    _split: tuple | None = None
    _leaks_by_cell: dict | None = None
    _samplers: dict = field(default_factory=dict)
    _onward: list | None = None
    _occluders: dict = field(default_factory=dict)
    _enclosures: dict = field(default_factory=dict)
    fusion: bool = True                # occluder fusion (`_enclosures`); off: one plane at a time

    @classmethod
    def build(cls, geo: Geometry) -> "Visibility":
        portals, leaks = openings(geo)
        return cls(geo, cell_polygons(geo), portals, leaks)

    @property
    def eps(self) -> float:
        """Distance within which a ray passes through a portal (lines of sight)."""
        return SLACK * self.geo.tol

    @property
    def noise(self) -> float:
        """The rounding error every comparison of the conservative search allows."""
        return NOISE * self.geo.size

    def onward(self, c: int) -> list:
        """Cell c's portals in the order the conservative search follows them:
        by the cell beyond, which no turn or move of the model changes."""
        if self._onward is None:
            self._onward = [sorted(ops, key=lambda op: op.neighbor) for ops in self.portals]
        return self._onward[c]

    def occluders(self, c: int) -> tuple:
        """Cell c's occluders, as the arrays `_hidden_kernel` reads (`occluder_grids`)."""
        if c not in self._occluders:
            self._occluders[c] = occluder_grids(self.geo, self.geo.boxes[c], self.members[c])
        return self._occluders[c]

    def enclosures(self, c: int, noise: float) -> tuple:
        """Cell c's members' enclosures by its occluders (`_enclosures`); none
        without fusion."""
        if not self.fusion:
            m = len(self.members[c])
            return (np.full((m, 2, 3), np.inf), np.full((m, 2, 3), -1, dtype=np.int64))
        if c not in self._enclosures:
            _, verts, starts = self.stack(c)
            grids = self.occluders(c)
            self._enclosures[c] = _enclosures(verts, starts, grids[8], *grids[:8], noise)
        return self._enclosures[c]

    def leaks_by_cell(self) -> dict[int, list]:
        """cell -> its Openings to the outside."""
        if self._leaks_by_cell is None:
            self._leaks_by_cell = {}
            for op in self.leaks:
                self._leaks_by_cell.setdefault(op.cell, []).append(op)
        return self._leaks_by_cell

    def scenes(self) -> tuple[RayScene, RayScene | None]:
        """Ray scenes of the opaque and of the transparent polygons (None if none)."""
        if self._split is None:
            op = self.geo.opaque
            opaque = RayScene.from_polygons(
                (i, v) for i, v in enumerate(self.geo.vertices) if op[i])
            clear = RayScene.from_polygons(
                (i, v) for i, v in enumerate(self.geo.vertices) if not op[i]) \
                if not op.all() else None
            self._split = (opaque, clear)
        return self._split

    def stack(self, c: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(members (m,), vertices (n, 3), start offset of each member (m,)) of cell c."""
        if c not in self._stacks:
            idx = self.members[c]
            if len(idx):
                verts = np.concatenate([self.geo.vertices[i] for i in idx])
                starts = np.cumsum([0] + [len(self.geo.vertices[i]) for i in idx[:-1]])
            else:
                verts, starts = np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
            self._stacks[c] = (idx, verts, starts)
        return self._stacks[c]


# ---------------------------------------------------------------- conservative

def separating_planes_reference(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """(m, 4) planes (unit normal, offset) that separate convex polygons a and b.

    a, b : (k, 3) float. Each plane passes through an edge of one polygon
    and a vertex of the other, with a on its negative side and b on its
    positive side (within eps). Every line through a and then b continues,
    beyond b, on the positive side of all of them: the anti-penumbra.
    A plane through an edge that lies (within eps) in the other polygon's
    plane, or through a vertex that lies in the edge's own polygon's plane,
    is that polygon's plane, however rounding tilts it: no constraint, like
    a plane that holds a whole polygon.
    """
    found = []
    for src, dst in ((a, b), (b, a)):
        e0 = src
        edge = np.roll(src, -1, axis=0) - src                        # (ks, 3)
        n = np.cross(edge[:, None, :], dst[None, :, :] - e0[:, None, :]).reshape(-1, 3)
        base = np.repeat(e0, len(dst), axis=0)
        length = np.linalg.norm(n, axis=1)
        good = length > 1e-12 * max(float(np.abs(a).max()), float(np.abs(b).max())) ** 2
        # Not through an edge of src in dst's plane, nor a vertex of dst in src's
        src_in, dst_in = _in_plane(src, dst, eps), _in_plane(dst, src, eps)
        good &= np.repeat(~(src_in & np.roll(src_in, -1)), len(dst)) & np.tile(~dst_in, len(src))
        n, base = n[good] / length[good, None], base[good]
        d = np.einsum("ij,ij->i", n, base)
        da, db = a @ n.T - d, b @ n.T - d                          # (ka, m), (kb, m)
        forward = (da.max(axis=0) <= eps) & (db.min(axis=0) >= -eps)
        backward = (da.min(axis=0) >= -eps) & (db.max(axis=0) <= eps)
        # A plane holding a whole polygon is its own plane: no constraint
        proper = (np.abs(da).max(axis=0) > eps) & (np.abs(db).max(axis=0) > eps)
        sign = np.where(forward, 1.0, -1.0)
        keep = (forward | backward) & proper
        found.append(np.concatenate([n[keep] * sign[keep, None],
                                     (d[keep] * sign[keep])[:, None]], axis=1))
    planes = np.concatenate(found) if found else np.zeros((0, 4))
    if len(planes) > 1:
        planes = np.unique(np.round(planes, 12), axis=0)
    return planes


@numba.njit(cache=True)
def _in_plane(points, poly, eps):
    """(n,) bool: each point lies within eps of the plane of the polygon (its
    Newell normal through its first vertex); none if the polygon has no area."""
    own = np.zeros(3)
    k = len(poly)
    for j in range(k):
        p, q = poly[j] - poly[0], poly[(j + 1) % k] - poly[0]
        own += np.array([p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2],
                         p[0] * q[1] - p[1] * q[0]])
    length = np.sqrt(own[0] * own[0] + own[1] * own[1] + own[2] * own[2])
    out = np.zeros(len(points), dtype=np.bool_)
    if length == 0.0:
        return out
    own /= length
    d = own[0] * poly[0, 0] + own[1] * poly[0, 1] + own[2] * poly[0, 2]
    for i in range(len(points)):
        x = own[0] * points[i, 0] + own[1] * points[i, 1] + own[2] * points[i, 2] - d
        out[i] = abs(x) <= eps
    return out


@numba.njit(cache=True)
def _separators(a, b, eps):
    """The kernel of `separating_planes`: (m, 4) planes, in the order found."""
    scale = 0.0
    for k in range(len(a)):
        for j in range(3):
            scale = max(scale, abs(a[k, j]))
    for k in range(len(b)):
        for j in range(3):
            scale = max(scale, abs(b[k, j]))
    out = np.empty((2 * len(a) * len(b), 4))
    m = 0
    for flip in range(2):
        src, dst = (a, b) if flip == 0 else (b, a)
        ks, kd = len(src), len(dst)
        # Points of src in dst's plane, and of dst in src's: a plane through an
        # edge in the one or a vertex in the other is that polygon's plane
        src_in = _in_plane(src, dst, eps)
        dst_in = _in_plane(dst, src, eps)
        for i in range(ks):
            e0 = src[i]
            e = src[(i + 1) % ks] - e0
            if src_in[i] and src_in[(i + 1) % ks]:
                continue
            for j in range(kd):
                if dst_in[j]:
                    continue
                w = dst[j] - e0
                n = np.array([e[1] * w[2] - e[2] * w[1], e[2] * w[0] - e[0] * w[2],
                              e[0] * w[1] - e[1] * w[0]])
                length = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
                if length <= 1e-12 * scale * scale:
                    continue
                n /= length
                d = n[0] * e0[0] + n[1] * e0[1] + n[2] * e0[2]
                a_lo, a_hi, b_lo, b_hi, a_abs, b_abs = np.inf, -np.inf, np.inf, -np.inf, 0.0, 0.0
                for k in range(len(a)):
                    x = n[0] * a[k, 0] + n[1] * a[k, 1] + n[2] * a[k, 2] - d
                    a_lo, a_hi, a_abs = min(a_lo, x), max(a_hi, x), max(a_abs, abs(x))
                for k in range(len(b)):
                    x = n[0] * b[k, 0] + n[1] * b[k, 1] + n[2] * b[k, 2] - d
                    b_lo, b_hi, b_abs = min(b_lo, x), max(b_hi, x), max(b_abs, abs(x))
                if a_abs <= eps or b_abs <= eps:
                    continue
                if a_hi <= eps and b_lo >= -eps:
                    sign = 1.0
                elif a_lo >= -eps and b_hi <= eps:
                    sign = -1.0
                else:
                    continue
                # The same plane found from another edge or vertex
                again = False
                for q in range(m):
                    if abs(out[q, 0] - sign * n[0]) <= 1e-12 and \
                            abs(out[q, 1] - sign * n[1]) <= 1e-12 and \
                            abs(out[q, 2] - sign * n[2]) <= 1e-12 and \
                            abs(out[q, 3] - sign * d) <= 1e-12 * scale:
                        again = True
                        break
                if again:
                    continue
                out[m, :3] = sign * n
                out[m, 3] = sign * d
                m += 1
    return out[:m]


def separating_planes(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """(m, 4) planes that separate convex polygons a and b.

    The reference's planes, compiled, in the order found rather than sorted.
    """
    return _separators(np.ascontiguousarray(a, dtype=np.float64),
                       np.ascontiguousarray(b, dtype=np.float64), eps)


@numba.njit(cache=True)
def _clip(poly, planes, on):
    """The (k, 3) convex polygon cut to the positive side of each plane; k = 0
    when nothing is left.

    A vertex within `on` of a plane counts as on it and is kept where it
    is; a vertex farther on the negative side is cut away, its edges cut at
    the plane itself where their other end is on the positive side. So a
    polygon lying in a plane (a portal in the plane of a separating plane)
    is kept whole, one reaching past a plane by no more than `on` is not
    trimmed, one that only touches it from the negative side is gone, and
    no vertex is moved off a plane by the allowance (which would tilt the
    next plane found through it).
    """
    for p in range(len(planes)):
        n0, n1, n2, d = planes[p]
        k = len(poly)
        dist = np.empty(k)
        lo, hi = np.inf, -np.inf
        for i in range(k):
            dist[i] = n0 * poly[i, 0] + n1 * poly[i, 1] + n2 * poly[i, 2] - d
            lo, hi = min(lo, dist[i]), max(hi, dist[i])
        if lo >= -on:
            continue
        if hi <= on:
            return poly[:0]
        out = np.empty((2 * k, 3))
        m = 0
        for i in range(k):
            j = (i + 1) % k
            if dist[i] >= -on:
                out[m] = poly[i]
                m += 1
            if (dist[i] > 0 and dist[j] < -on) or (dist[i] < -on and dist[j] > 0):
                s = dist[i] / (dist[i] - dist[j])
                out[m] = poly[i] + s * (poly[j] - poly[i])
                m += 1
        if m < 3:
            return poly[:0]
        poly = out[:m]
    return poly


@numba.njit(cache=True)
def _width(poly, noise):
    """The width of a convex (k, 3) polygon: its least extent across one of its
    edges (edges shorter than `noise`, whose direction rounding sets, left out)."""
    k = len(poly)
    best = np.inf
    for i in range(k):
        e = poly[(i + 1) % k] - poly[i]
        length = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if length <= noise:
            continue
        far = 0.0
        for m in range(k):
            w = poly[m] - poly[i]
            c0 = e[1] * w[2] - e[2] * w[1]
            c1 = e[2] * w[0] - e[0] * w[2]
            c2 = e[0] * w[1] - e[1] * w[0]
            far = max(far, np.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / length)
        best = min(best, far)
    return best if k >= 3 and best < np.inf else 0.0


@numba.njit(cache=True)
def _step(target, src, window, planes, slack, thin):
    """One step of a portal sequence: (target clipped, source narrowed), the
    source empty if the step is blocked or either polygon is thinner than
    `thin`; both clips count points within slack of a plane as on it."""
    clipped = _clip(target, planes, slack)
    if len(clipped) < 3 or _width(clipped, slack) < thin:
        return clipped, src[:0]
    narrowed = _clip(src, _separators(clipped, window, slack), slack)
    if len(narrowed) < 3 or _width(narrowed, slack) < thin:
        return clipped, src[:0]
    return clipped, narrowed


@numba.njit(cache=True)
def _inside_kernel(outer, inner, u, v, eps):
    """Convex `inner` lies within convex `outer` ((k, 3) each, in a plane), in (u, v)."""
    ko = len(outer)
    area2 = 0.0
    for i in range(ko):
        j = (i + 1) % ko
        area2 += outer[i, u] * outer[j, v] - outer[j, u] * outer[i, v]
    sign = 1.0 if area2 >= 0 else -1.0
    for i in range(ko):
        j = (i + 1) % ko
        eu, ev = outer[j, u] - outer[i, u], outer[j, v] - outer[i, v]
        length = max(np.sqrt(eu * eu + ev * ev), 1e-300)
        for k in range(len(inner)):
            cross = eu * (inner[k, v] - outer[i, v]) - ev * (inner[k, u] - outer[i, u])
            if cross * sign / length < -eps:
                return False
    return True


def occluder_grids(geo: Geometry, box: np.ndarray, idx: np.ndarray) -> tuple:
    """The occluders of a cell: per axis plane strictly inside its box, the
    union of the opaque polygons of idx lying in it, within the cell's
    cross-section, as a grid.

    The grid's lines are the union's vertex coordinates, so that each grid
    cell is wholly covered by the union or not (for the rectilinear unions
    of walls, panels and desk tops; a cell only partly covered counts as
    open); prefix sums of the covered cells tell in O(1) whether a box of
    the plane is covered. A plane whose union covers less than
    OCCLUDER_COVER of the cross-section, or needs more than MAX_GRID
    cells, is left out.
    Returns (axis (q,), offset (q,), u start (q + 1,), u lines, v start,
    v lines, prefix start, prefix sums (flat, int64), the cell's box (2, 3)).
    """
    axes, offsets, us, vs, sums = [], [], [], [], []
    idx = idx[geo.opaque[idx]]
    if len(idx):
        lo = np.array([geo.vertices[i].min(axis=0) for i in idx])
        hi = np.array([geo.vertices[i].max(axis=0) for i in idx])
    for axis in range(3):
        if not len(idx):
            break
        flat = ((np.abs(geo.normals[idx, axis]) > FLAT_NORMAL) &
                (hi[:, axis] - lo[:, axis] <= geo.tol) &
                (lo[:, axis] > box[0][axis] + geo.tol) & (lo[:, axis] < box[1][axis] - geo.tol))
        at = lo[flat, axis]
        order = np.argsort(at, kind="stable")
        at, mine = at[order], idx[flat][order]
        starts = np.concatenate([[0], np.flatnonzero(np.diff(at) > geo.tol) + 1, [len(at)]])
        rect = planeunion.rectangle(box, axis)
        for a, b in zip(starts[:-1], starts[1:]):
            union = planeunion.union_within(
                [planeunion.flat_shape(geo.vertices[i], axis) for i in mine[a:b]], rect)
            if union.is_empty or union.area < OCCLUDER_COVER * rect.area:
                continue
            xy = shapely.get_coordinates(union)
            gu, gv = np.unique(xy[:, 0]), np.unique(xy[:, 1])
            if (len(gu) - 1) * (len(gv) - 1) > MAX_GRID:
                continue
            cu, cv = np.meshgrid(np.arange(len(gu) - 1), np.arange(len(gv) - 1), indexing="ij")
            cells = shapely.box(gu[cu], gv[cv], gu[cu + 1], gv[cv + 1])
            shapely.prepare(union)
            covered = shapely.covered_by(cells, union).astype(np.int64)
            table = np.zeros((len(gu), len(gv)), dtype=np.int64)
            table[1:, 1:] = covered.cumsum(axis=0).cumsum(axis=1)
            axes.append(axis)
            offsets.append(float(at[(a + b - 1) // 2]))
            us.append(gu)
            vs.append(gv)
            sums.append(table.ravel())

    def packed(parts, dtype=np.float64):
        """(start of each part (q + 1,), the parts end to end)."""
        start = np.cumsum([0] + [len(x) for x in parts]).astype(np.int64)
        return start, (np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype))

    (us_start, us_flat), (vs_start, vs_flat) = packed(us), packed(vs)
    sums_start, sums_flat = packed(sums, np.int64)
    return (np.array(axes, dtype=np.int64), np.array(offsets, dtype=np.float64),
            us_start, us_flat, vs_start, vs_flat, sums_start, sums_flat,
            np.ascontiguousarray(box, dtype=np.float64))


@numba.njit(cache=True)
def _plane_hides(verts, first, end, window, q, axis, offset, us_start, us, vs_start, vs,
                 sums_start, sums, noise):
    """Occluder plane q hides polygon verts[first:end] from every point of the
    convex window.

    Every segment from the window to a polygon on the plane's other side
    crosses the plane inside the convex hull of the crossings of the
    segments between their vertices; the polygon is hidden when the box of
    those crossings, grown by noise, lies in covered grid cells.
    """
    a, o = axis[q], offset[q]
    w_lo, w_hi, p_lo, p_hi = np.inf, -np.inf, np.inf, -np.inf
    for r in range(len(window)):
        w_lo, w_hi = min(w_lo, window[r, a]), max(w_hi, window[r, a])
    for k in range(first, end):
        p_lo, p_hi = min(p_lo, verts[k, a]), max(p_hi, verts[k, a])
    flat = IN_PLANE * noise
    if not ((w_hi < o - noise and p_lo > o + flat) or (w_lo > o + noise and p_hi < o - flat)):
        return False
    u = 1 if a == 0 else 0
    v = 1 if a == 2 else 2
    u_lo, u_hi, v_lo, v_hi = np.inf, -np.inf, np.inf, -np.inf
    for r in range(len(window)):
        for k in range(first, end):
            t = (o - window[r, a]) / (verts[k, a] - window[r, a])
            pu = window[r, u] + t * (verts[k, u] - window[r, u])
            pv = window[r, v] + t * (verts[k, v] - window[r, v])
            u_lo, u_hi = min(u_lo, pu), max(u_hi, pu)
            v_lo, v_hi = min(v_lo, pv), max(v_hi, pv)
    return _covered_box(q, u_lo - noise, u_hi + noise, v_lo - noise, v_hi + noise,
                        us_start, us, vs_start, vs, sums_start, sums)


@numba.njit(cache=True)
def _covered_box(q, u_lo, u_hi, v_lo, v_hi, us_start, us, vs_start, vs, sums_start, sums):
    """The box [u_lo, u_hi] x [v_lo, v_hi] of occluder plane q lies in covered grid cells."""
    gu = us[us_start[q]:us_start[q + 1]]
    gv = vs[vs_start[q]:vs_start[q + 1]]
    if u_lo < gu[0] or u_hi > gu[-1] or v_lo < gv[0] or v_hi > gv[-1]:
        return False
    i0 = np.searchsorted(gu, u_lo, side="right") - 1
    i1 = np.searchsorted(gu, u_hi, side="left")
    j0 = np.searchsorted(gv, v_lo, side="right") - 1
    j1 = np.searchsorted(gv, v_hi, side="left")
    table = sums[sums_start[q]:sums_start[q + 1]]
    n = len(gv)
    covered = table[i1 * n + j1] - table[i0 * n + j1] - table[i1 * n + j0] + table[i0 * n + j0]
    return covered == (i1 - i0) * (j1 - j0)


@numba.njit(cache=True)
def _covered_within(q, u_lo, u_hi, v_lo, v_hi, grow, noise, us_start, us, vs_start, vs,
                    sums_start, sums):
    """The box [u_lo, u_hi] x [v_lo, v_hi] grown by `grow` and then shrunk by
    noise on every side (never past its middle) lies in covered grid cells
    of occluder plane q: an edge within noise of the cover's edge is inside."""
    a, b = u_lo - grow + noise, u_hi + grow - noise
    if a > b:
        a = b = 0.5 * (u_lo + u_hi)
    c, d = v_lo - grow + noise, v_hi + grow - noise
    if c > d:
        c = d = 0.5 * (v_lo + v_hi)
    return _covered_box(q, a, b, c, d, us_start, us, vs_start, vs, sums_start, sums)


@numba.njit(cache=True)
def _cover_margin(q, u_lo, u_hi, v_lo, v_hi, us_start, us, vs_start, vs, sums_start, sums,
                  reach, noise):
    """How far occluder plane q's cover reaches around the box [u_lo, u_hi] x
    [v_lo, v_hi] (a polygon's shadow on it), read to noise (`_covered_within`):
    the largest distance m <= reach from an edge of the box to a line of the
    plane's grid beyond it such that the box grown by m is covered; -1 where
    the box itself is not. A margin is a difference of the model's own
    coordinates, so two planes' margins are equal up to rounding or differ
    by a feature of the model, far more than noise."""
    if not _covered_within(q, u_lo, u_hi, v_lo, v_hi, 0.0, noise, us_start, us, vs_start,
                           vs, sums_start, sums):
        return -1.0
    gu = us[us_start[q]:us_start[q + 1]]
    gv = vs[vs_start[q]:vs_start[q + 1]]
    steps = np.empty(len(gu) + len(gv) + 1)
    n = 0
    for g in gu:
        m = max(u_lo - g, g - u_hi)
        if 0.0 < m < reach:
            steps[n] = m
            n += 1
    for g in gv:
        m = max(v_lo - g, g - v_hi)
        if 0.0 < m < reach:
            steps[n] = m
            n += 1
    steps[n] = reach
    steps = np.sort(steps[:n + 1])
    # Covered for a growth up to a step, not past it (the grown box only grows):
    # the last step covered, by bisection
    lo, hi = -1, len(steps)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _covered_within(q, u_lo, u_hi, v_lo, v_hi, steps[mid], noise, us_start, us,
                           vs_start, vs, sums_start, sums):
            lo = mid
        else:
            hi = mid
    return 0.0 if lo < 0 else steps[lo]


@numba.njit(cache=True)
def _enclosure(verts, first, end, box, axis, offset, us_start, us, vs_start, vs, sums_start,
               sums, noise):
    """The box around polygon verts[first:end] whose faces are occluder planes
    beyond it, or the cell's faces: (lo (3,), hi (3,), plane of each lower
    face (3,), of each upper face (3,); -1 for a cell face).

    A plane may touch the polygon where the polygon does not lie in one of
    its axis (a desk against a panel), and must lie beyond it by more than
    the tolerance where it does (IN_PLANE: a polygon never encloses itself,
    nor does the plane it lies in). On each side the
    plane is one whose cover holds the polygon's shadow on it (the box of
    its other two coordinates), the one whose cover reaches farthest around
    the shadow (a cubicle's panel before the side of the desk the polygon
    belongs to), the nearer of equals (margins within noise of each other);
    with none, the cell's face (a cubicle is open to the ceiling). Every
    axis is treated alike, so the enclosure turns with the model.
    """
    plo = np.empty(3)
    phi = np.empty(3)
    for a in range(3):
        plo[a], phi[a] = np.inf, -np.inf
    for k in range(first, end):
        for a in range(3):
            plo[a], phi[a] = min(plo[a], verts[k, a]), max(phi[a], verts[k, a])
    lo, hi = box[0].copy(), box[1].copy()
    flat = IN_PLANE * noise
    reach = 0.0
    for a in range(3):
        reach = max(reach, box[1][a] - box[0][a])
    qlo = np.full(3, -1, dtype=np.int64)
    qhi = np.full(3, -1, dtype=np.int64)
    score_lo = np.full(3, -1.0)
    score_hi = np.full(3, -1.0)
    for q in range(len(axis)):
        a, o = axis[q], offset[q]
        if phi[a] - plo[a] <= 2 * flat:
            below, above = o < plo[a] - flat, o > phi[a] + flat
        else:
            below, above = o <= plo[a] + noise, o >= phi[a] - noise
        if not below and not above:
            continue
        u = 1 if a == 0 else 0
        v = 2 if a != 2 else 1
        score = _cover_margin(q, plo[u], phi[u], plo[v], phi[v], us_start, us, vs_start, vs,
                              sums_start, sums, reach, noise)
        if score < 0.0:
            continue
        # Margins within noise of each other are equal (the nearer plane wins)
        if below and (score > score_lo[a] + noise or
                      (score >= score_lo[a] - noise and o > lo[a])):
            lo[a], qlo[a], score_lo[a] = o, q, max(score, score_lo[a])
        if above and (score > score_hi[a] + noise or
                      (score >= score_hi[a] - noise and o < hi[a])):
            hi[a], qhi[a], score_hi[a] = o, q, max(score, score_hi[a])
    return lo, hi, qlo, qhi


@numba.njit(cache=True)
def _hull_2d(points):
    """(k, 2) convex hull, counter-clockwise, of (n, 2) points (monotone chain);
    the two extreme points (or one) when they are collinear."""
    n = len(points)
    # Sorted by u, then v (a stable pass on v first)
    order = np.argsort(points[:, 1], kind="mergesort")
    order = order[np.argsort(points[order, 0], kind="mergesort")]
    p = points[order]
    hull = np.empty((2 * n + 1, 2))
    k = 0
    for i in range(n):
        while k >= 2 and ((hull[k - 1, 0] - hull[k - 2, 0]) * (p[i, 1] - hull[k - 2, 1]) -
                          (hull[k - 1, 1] - hull[k - 2, 1]) * (p[i, 0] - hull[k - 2, 0])) <= 0:
            k -= 1
        hull[k] = p[i]
        k += 1
    low = k + 1
    for i in range(n - 2, -1, -1):
        while k >= low and ((hull[k - 1, 0] - hull[k - 2, 0]) * (p[i, 1] - hull[k - 2, 1]) -
                            (hull[k - 1, 1] - hull[k - 2, 1]) * (p[i, 0] - hull[k - 2, 0])) <= 0:
            k -= 1
        hull[k] = p[i]
        k += 1
    return hull[:max(k - 1, 1)]


@numba.njit(cache=True)
def _clip_rect(poly, u0, u1, v0, v1):
    """The convex (k, 2) polygon cut to the rectangle [u0, u1] x [v0, v1]; a
    polygon of fewer than 3 points (a segment, a point) is kept whole when its
    box meets the rectangle, else nothing is left."""
    if len(poly) < 3:
        if (poly[:, 0].max() < u0 or poly[:, 0].min() > u1 or
                poly[:, 1].max() < v0 or poly[:, 1].min() > v1):
            return poly[:0]
        return poly
    for edge in range(4):
        k = len(poly)
        if k == 0:
            return poly
        out = np.empty((2 * k, 2))
        m = 0
        for i in range(k):
            j = (i + 1) % k
            if edge == 0:
                di, dj = poly[i, 0] - u0, poly[j, 0] - u0
            elif edge == 1:
                di, dj = u1 - poly[i, 0], u1 - poly[j, 0]
            elif edge == 2:
                di, dj = poly[i, 1] - v0, poly[j, 1] - v0
            else:
                di, dj = v1 - poly[i, 1], v1 - poly[j, 1]
            if di >= 0:
                out[m] = poly[i]
                m += 1
            if (di >= 0) != (dj >= 0):
                t = di / (di - dj)
                out[m] = poly[i] + t * (poly[j] - poly[i])
                m += 1
        poly = out[:m]
    return poly


@numba.njit(cache=True)
def _covered_polygon(q, poly, u0, u1, v0, v1, us_start, us, vs_start, vs, sums_start, sums,
                     noise):
    """The convex (k, 2) polygon, grown by noise and kept within the face
    [u0, u1] x [v0, v1], lies in covered cells of occluder plane q: column by
    column of the plane's grid, the box of the polygon's part in the column."""
    gu = us[us_start[q]:us_start[q + 1]]
    p_lo, p_hi = max(poly[:, 0].min() - noise, u0), min(poly[:, 0].max() + noise, u1)
    if p_lo > p_hi:
        return True
    if p_lo < gu[0] or p_hi > gu[-1]:
        return False
    i0 = max(np.searchsorted(gu, p_lo, side="right") - 1, 0)
    i1 = min(np.searchsorted(gu, p_hi, side="left"), len(gu) - 1)
    k = len(poly)
    for i in range(i0, max(i1, i0 + 1)):
        a, b = max(gu[i], p_lo), min(gu[i + 1], p_hi) if i + 1 < len(gu) else p_hi
        # The polygon's v extent over u in [a - noise, b + noise]
        lo_v, hi_v = np.inf, -np.inf
        ua, ub = a - noise, b + noise
        for r in range(k):
            s = (r + 1) % k
            pu, pv, qu, qv = poly[r, 0], poly[r, 1], poly[s, 0], poly[s, 1]
            if ua <= pu <= ub:
                lo_v, hi_v = min(lo_v, pv), max(hi_v, pv)
            if pu != qu:
                for w in (ua, ub):
                    t = (w - pu) / (qu - pu)
                    if 0.0 <= t <= 1.0:
                        vv = pv + t * (qv - pv)
                        lo_v, hi_v = min(lo_v, vv), max(hi_v, vv)
        if lo_v > hi_v:
            continue
        lo_v, hi_v = max(lo_v - noise, v0), min(hi_v + noise, v1)
        if lo_v > hi_v:
            continue
        if not _covered_box(q, a, b, lo_v, hi_v, us_start, us, vs_start, vs, sums_start,
                            sums):
            return False
    return True


@numba.njit(cache=True)
def _enclosed(verts, first, end, window, lo, hi, qlo, qhi, us_start, us, vs_start, vs,
              sums_start, sums, noise):
    """Every segment from the convex window to polygon verts[first:end] (inside
    the box lo..hi) enters the box through a covered part of its faces.

    The window must lie outside the box grown by noise. A segment from it
    enters the box once, through a face whose outer side it starts on, at
    its crossing with that face's plane. For a face, the crossings of the
    segments from the part of the window on its outer side are convex
    combinations of the crossings of vertex pairs, with weights
    (outer distance of the window vertex + inner distance of the polygon
    vertex) (both within noise of the plane: a line grazing the face, left
    out); where their hull meets the face, the box of that part must be
    covered by the occluder plane of the face. A face on the cell's boundary
    has no cover and must be entered by no segment (a window in the cell's
    face lies on its inner side; a source part beyond the cell may not).
    """
    planes = np.empty((6, 4))
    for a in range(3):
        planes[2 * a] = 0.0
        planes[2 * a, a], planes[2 * a, 3] = 1.0, lo[a] - noise
        planes[2 * a + 1] = 0.0
        planes[2 * a + 1, a], planes[2 * a + 1, 3] = -1.0, -(hi[a] + noise)
    if len(_clip(window, planes, 0.0)) >= 3:
        return False
    outer = np.zeros((1, 4))
    for a in range(3):
        u = 1 if a == 0 else 0
        v = 2 if a != 2 else 1
        for side in range(2):
            q = qlo[a] if side == 0 else qhi[a]
            sign = -1.0 if side == 0 else 1.0
            o = lo[a] if side == 0 else hi[a]
            outer[0] = 0.0
            outer[0, a], outer[0, 3] = sign, sign * o
            part = _clip(window, outer, noise)
            if len(part) < 3:
                continue
            crossings = np.empty((len(part) * (end - first), 2))
            pairs = 0
            for r in range(len(part)):
                sw = max(sign * (part[r, a] - o), 0.0)
                for k in range(first, end):
                    sp = max(-sign * (verts[k, a] - o), 0.0)
                    weight = sw + sp
                    if weight <= noise:
                        continue
                    crossings[pairs, 0] = (sp * part[r, u] + sw * verts[k, u]) / weight
                    crossings[pairs, 1] = (sp * part[r, v] + sw * verts[k, v]) / weight
                    pairs += 1
            if pairs == 0:
                return False
            # Their hull within the face (beyond its edges a segment enters
            # through the face next to it), its box grown by the allowance
            # (grown by noise: a hull that reaches the face's edge to rounding
            # meets the face in every frame)
            inside = _clip_rect(_hull_2d(crossings[:pairs]), lo[u] - noise, hi[u] + noise,
                                lo[v] - noise, hi[v] + noise)
            if len(inside) == 0:
                continue
            if q < 0:
                return False
            if not _covered_polygon(q, inside, lo[u], hi[u], lo[v], hi[v], us_start, us,
                                    vs_start, vs, sums_start, sums, noise):
                return False
    return True


@numba.njit(cache=True)
def _enclosures(verts, starts, box, axis, offset, us_start, us, vs_start, vs, sums_start,
                sums, noise):
    """Each polygon's enclosure (`_enclosure`): bounds (m, 2, 3) and planes
    (m, 2, 3), with bounds[i, 0, 0] = inf where it has no occluder face."""
    m = len(starts)
    bounds = np.empty((m, 2, 3))
    planes = np.full((m, 2, 3), -1, dtype=np.int64)
    for i in range(m):
        end = starts[i + 1] if i + 1 < m else len(verts)
        lo, hi, qlo, qhi = _enclosure(verts, starts[i], end, box, axis, offset, us_start, us,
                                      vs_start, vs, sums_start, sums, noise)
        bounds[i, 0], bounds[i, 1] = lo, hi
        planes[i, 0], planes[i, 1] = qlo, qhi
        if qlo.max() < 0 and qhi.max() < 0:
            bounds[i, 0, 0] = np.inf
    return bounds, planes


@numba.njit(cache=True)
def _hidden_kernel(verts, starts, keep, window, axis, offset, us_start, us, vs_start, vs,
                   sums_start, sums, box, noise, bounds, planes):
    """Clear keep[i] for each polygon i (verts[starts[i]:...]) that one occluder
    plane hides from every point of the convex window (`_plane_hides`), or
    that several hide together: it lies in an enclosure of them (its
    `_enclosures`, bounds and planes) that every line from the window enters
    through their cover (`_enclosed`)."""
    m = len(starts)
    for i in range(m):
        if not keep[i]:
            continue
        end = starts[i + 1] if i + 1 < m else len(verts)
        for q in range(len(axis)):
            if _plane_hides(verts, starts[i], end, window, q, axis, offset, us_start, us,
                            vs_start, vs, sums_start, sums, noise):
                keep[i] = False
                break
        if not keep[i] or not len(axis) or bounds[i, 0, 0] == np.inf:
            continue
        if _enclosed(verts, starts[i], end, window, bounds[i, 0], bounds[i, 1], planes[i, 0],
                     planes[i, 1], us_start, us, vs_start, vs, sums_start, sums, noise):
            keep[i] = False


@numba.njit(cache=True)
def _seen_kernel(verts, starts, planes, eps):
    """The kernel of `_seen_through`: (members,) bool."""
    m = len(starts)
    keep = np.ones(m, dtype=np.bool_)
    for i in range(m):
        end = starts[i + 1] if i + 1 < m else len(verts)
        for p in range(len(planes)):
            n0, n1, n2, d = planes[p]
            most = -np.inf
            for k in range(starts[i], end):
                most = max(most, n0 * verts[k, 0] + n1 * verts[k, 1] + n2 * verts[k, 2] - d)
            if most < -eps:
                keep[i] = False
                break
    return keep


def _seen_through(vis: Visibility, c: int, planes: np.ndarray, window: np.ndarray,
                  noise: float, src: np.ndarray | None = None) -> np.ndarray:
    """Members of cell c that lines through the window may reach: not wholly
    on the negative side of any plane, nor hidden by occluders of c from all
    of the window (which lies in a face of c) or from all of the source part
    `src` (every line of the sequence crosses both)."""
    idx, verts, starts = vis.stack(c)
    if not len(idx):
        return idx
    keep = _seen_kernel(verts, starts, planes, noise) if len(planes) else \
        np.ones(len(idx), dtype=np.bool_)
    occluders = vis.occluders(c)
    enclosures = vis.enclosures(c, noise)
    _hidden_kernel(verts, starts, keep, window, *occluders, noise, *enclosures)
    if src is not None and keep.any():
        _hidden_kernel(verts, starts, keep, src, *occluders, noise, *enclosures)
    return idx[keep]


def _blocked(vis: Visibility, c: int, portal: np.ndarray, window: np.ndarray,
             noise: float, src: np.ndarray | None = None) -> bool:
    """The portal polygon (in a face of cell c) is hidden by occluders of c
    from all of the window (in another face of c) or of the source part."""
    keep = np.ones(1, dtype=np.bool_)
    occluders = vis.occluders(c)
    first = np.zeros(1, dtype=np.int64)
    enclosures = _enclosures(portal, first, occluders[8], *occluders[:8], noise)
    _hidden_kernel(portal, first, keep, window, *occluders, noise, *enclosures)
    if src is not None and keep[0]:
        _hidden_kernel(portal, first, keep, src, *occluders, noise, *enclosures)
    return not keep[0]


def _hull(points: np.ndarray, axis: int) -> np.ndarray:
    """(k, 3) convex hull, in order, of (n, 3) points lying in a plane of `axis`."""
    u, v = PLANE_AXES[axis]
    hull = shapely.MultiPoint(points[:, [u, v]]).convex_hull
    if hull.geom_type != "Polygon":
        return points
    uv = np.asarray(hull.exterior.coords)[:-1]
    out = np.empty((len(uv), 3))
    out[:, axis] = points[0, axis]
    out[:, u], out[:, v] = uv[:, 0], uv[:, 1]
    return out


def _heading(signs: tuple, op: Opening) -> tuple | None:
    """The crossing directions after passing `op`, None if a line cannot pass it.

    A straight line crosses faces of one axis in one direction only, so a
    sequence that went out through a +x face never leaves through a -x face.
    signs : per axis -1, +1 or 0 (not yet crossed)
    """
    sign = 1 if op.side else -1
    if signs[op.axis] == -sign:
        return None
    out = list(signs)
    out[op.axis] = sign
    return tuple(out)


def conservative(vis: Visibility, c: int) -> tuple[np.ndarray, dict]:
    """PVS of cell c by portal sequences, and its statistics {"portal_visits"}.

    From each source portal the search follows portal sequences depth
    first, carrying two convex polygons: the window, the part of the last
    portal that lines from the source can reach, and the part of the source
    portal those lines can start from. Stepping on to the next portal clips
    it to the anti-penumbra of (source part, window), and clips the source
    part to the anti-penumbra of (next portal, window) seen backwards, so a
    long sequence narrows at both ends (Teller and Sequin 1991). A sequence
    only crosses each axis one way (`_heading`), so it never comes back; a
    portal reached with a heading, a window and a source part that lie
    inside those of a sequence already followed there sees nothing new
    (anti-penumbrae of smaller polygons lie inside those of larger ones) and
    is not followed again. Past MAX_BRANCHES sequences to one portal and
    heading, the windows and source parts are replaced by their convex
    hulls, which hold them all: a portal is then followed again only when
    its hulls grow, so the search ends.

    Occluders inside cells (`occluder_grids`): every line of a sequence
    crosses the window, the part of the portal it entered the cell by, and
    the source part, so a polygon of the cell that the occluders hide from
    all of the window, or from all of the source part, is not seen through
    that sequence, and a portal they hide is not followed. One occluder
    plane hides what every line crosses it within its cover
    (`_plane_hides`); several hide together what lies in a box whose faces
    are occluder planes (`_enclosures`) when every line enters the box
    through their cover (`_enclosed`): occluder fusion, for the panels of
    a cubicle, none of which hides the desk alone. The cell beyond a source
    portal is seen as far as its occluders let lines through the whole
    source portal.

    The result depends on the model alone, not on its frame: it is the same
    after the model is turned, moved or scaled, polygon for polygon.
    - Every comparison allows 4 `vis.noise` (NOISE of the model's size)
      toward inclusion: far above rounding, far below any feature, so that
      a point on a plane (the common case in a building) is on it in every
      frame. A clip keeps a vertex within the allowance of its plane where
      it is and cuts edges at the plane itself (`_clip`), so no vertex is
      moved off a plane by the allowance; and a separating plane through an
      edge that lies in the other polygon's plane, or through a vertex in
      the edge's own polygon's plane, counts as that plane (no constraint),
      not as the slight tilt that rounding gives it.
    - A window or source part narrower than the model's tolerance
      (`geo.tol`) passes only lines that graze a plane, as where a sequence
      crosses one wall plane twice through the jambs of two doorways that lie
      in it: no line of sight from inside the cell, and whether such a sliver
      survives would be left to rounding. The sequence ends there.
    - Being inside an earlier sequence's polygons is tested to rounding
      (16 noise), so a sequence is left out only when it can see nothing new,
      whatever the order the sequences come in.
    - Portals are followed in the order of the cells beyond (`onward`), so
      where the branch cap merges sequences it merges the same ones in any
      frame.
    - Occluder fusion chooses each polygon's enclosure by comparisons of
      whole covers (`_enclosure`) and treats every axis alike, so it turns
      with the model. Where a cover ends exactly at an enclosure's edge (a
      panel against the next, a desk against a panel, lines grazing the top
      of a cubicle's panels) the allowance decides, not rounding: a shadow
      within it of a cover's edge is covered (`_covered_within`), margins
      are distances to the cover's grid lines and equal within it
      (`_cover_margin`, the nearer plane then wins), and a hull of
      crossings within it of an open face's edge enters the face
      (`_enclosed`, toward inclusion).
    - Portals carry no hairlines: rounding where a wall's edge runs along a
      face's edge neither makes a portal nor widens one's hull
      (walklib/visibility/portals.py).
    """
    noise, thin = vis.noise, vis.geo.tol
    slack = 4 * noise
    seen = np.zeros(len(vis.geo.vertices), dtype=bool)
    seen[vis.members[c]] = True
    visits = 0
    for source in vis.onward(c):
        # The cell beyond the source portal is seen as far as its occluders let
        # lines through the source portal, and so are its portals
        seen[_seen_through(vis, source.neighbor, np.zeros((0, 4)), source.hull, slack)] = True
        start = _heading((0, 0, 0), source)
        su, sv = PLANE_AXES[source.axis]
        followed: dict[tuple, list] = {}
        stack = []
        for target in reversed(vis.onward(source.neighbor)):
            heading = _heading(start, target)
            if heading is not None and target.neighbor != c and \
                    not _blocked(vis, source.neighbor, target.hull, source.hull, slack):
                stack.append((target, heading, target.hull, source.hull))
        while stack:
            passage, heading, window, src = stack.pop()
            visits += 1
            planes = _separators(src, window, slack)
            seen[_seen_through(vis, passage.neighbor, planes, window, slack, src)] = True
            for target in reversed(vis.onward(passage.neighbor)):
                onward = _heading(heading, target)
                if onward is None or target.neighbor == c:
                    continue
                tu, tv = PLANE_AXES[target.axis]
                # The next portal, clipped to the anti-penumbra of (src, window),
                # and the source part that sees it through the window
                clipped, narrowed = _step(target.hull, src, window, planes, slack, thin)
                if len(narrowed) < 3 or _blocked(vis, passage.neighbor, clipped, window, slack,
                                                 narrowed):
                    continue
                done = followed.setdefault((id(target), onward), [])
                if any(_inside_kernel(w, clipped, tu, tv, 16 * noise) and
                       _inside_kernel(s, narrowed, su, sv, 16 * noise) for w, s in done):
                    continue
                if len(done) >= MAX_BRANCHES:
                    # Too many ways in: follow their hulls from now on
                    clipped = _hull(np.concatenate([w for w, _ in done] + [clipped]),
                                    target.axis)
                    narrowed = _hull(np.concatenate([s for _, s in done] + [narrowed]),
                                     source.axis)
                    done.clear()
                done.append((clipped, narrowed))
                stack.append((target, onward, clipped, narrowed))
    return np.flatnonzero(seen).astype(np.int64), {"portal_visits": visits}


# ---------------------------------------------------------------- lines of sight

def cell_at(vis: Visibility, p: np.ndarray) -> int:
    """Index of a cell whose box holds the local point p (within tol), or -1."""
    boxes, tol = vis.geo.boxes, vis.geo.tol
    inside = np.flatnonzero(np.all((boxes[:, 0] - tol <= p) & (p <= boxes[:, 1] + tol), axis=1))
    return int(inside[0]) if len(inside) else -1


def through_portals(vis: Visibility, origin: np.ndarray, direction: np.ndarray,
                    t_end: float) -> bool:
    """The segment origin + t direction, 0 <= t < t_end, leaves each cell by a portal.

    A line of sight passes from cell to cell through portals only; a ray
    that crosses a cell face where opaque polygons cover it has slipped
    through a crack between polygons (single-precision ray casting at a
    shared or T-junction edge) and sees nothing there. Points within
    vis.eps of a portal count as in it. Leaving the model ends the walk.
    """
    eps = vis.eps
    step = 10 * vis.geo.tol
    c = cell_at(vis, origin)
    t = 0.0
    leaks = vis.leaks_by_cell()
    for _ in range(4 * vis.geo.n_cells + 4):
        if c < 0:
            return True
        lo, hi = vis.geo.boxes[c]
        with np.errstate(divide="ignore", invalid="ignore"):
            exits = np.where(direction > 0, (hi - origin) / direction,
                             np.where(direction < 0, (lo - origin) / direction, np.inf))
        axis = int(np.argmin(exits))
        t_exit = float(exits[axis])
        if t_exit >= t_end - step:
            return True
        p = origin + direction * t_exit
        side = 1 if direction[axis] > 0 else 0
        u, v = PLANE_AXES[axis]
        at = shapely.Point(p[u], p[v])
        if not any(op.axis == axis and op.side == side and op.region.distance(at) <= eps
                   for op in vis.portals[c] + leaks.get(c, [])):
            return False
        t = max(t_exit, t) + step
        c = cell_at(vis, origin + direction * t)
    return True


# ---------------------------------------------------------------- sampling

def _sampler(vis: Visibility, op: Opening) -> tuple[np.ndarray, np.ndarray]:
    """The portal region as triangles: ((t, 3, 2) face coordinates, (t,) area CDF)."""
    key = id(op)
    if key not in vis._samplers:
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(op.region))
        coords = np.array([np.asarray(t.exterior.coords)[:3] for t in tris]).reshape(-1, 3, 2)
        e1, e2 = coords[:, 1] - coords[:, 0], coords[:, 2] - coords[:, 0]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        cdf = np.cumsum(area)
        vis._samplers[key] = (coords, cdf / cdf[-1] if len(cdf) and cdf[-1] > 0 else cdf)
    return vis._samplers[key]


def portal_points(vis: Visibility, op: Opening, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) stratified points on the portal region (local frame)."""
    tris, cdf = _sampler(vis, op)
    if not len(tris):
        return np.zeros((0, 3))
    strata = (np.arange(n) + rng.random(n)) / n
    t = tris[np.minimum(np.searchsorted(cdf, strata), len(tris) - 1)]
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    uv = (1 - r1)[:, None] * t[:, 0] + (r1 * (1 - r2))[:, None] * t[:, 1] + \
        (r1 * r2)[:, None] * t[:, 2]
    return op.lift(uv)


def outward_directions(op: Opening, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) unit directions, uniform over the hemisphere out of the portal's face."""
    cos_t = 1.0 - rng.random(n)                                    # (0, 1]
    phi = 2 * np.pi * rng.random(n)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    d = np.empty((n, 3))
    d[:, op.axis] = cos_t * (1.0 if op.side else -1.0)
    u, v = PLANE_AXES[op.axis]
    d[:, u] = sin_t * np.cos(phi)
    d[:, v] = sin_t * np.sin(phi)
    return d


def layered_hits(vis: Visibility, origins: np.ndarray, directions: np.ndarray,
                 t_max: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """What each ray meets, up to and including the first opaque polygon.

    The first opaque polygon comes from a scene of the opaque polygons
    alone, so a ray that grazes the edge where glass meets a wall stops at
    the wall: stepping on through the glass could not slip past it. The
    transparent polygons (glass) nearer than that are then peeled off their
    own scene one layer at a time.
    origins, directions : (n, 3) float, local frame
    Returns (ray (k,) int, polygon (k,) int) pairs; misses are left out.
    """
    opaque, clear = vis.scenes()
    step = vis.geo.tol * 10
    n = len(origins)
    if t_max is None:
        wall, wall_t = opaque.closest(origins, directions)
    else:
        hits = opaque.intersect(origins, directions, t_max)
        wall, wall_t = hits.polygon, hits.t
    hit = wall >= 0
    rays_out, found = [np.flatnonzero(hit)], [wall[hit]]
    if clear is not None and n:
        # Glass strictly before the wall (or before t_max)
        limit = np.minimum(wall_t, T_FAR if t_max is None else t_max) - step
        ray = np.flatnonzero(limit > 0)
        o, d, limit = origins[ray], directions[ray], limit[ray]
        for _ in range(MAX_LAYERS):
            if not len(o):
                break
            hits = clear.intersect(o, d, limit)
            on = hits.polygon >= 0
            rays_out.append(ray[on])
            found.append(hits.polygon[on])
            t = hits.t[on]
            o = o[on] + d[on] * (t + step)[:, None]
            d, ray, limit = d[on], ray[on], limit[on] - t - step
            keep = limit > 0
            o, d, ray, limit = o[keep], d[keep], ray[keep], limit[keep]
    return np.concatenate(rays_out).astype(np.int64), np.concatenate(found).astype(np.int64)


def first_hits(vis: Visibility, origins: np.ndarray, directions: np.ndarray,
               t_max: np.ndarray | float | None = None) -> np.ndarray:
    """(k,) int polygons that rays meet, through glass up to the first opaque one."""
    return layered_hits(vis, origins, directions, t_max)[1]


def sampled(vis: Visibility, c: int, budget: int, rng: np.random.Generator,
            patience: int = 2) -> tuple[np.ndarray, dict]:
    """PVS of cell c by rays from its portals, and its statistics {"rays", "rounds"}.

    Adaptive: the first round spends an eighth of the budget over the
    portals by area; each round doubles a portal's quota, and a portal
    retires after `patience` rounds in a row without a polygon not seen
    before, or when `budget` rays are spent. Sealed cells cast no rays.
    """
    seen = np.zeros(len(vis.geo.vertices), dtype=bool)
    seen[vis.members[c]] = True
    ops = vis.portals[c]
    rays = rounds = 0
    if ops and budget > 0:
        area = np.array([op.region.area for op in ops])
        quota = np.maximum(16, np.round(budget / 8 * area / area.sum())).astype(np.int64)
        idle = np.zeros(len(ops), dtype=np.int64)
        while rays < budget and np.any(idle < patience):
            rounds += 1
            want = np.where(idle < patience, quota, 0)
            left = budget - rays
            if want.sum() > left:
                want = np.floor(want * left / want.sum()).astype(np.int64)
            if want.sum() == 0:
                break
            for k in np.flatnonzero(want):
                op = ops[k]
                n = int(want[k])
                origins = portal_points(vis, op, n, rng) - op.outward * vis.geo.tol
                hit = first_hits(vis, origins, outward_directions(op, n, rng))
                rays += n
                fresh = hit[~seen[hit]]
                seen[fresh] = True
                idle[k] = 0 if len(fresh) else idle[k] + 1
            quota = quota * 2
    return np.flatnonzero(seen).astype(np.int64), {"rays": rays, "rounds": rounds}


def hybrid(vis: Visibility, c: int, budget: int, rng: np.random.Generator,
           per_candidate: int = 64) -> tuple[np.ndarray, dict]:
    """Sampling, then rays aimed at every conservative candidate it missed.

    Each candidate polygon gets `per_candidate` rays from points on the
    cell's portals to points on the polygon; whatever they meet first is
    visible. The result lies between the sampled and the conservative PVS.
    """
    pvs, stats = sampled(vis, c, budget, rng)
    candidates, cstats = conservative(vis, c)
    seen = np.zeros(len(vis.geo.vertices), dtype=bool)
    seen[pvs] = True
    missing = candidates[~seen[candidates]]
    ops = vis.portals[c]
    aimed = 0
    if ops and len(missing):
        area = np.array([op.region.area for op in ops])
        share = np.maximum(1, np.round(per_candidate * area / area.sum())).astype(np.int64)
        verts = vis.geo.vertices
        sizes = np.array([len(verts[i]) for i in missing])
        origins, aims = [], []
        for op, n in zip(ops, share):
            n = int(n)
            # n rays from this portal to each candidate, all cast at once; the
            # stratified portal points are shuffled among the candidates
            o = portal_points(vis, op, n * len(missing), rng)
            o = o[rng.permutation(len(o))] - op.outward * vis.geo.tol
            target = np.empty_like(o)
            for k in np.unique(sizes):
                at = np.flatnonzero(sizes == k)
                corners = np.stack([verts[missing[j]] for j in at])          # (g, k, 3)
                weights = rng.dirichlet(np.ones(k), (len(at), n))           # (g, n, k)
                rows = (at[:, None] * n + np.arange(n)[None, :]).ravel()
                target[rows] = np.einsum("gnk,gkd->gnd", weights, corners).reshape(-1, 3)
            origins.append(o)
            aims.append(target - o)
        origins, aims = np.concatenate(origins), np.concatenate(aims)
        seen[first_hits(vis, origins, aims, 1.0 + 1e-6)] = True
        aimed = len(origins)
    stats.update(cstats, aimed_rays=aimed)
    return np.flatnonzero(seen).astype(np.int64), stats
