"""Face cleaning: raw CAD faces -> planar simple polygons.

A raw face is `(n, 3) float` vertices in the order the CAD file gives them.
Cleaning, in this order:

1. repeated vertices: a vertex closer than `tol` to the previous kept one
   (cyclically) is dropped;
2. collinear vertices: a vertex closer than `tol` to the line through its
   neighbours is dropped (repeated until none is left);
3. fewer than 3 vertices, or area below `tol` x diameter: zero-area, dropped;
4. non-planar (a vertex farther than `planarity` x diameter from the
   best-fit plane): a quad splits into two triangles along the flatter
   diagonal, an n-gon is ear-clipped (walklib.geom.triangulate) in its
   best-fit plane;
5. self-intersecting (a bow-tie): split into simple pieces (shapely), each
   facing the way the original boundary winds around it.

Planar simple polygons, concave ones included, are kept whole with their
original vertices. `tol` is a length in model units (dxf2poly derives it
from the model's extent); `diameter` is a face's bounding-box diagonal.

`clean_face` is the plain reference for one face; `clean_face_groups` does
the same for many faces held by vertex count ((m, k, 3) arrays, as dxf2poly
holds them), with the common cases (sound convex planar faces of any size,
sound non-planar quads) decided in numpy per face size and the rest passed
to `clean_face`; `clean_faces` takes and gives lists of faces.
"""
from __future__ import annotations

import numpy as np

from walklib.geom.polygon import (PlaneFrame, newell_normal, newell_normals, polygon_area,
                                  polygon_areas)
from walklib.geom.triangulate import convex_faces, ear_clip

KEPT = "kept"
REPEATED = "repeated vertices removed"
COLLINEAR = "collinear vertices removed"
ZERO_AREA = "zero-area faces dropped"
NON_PLANAR = "non-planar faces split"
SELF_INTERSECTING = "self-intersecting faces split"


def _drop_repeats(v: np.ndarray, tol: float) -> np.ndarray:
    keep = [0]
    for i in range(1, len(v)):
        if np.linalg.norm(v[i] - v[keep[-1]]) > tol:
            keep.append(i)
    while len(keep) > 1 and np.linalg.norm(v[keep[-1]] - v[keep[0]]) <= tol:
        keep.pop()
    return v[keep]


def _drop_collinear(v: np.ndarray, tol: float) -> np.ndarray:
    while len(v) >= 3:
        p_prev, p_next = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
        chord = np.linalg.norm(p_next - p_prev, axis=1)
        cross = np.linalg.norm(np.cross(v - p_prev, p_next - p_prev), axis=1)
        flat = (cross <= tol * chord) | (chord <= tol)
        if not flat.any():
            break
        v = _drop_repeats(np.delete(v, int(np.argmax(flat)), axis=0), tol)
    return v


def _plane(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid and best-fit plane basis (u, v, n) of (k, 3) points.

    n is the Newell normal when the polygon has area, else the least-squares
    plane normal; (u, v, n) is right-handed, the turned
    `PlaneFrame.about_normal` at the centroid.
    """
    centroid = v.mean(axis=0)
    n = newell_normal(v - centroid)
    length = np.linalg.norm(n)
    if length > 0.0:
        n = n / length
    else:
        n = np.linalg.svd(v - centroid)[2][2]
    frame = PlaneFrame.about_normal(centroid, n, turned=True)
    return centroid, np.array([frame.u, frame.w, n]), n


def is_simple_2d(p: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the (k, 2) ring properly cross.

    All edge pairs are tested at once in numpy, a block of rows at a time
    (O(k^2) work, O(k) memory per row); convex rings never get here.
    """
    k = len(p)
    a = np.asarray(p, dtype=np.float64)
    d = np.roll(a, -1, axis=0) - a                           # edge i: a[i] -> a[i] + d[i]
    b = a + d
    idx = np.arange(k)
    for lo in range(0, k, 512):
        rows = slice(lo, min(k, lo + 512))
        # orient(a_i, b_i, q) for q the ends of every edge j
        def orient(q):
            return (d[rows, None, 0] * (q[None, :, 1] - a[rows, None, 1])
                    - d[rows, None, 1] * (q[None, :, 0] - a[rows, None, 0]))
        def orient_t(q):   # orient(a_j, b_j, q_i)
            return (d[None, :, 0] * (q[rows, None, 1] - a[None, :, 1])
                    - d[None, :, 1] * (q[rows, None, 0] - a[None, :, 0]))
        crosses = (orient(a) * orient(b) < 0) & (orient_t(a) * orient_t(b) < 0)
        gap = np.abs(idx[rows, None] - idx[None, :])
        crosses &= (gap > 1) & (gap < k - 1)
        if crosses.any():
            return False
    return True


def _winding(p: np.ndarray, q: np.ndarray) -> int:
    """Winding number of the (k, 2) ring p around point q."""
    w = 0
    for i in range(len(p)):
        a, b = p[i], p[(i + 1) % len(p)]
        cross = (b[0] - a[0]) * (q[1] - a[1]) - (q[0] - a[0]) * (b[1] - a[1])
        if a[1] <= q[1] < b[1] and cross > 0:
            w += 1
        elif b[1] <= q[1] < a[1] and cross < 0:
            w -= 1
    return w


def _split_self_intersecting(v: np.ndarray, centroid, basis, tol) -> list[np.ndarray]:
    """Simple pieces of a self-intersecting planar ring, each oriented by its winding."""
    import shapely
    from shapely.geometry import Polygon as ShapelyPolygon

    ring = (v - centroid) @ basis[:2].T
    pieces = []
    shapes = shapely.make_valid(ShapelyPolygon(ring))
    for shape in getattr(shapes, "geoms", [shapes]):
        if shape.geom_type != "Polygon" or shape.area <= 0.0:
            continue
        coords = np.asarray(shape.exterior.coords)[:-1]
        inside = np.asarray(shape.representative_point().coords[0])
        w = _winding(ring, inside)
        if w == 0:
            continue
        x, y = coords[:, 0], coords[:, 1]
        ccw = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) > 0.0
        if ccw != (w > 0):
            coords = coords[::-1]
        piece = centroid + coords @ basis[:2]
        pieces.append(piece)
    return pieces


def _split_non_planar(v: np.ndarray, centroid, basis) -> list[np.ndarray]:
    if len(v) == 4:
        # Quad: cut along the diagonal whose two triangles bend least
        def bend(a, b, c, d):
            n1 = np.cross(b - a, c - a)
            n2 = np.cross(c - a, d - a)
            return float(np.dot(n1, n2) / (np.linalg.norm(n1) * np.linalg.norm(n2) or 1.0))
        if bend(v[0], v[1], v[2], v[3]) >= bend(v[1], v[2], v[3], v[0]):
            return [v[[0, 1, 2]], v[[0, 2, 3]]]
        return [v[[1, 2, 3]], v[[1, 3, 0]]]
    # n-gon: ear-cut triangulation in the best-fit plane
    ring = (v - centroid) @ basis[:2].T
    triangles = []
    for t in ear_clip(ring):
        tri = v[np.sort(t)]          # keep the face's own cyclic order
        triangles.append(tri)
    return triangles


def clean_face(v: np.ndarray, tol: float, planarity: float) -> tuple[list[np.ndarray], list[str]]:
    """Planar simple pieces of one raw face and what was done to it.

    v : (n, 3) float. Returns (pieces, kinds): pieces are (k, 3) float
    polygons (empty when dropped), kinds the cleaning steps that applied.
    """
    kinds = []
    # Drop repeated and collinear vertices
    w = _drop_repeats(v, tol)
    if len(w) < len(v):
        kinds.append(REPEATED)
    k = len(w)
    w = _drop_collinear(w, tol)
    if len(w) < k:
        kinds.append(COLLINEAR)
    if len(w) < 3:
        return [], kinds + [ZERO_AREA]
    diameter = float(np.linalg.norm(w.max(axis=0) - w.min(axis=0)))
    centroid, basis, n = _plane(w)
    # Split faces that are not flat
    if len(w) > 3 and np.abs((w - centroid) @ n).max() > planarity * diameter:
        pieces = [p for p in _split_non_planar(w, centroid, basis)
                  if polygon_area(p) > tol * diameter]
        return pieces, kinds + [NON_PLANAR]
    # Split self-intersecting faces into simple pieces
    if len(w) > 3 and not is_simple_2d((w - centroid) @ basis[:2].T):
        pieces = [p for p in _split_self_intersecting(w, centroid, basis, tol)
                  if polygon_area(p) > tol * diameter]
        return pieces, kinds + [SELF_INTERSECTING]
    if polygon_area(w) <= tol * diameter:
        return [], kinds + [ZERO_AREA]
    return [w], kinds or [KEPT]


def _batch_measures(v: np.ndarray, tol: float, planarity: float):
    """What `clean_face` would decide for (m, k, 3) faces of one size k, in bulk.

    A face is sound with no repeated or collinear vertex and a non-zero
    Newell normal. Returns (keep, warped, diameter), each (m,): keep marks
    sound faces that are planar, convex and of non-zero area (kept whole
    by `clean_face`), warped sound faces that are not planar (split by
    `clean_face`); diameter is the bounding-box diagonal.
    """
    edges = np.roll(v, -1, axis=1) - v                       # (m, k, 3), edge i: v[i] -> v[i+1]
    edge_len = np.linalg.norm(edges, axis=2)
    chord = np.linalg.norm(np.roll(v, -1, axis=1) - np.roll(v, 1, axis=1), axis=2)
    corner = np.cross(np.roll(edges, 1, axis=1), edges)      # at each vertex
    corner_len = np.linalg.norm(corner, axis=2)
    centred = v - v.mean(axis=1, keepdims=True)
    normal = newell_normal(centred)                          # (m, 3)
    normal_len = np.linalg.norm(normal, axis=1)
    diameter = np.linalg.norm(v.max(axis=1) - v.min(axis=1), axis=1)
    sound = ((edge_len > tol).all(axis=1) & (chord > tol).all(axis=1)
             & (corner_len > tol * chord).all(axis=1) & (normal_len > 0.0))
    unit = normal / np.where(normal_len > 0.0, normal_len, 1.0)[:, None]
    planar = np.abs(np.einsum("mkj,mj->mk", centred, unit)).max(axis=1) <= planarity * diameter
    # Convex: every corner turns the way of the normal, once around in all
    convex = convex_faces(v, unit, strict=True)
    keep = sound & planar & convex & (0.5 * normal_len > tol * diameter)
    return keep, sound & ~planar, diameter


def _batch_split_quads(v: np.ndarray, tol: float, diameter: np.ndarray):
    """`_split_non_planar` for (m, 4, 3) quads: two (m, 3, 3) triangles and keep flags.

    Returns (first, second, keep_first, keep_second); a triangle is kept
    when its area exceeds tol x the quad's diameter, as in `clean_face`.
    """
    def bend(a, b, c, d):
        n1 = np.cross(b - a, c - a)
        n2 = np.cross(c - a, d - a)
        scale = np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1)
        return np.einsum("mj,mj->m", n1, n2) / np.where(scale != 0.0, scale, 1.0)
    p0, p1, p2, p3 = v[:, 0], v[:, 1], v[:, 2], v[:, 3]
    along_02 = (bend(p0, p1, p2, p3) >= bend(p1, p2, p3, p0))[:, None, None]
    first = np.where(along_02, v[:, [0, 1, 2]], v[:, [1, 2, 3]])
    second = np.where(along_02, v[:, [0, 2, 3]], v[:, [1, 3, 0]])

    return (first, second, polygon_areas(first) > tol * diameter,
            polygon_areas(second) > tol * diameter)


class Pieces:
    """Polygons of many sizes held as one (m, k, 3) array per vertex count k.

    groups : k -> (face, part, vertices): for each row, the number of the
    raw face it comes from and its place among that face's pieces, rows in
    (face, part) order. `order` is every piece's place in the whole
    (face, part) order, per group.
    """

    def __init__(self, groups: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]):
        self.groups = groups
        self.count = sum(len(g[0]) for g in groups.values())
        keys = [g[0].astype(np.int64) for g in groups.values()]
        parts = [g[1].astype(np.int64) for g in groups.values()]
        if self.count:
            key = np.concatenate(keys) * (int(np.concatenate(parts).max()) + 1) \
                + np.concatenate(parts)
            rank = np.empty(self.count, dtype=np.int64)
            rank[np.argsort(key, kind="stable")] = np.arange(self.count)
        else:
            rank = np.zeros(0, dtype=np.int64)
        self.order: dict[int, np.ndarray] = {}
        start = 0
        for k, g in groups.items():
            self.order[k] = rank[start:start + len(g[0])]
            start += len(g[0])

    def faces(self) -> list[list[np.ndarray]]:
        """The pieces of each face (faces numbered 0 to the largest seen)."""
        n = 1 + max((int(g[0].max()) for g in self.groups.values() if len(g[0])), default=-1)
        out: list[list] = [[] for _ in range(n)]
        every = [t for face, part, v in self.groups.values()
                 for t in zip(face.tolist(), part.tolist(), v)]
        for f, _p, piece in sorted(every, key=lambda t: (t[0], t[1])):
            out[f].append(piece)
        return out


def clean_face_groups(groups: dict[int, tuple[np.ndarray, np.ndarray]], tol: float,
                      planarity: float) -> tuple[Pieces, dict[str, int]]:
    """`clean_face` for faces held by vertex count: k -> (face numbers, (m, k, 3)).

    Faces of one size are decided together in numpy: sound planar convex
    faces are kept as they are and sound non-planar quads split in bulk;
    only the rest (repeated or collinear vertices, concave or
    self-intersecting outlines, non-planar n-gons) go through `clean_face`.
    Returns the pieces (a face's in the order clean_face gives them) and
    the counts by kind.
    """
    counts: dict[str, int] = {}
    parts: dict[int, tuple[list, list, list]] = {}

    def add(k, face, part, v):
        g = parts.setdefault(k, ([], [], []))
        g[0].append(face)
        g[1].append(part)
        g[2].append(v)

    for k, (index, v) in groups.items():
        index = np.asarray(index, dtype=np.int64)
        done = np.zeros(len(index), dtype=bool)
        if k >= 3 and len(index):
            keep, warped, diameter = _batch_measures(v, tol, planarity)
            # Keep sound planar convex faces whole
            add(k, index[keep], np.zeros(int(keep.sum()), dtype=np.int64), v[keep])
            done |= keep
            # Split sound non-planar quads along the flatter diagonal
            split = np.flatnonzero(warped) if k == 4 else np.zeros(0, dtype=np.int64)
            if len(split):
                first, second, keep1, keep2 = _batch_split_quads(v[split], tol, diameter[split])
                add(3, index[split][keep1], np.zeros(int(keep1.sum()), dtype=np.int64),
                    first[keep1])
                add(3, index[split][keep2], keep1[keep2].astype(np.int64), second[keep2])
                counts[NON_PLANAR] = counts.get(NON_PLANAR, 0) + len(split)
                done[split] = True
        rest_face, rest_part, rest = [], [], []
        for j in np.flatnonzero(~done).tolist():
            pieces, kinds = clean_face(v[j], tol, planarity)
            for kind in kinds:
                if kind != KEPT:
                    counts[kind] = counts.get(kind, 0) + 1
            rest_face.extend([int(index[j])] * len(pieces))
            rest_part.extend(range(len(pieces)))
            rest.extend(pieces)
        for f, p, piece in zip(rest_face, rest_part, rest):
            add(len(piece), np.array([f], dtype=np.int64), np.array([p], dtype=np.int64),
                np.asarray(piece, dtype=np.float64)[None])
    out: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for k in sorted(parts):
        face = np.concatenate(parts[k][0])
        part = np.concatenate(parts[k][1])
        v = np.concatenate(parts[k][2]) if parts[k][2] else np.zeros((0, k, 3))
        order = np.lexsort((part, face))
        out[k] = (face[order], part[order], v[order])
    return Pieces(out), counts


def clean_faces(faces: list[np.ndarray], tol: float, planarity: float
                ) -> tuple[list[list[np.ndarray]], dict[str, int]]:
    """`clean_face` for each face; returns the pieces per face and counts by kind.

    The faces are grouped by vertex count and cleaned by `clean_face_groups`.
    """
    by_size: dict[int, list[int]] = {}
    for i, f in enumerate(faces):
        by_size.setdefault(len(f), []).append(i)
    groups = {k: (np.asarray(index, dtype=np.int64),
                  np.stack([faces[i] for i in index]).astype(np.float64))
              for k, index in by_size.items()}
    pieces, counts = clean_face_groups(groups, tol, planarity)
    out = pieces.faces()
    out.extend([] for _ in range(len(faces) - len(out)))
    return out, counts


def unit_normals(polygons: list[np.ndarray]) -> list[np.ndarray | None]:
    """Unit Newell normal of each (k, 3) polygon, None where the area is zero.

    The same as geometry.unit_normal, batched over polygons of equal size.
    """
    normal = newell_normals(polygons)
    length = np.linalg.norm(normal, axis=1)
    good = np.isfinite(length) & (length > 0.0)
    unit = normal / np.where(good, length, 1.0)[:, None]
    out: list[np.ndarray | None] = [n if ok else None for n, ok in zip(unit, good)]
    return out
