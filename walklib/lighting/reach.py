"""Which emitters a point can see: the cells' potentially visible sets.

The direct light at a gather point (walklib/lighting/gather.py) is a sum over
the emitting patch sides, each with its exact unoccluded form factor: on a
building of many rooms its cost is points x emitters, nearly all of it spent
on lamps behind walls. The conservative PVS of the cell holding a point
(schemas/cell.md, `cells` without --method) lists every polygon that can be
seen from anywhere in that cell, checked by pvscheck to miss no pixel, so an
emitter whose polygon is not in it cannot light the point directly: leaving
it out changes the time, not the light. Each point then weighs only the
emitters its cell can see, and its shadow rays go to them alone (the same
estimator over fewer terms, all of them ones that can be non-zero).

A point is placed in a cell by its box (in the partition's frame), after it
has been lifted off its surface as the shadow rays leave it; a point in no
cell (beyond the partition's box: the outside of the outer walls) keeps
every emitter. The cell file must be whole (not a shard) and of the same
.poly (the stages' provenance check refuses another model's), and its PVS
conservative for culling to be exact: a sampled PVS can miss an emitter, so
`usable` says whether to cull at all.
"""
from __future__ import annotations

import numba
import numpy as np

from formats import cell, poly


class ReachError(ValueError):
    """The cell file cannot stand for this model's visibility (one line)."""


class Reach:
    """The cells' boxes and PVSs, for culling the emitters a point cannot see.

    boxes : (c, 2, 3) float, in the partition's frame
    frame : (3, 3) rotation or None
    pvs   : CSR over the cells of the .poly's polygon indices (their positions
            in the .poly, not ids) each cell can see, its own polygons included
    """

    def __init__(self, cf: cell.CellFile, pf: poly.PolyFile):
        if cf.shard is not None:
            raise ReachError(f"it is a shard (cells {cf.shard[0]} to {cf.shard[1]}): give the "
                             "merged .cell (cells --merge)")
        if cf.n_polygons != len(pf.polygons):
            raise ReachError(f"it was made from a model of {cf.n_polygons} polygons, not this "
                             f".poly's {len(pf.polygons)}")
        self.method = cf.method
        index_of = {p.id: k for k, p in enumerate(pf.polygons)}
        self.frame = cf.frame
        self.boxes = np.array([c.box for c in cf.cells], dtype=np.float64).reshape(-1, 2, 3)
        lists = []
        for c in cf.cells:
            ids = np.union1d(np.asarray(c.pvs, np.int64), np.asarray(c.polygons, np.int64))
            lists.append(np.fromiter((index_of[int(i)] for i in ids), np.int64, len(ids)))
        self.pvs_ptr = np.concatenate([[0], np.cumsum([len(x) for x in lists])]).astype(np.int64)
        self.pvs_idx = (np.concatenate(lists) if lists else np.zeros(0, np.int64))
        self.n_polygons = len(pf.polygons)
        self._grid = _Grid(self.boxes)

    def locate(self, points: np.ndarray) -> np.ndarray:
        """(g,) int: the cell (its index in the file) holding each world point, -1 for none."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.frame is not None:
            p = p @ np.asarray(self.frame).T
        return self._grid.locate(p)

    def emitters(self, emitter_polygon: np.ndarray) -> "Culling":
        """The culling of a set of emitting sides: (e,) int, each one's polygon index."""
        return Culling(self, np.asarray(emitter_polygon, np.int64))


class Culling:
    """A Reach bound to a set of emitting sides, indexed by polygon once."""

    def __init__(self, reach: Reach, emitter_polygon: np.ndarray):
        self.reach = reach
        self.e = len(emitter_polygon)
        # Emitting sides by polygon, as a CSR over the polygons
        self.order = np.argsort(emitter_polygon, kind="stable").astype(np.int64)
        self.by_poly = np.concatenate([[0], np.cumsum(np.bincount(
            emitter_polygon, minlength=reach.n_polygons))]).astype(np.int64)

    def candidates(self, origins: np.ndarray):
        """The emitters each point may see, for gather._nee_kernel.

        origins : (g, 3) world points (already lifted off their surface)
        Returns group (g,) int and the CSR ptr (groups + 1,), idx: group q's
        emitters are idx[ptr[q]:ptr[q + 1]], ascending; points in no cell, if
        any, make the first group, which holds every emitter.
        """
        r = self.reach
        used, group = np.unique(r.locate(origins), return_inverse=True)
        ptr, idx = _cell_emitters(used, r.pvs_ptr, r.pvs_idx, self.by_poly, self.order, self.e)
        return group.astype(np.int64), ptr, idx


def everything(g: int, e: int):
    """group, ptr, idx in Reach.candidates' terms where every point may see every emitter."""
    return (np.zeros(g, np.int64), np.array([0, e], np.int64), np.arange(e, dtype=np.int64))


@numba.njit(cache=True)
def _cell_emitters(used, pvs_ptr, pvs_idx, by_poly, order, e):
    """CSR of the emitting sides in the PVS of each used cell (-1: every emitter)."""
    total = 0
    for q in range(len(used)):
        c = used[q]
        if c < 0:
            total += e
            continue
        for a in range(pvs_ptr[c], pvs_ptr[c + 1]):
            p = pvs_idx[a]
            total += by_poly[p + 1] - by_poly[p]
    ptr = np.zeros(len(used) + 1, np.int64)
    idx = np.empty(total, np.int64)
    fill = 0
    for q in range(len(used)):
        c = used[q]
        start = fill
        if c < 0:
            for j in range(e):
                idx[fill] = j
                fill += 1
        else:
            for a in range(pvs_ptr[c], pvs_ptr[c + 1]):
                p = pvs_idx[a]
                for b in range(by_poly[p], by_poly[p + 1]):
                    idx[fill] = order[b]
                    fill += 1
            idx[start:fill] = np.sort(idx[start:fill])
        ptr[q + 1] = fill
    return ptr, idx


class _Grid:
    """A uniform grid over the cells' boxes for placing points in them."""

    def __init__(self, boxes: np.ndarray):
        self.boxes = boxes
        if not len(boxes):
            self.lo = np.zeros(3)
            self.step = np.ones(3)
            self.shape = np.ones(3, np.int64)
            self.ptr = np.zeros(2, np.int64)
            self.idx = np.zeros(0, np.int64)
            return
        lo, hi = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
        extent = np.maximum(hi - lo, 1e-300)
        # About four bins a cell, at most 128 a side
        side = (np.prod(extent) / (4.0 * len(boxes))) ** (1.0 / 3.0)
        shape = np.clip(np.ceil(extent / max(side, 1e-300)), 1, 128).astype(np.int64)
        self.lo, self.step, self.shape = lo, extent / shape, shape
        first = np.clip(np.floor((boxes[:, 0] - lo) / self.step), 0, shape - 1).astype(np.int64)
        last = np.clip(np.floor((boxes[:, 1] - lo) / self.step), 0, shape - 1).astype(np.int64)
        self.ptr, self.idx = _bin_boxes(first, last, shape)

    def locate(self, p: np.ndarray) -> np.ndarray:
        if not len(self.boxes):
            return np.full(len(p), -1, np.int64)
        return _locate(p, self.boxes, self.lo, self.step, self.shape, self.ptr, self.idx)


@numba.njit(cache=True)
def _bin_boxes(first, last, shape):
    nb = shape[0] * shape[1] * shape[2]
    count = np.zeros(nb + 1, np.int64)
    for c in range(len(first)):
        for x in range(first[c, 0], last[c, 0] + 1):
            for y in range(first[c, 1], last[c, 1] + 1):
                for z in range(first[c, 2], last[c, 2] + 1):
                    count[(x * shape[1] + y) * shape[2] + z + 1] += 1
    for b in range(nb):
        count[b + 1] += count[b]
    idx = np.empty(count[nb], np.int64)
    fill = count[:-1].copy()
    for c in range(len(first)):
        for x in range(first[c, 0], last[c, 0] + 1):
            for y in range(first[c, 1], last[c, 1] + 1):
                for z in range(first[c, 2], last[c, 2] + 1):
                    b = (x * shape[1] + y) * shape[2] + z
                    idx[fill[b]] = c
                    fill[b] += 1
    return count, idx


@numba.njit(cache=True)
def _locate(p, boxes, lo, step, shape, ptr, idx):
    """The first box (in file order) whose closed extent holds each point, -1 for none."""
    out = np.full(len(p), -1, np.int64)
    for i in range(len(p)):
        b = 0
        outside = False
        for a in range(3):
            k = int(np.floor((p[i, a] - lo[a]) / step[a]))
            if k < 0 or k >= shape[a]:
                # On the grid's far face a point still belongs to its last bin
                if k == shape[a] and p[i, a] <= lo[a] + step[a] * shape[a]:
                    k = shape[a] - 1
                else:
                    outside = True
                    break
            b = b * shape[a] + k
        if outside:
            continue
        best = -1
        for a in range(ptr[b], ptr[b + 1]):
            c = idx[a]
            if (boxes[c, 0, 0] <= p[i, 0] <= boxes[c, 1, 0]
                    and boxes[c, 0, 1] <= p[i, 1] <= boxes[c, 1, 1]
                    and boxes[c, 0, 2] <= p[i, 2] <= boxes[c, 1, 2]):
                if best < 0 or c < best:
                    best = c
        out[i] = best
    return out
