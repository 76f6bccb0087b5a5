"""Coarsening: each polygon coloured by averaging its patches (the .0.patch).

Each original polygon's radiosity is the area-weighted mean of its
patches', per circuit and side; where the .poly is not given, the outline
is recovered from the patches' boundary (collinear points dropped).
"""
from __future__ import annotations

import numpy as np

from formats import patch
from walklib import cli
from walklib.geom.polygon import newell_normal


COLLINEAR = 1e-9   # |cross| / (|a| |b|) below which a boundary point is on a straight edge

def outline_from_patches(pp: patch.PatchPolygon) -> np.ndarray:
    """(n, 3) float: the polygon's outline rebuilt from its patches' free edges.

    An edge a->b is on the boundary when no patch runs b->a. The boundary
    edges must chain into exactly one loop of non-zero area; points of the
    loop that lie on a straight edge are dropped. Raises ValueError otherwise.
    """
    # Collect the directed edges that no neighbour runs the other way
    edges = {(p[i], p[(i + 1) % len(p)]) for p in pp.patches for i in range(len(p))}
    boundary = [(a, b) for a, b in edges if (b, a) not in edges]
    following: dict[int, int] = {}
    for a, b in boundary:
        if a in following:
            raise ValueError(f"vertex {a} starts two boundary edges")
        following[a] = b
    # Chain the edges into loops and keep those that enclose area
    loops = []
    unvisited = set(following)
    while unvisited:
        start = min(unvisited)
        loop = [start]
        unvisited.discard(start)
        while (nxt := following.get(loop[-1])) != start:
            if nxt is None or nxt not in unvisited:
                raise ValueError("the boundary edges do not close")
            loop.append(nxt)
            unvisited.discard(nxt)
        points = pp.vertices[loop]
        if np.linalg.norm(newell_normal(points - points.mean(axis=0))) > 0:
            loops.append(points)
    if len(loops) != 1:
        raise ValueError(f"the patches form {len(loops)} outlines, not one")
    # Drop the points that dicing put on straight edges
    points = loops[0]
    before, after = np.roll(points, 1, axis=0) - points, np.roll(points, -1, axis=0) - points
    cross = np.linalg.norm(np.cross(before, after), axis=1)
    scale = np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1)
    corner = cross > COLLINEAR * scale
    if corner.sum() < 3:
        raise ValueError("the outline has fewer than 3 corners")
    return points[corner]

def coarsen(pf: patch.PatchFile, outlines: dict[int, np.ndarray] | None,
            provenance: list) -> patch.PatchFile:
    """The level-0 patch file of a level-1 one.

    outlines : polygon id -> (n, 3) float outline (from the .poly), or None to
               rebuild each outline from its patches
    """
    if pf.level != 1:
        raise cli.StageError(f"the input is a level-{pf.level} patch file; coarsen reads "
                             "level 1 (.1.patch)")
    coarse = []
    every_area = patch.patch_areas(pf.polygons)
    counts = np.fromiter((len(pp.patches) for pp in pf.polygons), np.int64, len(pf.polygons))
    ends = np.cumsum(counts)
    for pp, end, count in zip(pf.polygons, ends, counts):
        # Find the outline of the original polygon
        if outlines is not None:
            if pp.polygon not in outlines:
                raise cli.StageError(f"polygon {pp.polygon} of the patch file is not in "
                                     "the .poly")
            outline = outlines[pp.polygon]
        else:
            try:
                outline = outline_from_patches(pp)
            except ValueError as exc:
                raise cli.StageError(f"polygon {pp.polygon}: cannot rebuild its outline "
                                     f"from its patches ({exc}); give --poly") from None
        # Average its patches, weighted by area
        areas = every_area[end - count:end]
        weights = areas / areas.sum() if areas.sum() > 0 else \
            np.full(len(areas), 1.0 / len(areas))
        radiosity, vertex_colors = {}, {}
        for side in pf.sides:
            mean = np.einsum("p,pkc->kc", weights, pp.radiosity[side])
            radiosity[side] = mean[None]
            vertex_colors[side] = np.repeat(mean[None], len(outline), axis=0)
        coarse.append(patch.PatchPolygon(pp.polygon, outline, [list(range(len(outline)))],
                                         radiosity, vertex_colors))
    return patch.PatchFile(pf.units, 0, pf.circuits, pf.patch_size, pf.sides, coarse,
                           provenance, pf.solver, {"polygons": len(coarse)})
