"""The ray engine: closest-hit and occlusion queries against a model's polygons.

Embree (through embreex) does the casting; `intersect_reference` is the plain
numpy version that tests compare it with. Embree works in single precision,
so the scene is moved to its own centre before it is built: a model 10^6
units from the origin is cast in coordinates of its own size, and rays are
moved the same way. Hit distances come back in double precision as measured
in the local frame.

Polygons are triangulated (fan for convex, earcut for concave) and every
triangle remembers the polygon it came from, so a hit reports a polygon id.

Large batches are cast on every core the process may use (`threads`; the
WALK_THREADS environment variable or set_threads sets it): the rays are cut
into runs of CHUNK at fixed places, each run is one Embree query on a thread
of its own, and the answers are joined in the rays' order. Each ray's answer
does not depend on which thread cast it, so the result is the same bytes
for any number of threads.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from formats.area import newell_normal
from walklib.geom.triangulate import triangulate

T_INF = 1e30
CHUNK = 1 << 16       # rays a thread casts at a time


def _default_threads() -> int:
    env = os.environ.get("WALK_THREADS", "")
    if env.strip().isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


_THREADS = {"n": _default_threads(), "pool": None}


def threads() -> int:
    """Threads a large batch of rays is cast on."""
    return _THREADS["n"]


def set_threads(n: int) -> None:
    """Cast large batches on n threads (1: in the calling thread alone)."""
    if n < 1:
        raise ValueError("threads must be at least 1")
    if n != _THREADS["n"] and _THREADS["pool"] is not None:
        _THREADS["pool"].shutdown(wait=True)
        _THREADS["pool"] = None
    _THREADS["n"] = int(n)


def _forget_pool() -> None:
    """A forked child has none of its parent's threads: it starts a pool of its own."""
    _THREADS["pool"] = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _pool() -> ThreadPoolExecutor:
    if _THREADS["pool"] is None:
        _THREADS["pool"] = ThreadPoolExecutor(_THREADS["n"], thread_name_prefix="rays")
    return _THREADS["pool"]


def _chunked(n: int, query):
    """query(a, b) over [0, n) in runs of CHUNK, on the pool's threads where it pays;
    the answers in order."""
    if _THREADS["n"] <= 1 or n <= CHUNK:
        return [query(0, n)]
    bounds = [(a, min(n, a + CHUNK)) for a in range(0, n, CHUNK)]
    return list(_pool().map(lambda ab: query(*ab), bounds))


@dataclass
class Hits:
    """Closest hits of n rays.

    polygon : (n,) int, the polygon hit, -1 for a miss
    t       : (n,) float, distance along the (unit or not) direction, inf on a miss
    front   : (n,) bool, the ray met the polygon's front side (against its normal)
    """

    polygon: np.ndarray
    t: np.ndarray
    front: np.ndarray


# A polygon whose every corner turns its normal's way by more than this share of
# its sharpest turn is convex beyond doubt: fanned without triangulate's own test
CLEARLY_CONVEX = 1e-6


def triangles_of(polygons) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a list of (id, (k, 3) vertices): ((m, 3, 3) float, (m,) ids).

    Each polygon's triangles are `triangulate`'s, in the polygons' order. The
    polygons of one vertex count are looked at together: those clearly convex
    (every corner turning the Newell normal's way by more than CLEARLY_CONVEX
    of the largest turn, where triangulate's test also finds them convex) get
    its fan from vertex 0 at once, the others go through triangulate itself.
    """
    items = [(pid, np.asarray(v, dtype=np.float64)) for pid, v in polygons]
    fans: dict[int, np.ndarray] = {}
    convex = np.zeros(len(items), dtype=bool)
    by_size: dict[int, list[int]] = {}
    for k, (_, v) in enumerate(items):
        by_size.setdefault(len(v), []).append(k)
    for n, members in by_size.items():
        if n < 4:
            continue
        v = np.stack([items[k][1] for k in members])
        edges = np.roll(v, -1, axis=1) - v
        turns = np.einsum("mnc,mc->mn", np.cross(np.roll(edges, 1, axis=1), edges),
                          newell_normal(v))
        scale = np.abs(turns).max(axis=1)
        clear = (turns > CLEARLY_CONVEX * scale[:, None]).all(axis=1) & (scale > 0.0)
        convex[np.asarray(members)[clear]] = True
        i = np.arange(1, n - 1)
        fans[n] = np.stack([np.zeros(n - 2, dtype=np.int64), i, i + 1], axis=1)
    tris = []
    owner = []
    for k, (pid, v) in enumerate(items):
        idx = fans[len(v)] if convex[k] else triangulate(v)
        if len(idx):
            tris.append(v[idx])
            owner.append(np.full(len(idx), pid, dtype=np.int64))
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(tris), np.concatenate(owner)


class RayScene:
    """An Embree scene of triangles, each tagged with its polygon id.

    triangles : (m, 3, 3) float, world coordinates
    owner     : (m,) int, polygon id of each triangle
    normals   : (m, 3) float, unit geometric normal of each triangle's polygon
    """

    def __init__(self, triangles: np.ndarray, owner: np.ndarray):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.triangles = np.asarray(triangles, dtype=np.float64)
        self.owner = np.asarray(owner, dtype=np.int64)
        if len(self.triangles):
            pts = self.triangles.reshape(-1, 3)
            self.origin = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        else:
            self.origin = np.zeros(3)
        n = np.cross(self.triangles[:, 1] - self.triangles[:, 0],
                     self.triangles[:, 2] - self.triangles[:, 0]) if len(self.triangles) \
            else np.zeros((0, 3))
        length = np.linalg.norm(n, axis=1, keepdims=True)
        self.normals = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        # owner with a trailing -1, so that owner_or_miss[primID] is -1 on a miss
        self._owner_or_miss = np.append(self.owner, -1)
        self._scene = rtcore_scene.EmbreeScene()
        self._empty = len(self.triangles) == 0
        if not self._empty:
            local = (self.triangles - self.origin).astype(np.float32)
            TriangleMesh(self._scene, local)

    @classmethod
    def from_polygons(cls, polygons) -> "RayScene":
        """From (id, (k, 3) vertices) pairs, e.g. ((p.id, p.vertices) for p in pf.polygons)."""
        return cls(*triangles_of(polygons))

    def _local(self, origins, directions):
        o = (np.asarray(origins, dtype=np.float64) - self.origin).astype(np.float32)
        d = np.asarray(directions, dtype=np.float32)
        return np.ascontiguousarray(o), np.ascontiguousarray(d)

    def intersect(self, origins: np.ndarray, directions: np.ndarray,
                  t_max: np.ndarray | float | None = None) -> Hits:
        """Closest hit of each ray origin + t * direction, 0 < t < t_max.

        origins, directions : (n, 3) float; t_max : scalar or (n,) float
        """
        n = len(origins)
        if self._empty or n == 0:
            return Hits(np.full(n, -1, dtype=np.int64), np.full(n, np.inf), np.zeros(n, bool))
        o, d = self._local(origins, directions)
        dists = None
        if t_max is not None:
            dists = np.ascontiguousarray(np.broadcast_to(np.asarray(t_max, dtype=np.float32),
                                                         (n,)).copy())
        res = self._scene.run(o, d, dists=dists, output=1)
        prim = res["primID"].astype(np.int64)
        hit = prim >= 0
        poly = np.where(hit, self.owner[np.maximum(prim, 0)], -1)
        t = np.where(hit, res["tfar"].astype(np.float64), np.inf)
        front = np.zeros(n, dtype=bool)
        front[hit] = np.einsum("ij,ij->i", self.normals[prim[hit]],
                               np.asarray(directions, dtype=np.float64)[hit]) < 0
        return Hits(poly, t, front)

    def closest(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The lean form of intersect for bulk casting: (polygon (n,) int, t (n,) float).

        No side test and no t_max: a miss has polygon -1 and t inf.
        """
        n = len(origins)
        if self._empty or n == 0:
            return np.full(n, -1, dtype=np.int64), np.full(n, np.inf)
        origins = np.asarray(origins)
        directions = np.asarray(directions)

        def query(a, b):
            o, d = self._local(origins[a:b], directions[a:b])
            res = self._scene.run(o, d, output=1)
            prim = res["primID"]
            t = res["tfar"].astype(np.float64)
            t[prim < 0] = np.inf
            return self._owner_or_miss[prim], t

        parts = _chunked(n, query)
        if len(parts) == 1:
            return parts[0]
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def occluded(self, origins: np.ndarray, directions: np.ndarray,
                 t_max: np.ndarray | float) -> np.ndarray:
        """(n,) bool: something lies on origin + t * direction for 0 < t < t_max."""
        n = len(origins)
        if self._empty or n == 0:
            return np.zeros(n, dtype=bool)
        origins = np.asarray(origins)
        directions = np.asarray(directions)
        t_all = np.broadcast_to(np.asarray(t_max, dtype=np.float32), (n,))

        def query(a, b):
            o, d = self._local(origins[a:b], directions[a:b])
            dists = np.ascontiguousarray(t_all[a:b].copy())
            return np.asarray(self._scene.run(o, d, dists=dists, query="OCCLUDED")) >= 0

        return np.concatenate(_chunked(n, query))


def intersect_reference(triangles: np.ndarray, owner: np.ndarray, origins: np.ndarray,
                        directions: np.ndarray, t_max: float = T_INF,
                        eps: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force closest hits (Moller-Trumbore, double precision).

    Returns (polygon (n,) int with -1 for a miss, t (n,) float with inf).
    For tests and small scenes only: O(n m) memory in blocks.
    """
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    best_t = np.full(len(o), np.inf)
    best = np.full(len(o), -1, dtype=np.int64)
    v0, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    for start in range(0, len(o), 256):
        ob, db = o[start:start + 256, None, :], d[start:start + 256, None, :]
        p = np.cross(db, e2[None])
        det = np.einsum("rmk,mk->rm", p, e1)
        ok = np.abs(det) > eps
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
        s = ob - v0[None]
        u = np.einsum("rmk,rmk->rm", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("rmk,rmk->rm", np.broadcast_to(db, q.shape), q) * inv
        t = np.einsum("rmk,mk->rm", q, e2) * inv
        good = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < t_max)
        t = np.where(good, t, np.inf)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(len(j)), j]
        hit = np.isfinite(tj)
        best_t[start:start + 256] = tj
        best[start:start + 256] = np.where(hit, owner[j], -1)
    return best, best_t
