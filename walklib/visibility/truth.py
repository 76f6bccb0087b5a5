"""The truth a PVS is checked against: id images rendered from many viewpoints.

`check` casts the pixels of many views from inside every cell through the
whole model and counts the pixels whose polygon is missing from the PVS
of the cell the viewpoint lies in (false-invisible pixels, what a display
drawing only the PVS would get wrong), telling real lines of sight from
rays that slipped through cracks between polygons; the polygons seen from
all of a cell's viewpoints estimate its exact visible set, against which
the PVS's overestimate is measured. pvscheck(1) describes the method.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formats import cell, path, poly
from walklib import cli
from walklib.geom.polygon import tangent_frames
from walklib.geom.sequences import halton
from walklib.geom.view import look_at
from walklib.visibility import portals, pvs, subdivide

# Radians by which a wrong pixel's ray is turned to tell a crack from a region
SWERVE = 1e-4
# Pixels of each path frame's view
FRAME_SIZE = (128, 96)


@dataclass
class Report:
    """What pvscheck measures; shares are fractions of pixels (0..1)."""

    cells: int
    viewpoints: int
    pixels_per_viewpoint: int
    false_avg: float
    false_max: float
    false_max_cell: int
    frames: int
    frames_outside: int
    frame_false_avg: float
    frame_false_max: float
    overestimate_avg: float
    overestimate_max: float
    pvs_avg: float
    visible_avg: float

    def lines(self) -> list[str]:
        out = [f"cells: {self.cells}",
               f"viewpoints: {self.viewpoints} ({self.pixels_per_viewpoint} pixels each)",
               f"false-invisible pixels: avg {100 * self.false_avg:.4f}%, "
               f"max {100 * self.false_max:.4f}% (cell {self.false_max_cell})"]
        if self.frames or self.frames_outside:
            out.append(f"path frames: {self.frames} ({self.frames_outside} outside the cells)")
            out.append(f"false-invisible pixels in frames: avg "
                       f"{100 * self.frame_false_avg:.4f}%, max {100 * self.frame_false_max:.4f}%")
        out.append(f"PVS size: avg {self.pvs_avg:.1f}; visible estimate: avg {self.visible_avg:.1f}")
        out.append(f"overestimate (PVS / visible): avg {self.overestimate_avg:.3f}, "
                   f"max {self.overestimate_max:.3f}")
        return out


def viewpoints(box: np.ndarray, n: int) -> np.ndarray:
    """(8 + n, 3) float: the box's corners moved inward, then n Halton points in it."""
    lo, hi = box
    inset = 1e-3
    unit = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    unit = inset + (1 - 2 * inset) * unit
    inner = np.stack([halton(n, 2), halton(n, 3), halton(n, 5)], axis=1)
    return lo + np.concatenate([unit, inner]) * (hi - lo)


def cube_directions(size: int) -> np.ndarray:
    """(6 size^2, 3) float unit directions through the pixel centres of a cube's faces."""
    s = (np.arange(size) + 0.5) / size * 2 - 1
    a, b = np.meshgrid(s, s, indexing="ij")
    a, b = a.ravel(), b.ravel()
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            d = np.empty((len(a), 3))
            d[:, axis] = sign
            d[:, (axis + 1) % 3] = a
            d[:, (axis + 2) % 3] = b
            faces.append(d)
    d = np.concatenate(faces)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def frame_directions(eye, target, up, fov: float, width: int, height: int) -> np.ndarray:
    """(width height, 3) float unit directions of a perspective view's pixel centres."""
    camera_from_world = look_at(eye, target, up)
    right, true_up, back = camera_from_world[0, :3], camera_from_world[1, :3], \
        camera_from_world[2, :3]
    half = np.tan(np.radians(fov) / 2)
    x = ((np.arange(width) + 0.5) / width * 2 - 1) * half * width / height
    y = (1 - (np.arange(height) + 0.5) / height * 2) * half
    gx, gy = np.meshgrid(x, y)
    d = -back + gx.ravel()[:, None] * right + gy.ravel()[:, None] * true_up
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def false_shares(vis: pvs.Visibility, origins: np.ndarray, directions: np.ndarray,
                 in_pvs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per viewpoint the share of false-invisible pixels, and every polygon seen.

    origins : (v, 3) float; directions : (r, 3) float, the pixels of one viewpoint
    in_pvs  : (p,) bool. Returns ((v,) float, (k,) int polygon indices).
    """
    r = len(directions)
    o = np.repeat(origins, r, axis=0)
    d = np.tile(directions, (len(origins), 1))
    ray, polygon = pvs.layered_hits(vis, o, d)
    # A ray that slipped through a crack between polygons is no line of sight.
    # Cracks are hairlines: two rays turned by SWERVE off a wrong pixel's ray
    # miss them, while a missing region is seen by at least one. Only pixels
    # where both swerved rays meet PVS polygons alone are walked cell by cell.
    bad = np.flatnonzero(~in_pvs[polygon])
    suspect_rays = np.unique(ray[bad])
    real = np.zeros(len(o), dtype=bool)
    if len(suspect_rays):
        ds = d[suspect_rays]
        for e in tangent_frames(ds, turned=True):
            turned = ds + SWERVE * e
            turned /= np.linalg.norm(turned, axis=1, keepdims=True)
            r2, p2 = pvs.layered_hits(vis, o[suspect_rays], turned)
            real[suspect_rays[np.unique(r2[~in_pvs[p2]])]] = True
    walk = bad[~real[ray[bad]]]
    keep = np.array([_line_of_sight(vis, o[ray[i]], d[ray[i]], polygon[i]) for i in walk],
                    dtype=bool).reshape(-1)
    real[ray[walk[keep]]] = True
    cracks = np.setdiff1d(suspect_rays, np.flatnonzero(real))
    wrong = np.flatnonzero(real)
    counts = np.bincount(wrong // r, minlength=len(origins))
    seen = np.unique(polygon[~np.isin(ray, cracks)])
    return counts / r, seen


def _line_of_sight(vis: pvs.Visibility, o: np.ndarray, d: np.ndarray, polygon: int) -> bool:
    """The ray from o along d reaches the polygon's plane through portals only."""
    if not vis.portals:
        return True
    n, v0 = vis.geo.normals[polygon], vis.geo.vertices[polygon][0]
    denom = float(n @ d)
    t = float(n @ (v0 - o)) / denom if abs(denom) > 1e-12 else 0.0
    return pvs.through_portals(vis, o, d, t)


def locate(boxes: np.ndarray, top: np.ndarray, p: np.ndarray) -> int | None:
    """Index of the box holding p: min <= p < max, or p == max on the model's top side."""
    inside = np.all((boxes[:, 0] <= p) & ((p < boxes[:, 1]) | ((p == boxes[:, 1]) & (p == top))),
                    axis=1)
    found = np.flatnonzero(inside)
    return int(found[0]) if len(found) else None


def check(cf: cell.CellFile, pf: poly.PolyFile, opaque: np.ndarray, walk: path.Path | None,
          points: int, size: int, msgs: cli.Messages) -> Report:
    """Render the model from every cell's viewpoints (and the path) and score the PVSs."""
    # In the partition's frame, where the boxes are (the path is turned into it)
    boxes_world = np.array([c.box for c in cf.cells]).reshape(-1, 2, 3)
    geo = portals.Geometry.build(boxes_world, subdivide.in_frame(pf, cf.frame).polygons,
                                 opaque)
    # Portals for telling lines of sight from rays through cracks (whole files only)
    vis = pvs.Visibility.build(geo) if cf.shard is None else pvs.Visibility(geo, [], [], [])
    index_of = {int(i): k for k, i in enumerate(geo.ids)}
    masks = []
    for c in cf.cells:
        m = np.zeros(len(geo.ids), dtype=bool)
        m[[index_of[i] for i in c.pvs]] = True
        masks.append(m)
    cube = cube_directions(size)
    shares, worst_cell, ratios, seen_sizes = [], -1, [], []
    worst = -1.0
    for k in msgs.progress(range(len(cf.cells)), len(cf.cells), "cells"):
        view = viewpoints(geo.boxes[k], points)
        share, seen = false_shares(vis, view, cube, masks[k])
        shares.append(share)
        if share.max() > worst:
            worst, worst_cell = float(share.max()), cf.cells[k].cell
        seen_sizes.append(len(seen))
        if len(seen):
            ratios.append(len(cf.cells[k].pvs) / len(seen))
    share_all = np.concatenate(shares) if shares else np.zeros(0)
    # Every frame of the path, in the cell holding the eye
    frame_shares, outside = [], 0
    if walk is not None:
        top = geo.boxes[:, 1].max(axis=0)
        for t in walk.frames():
            eye, target, up, fov = walk.pose_at(float(t))
            eye, target, up = (cf.to_local(v) for v in (eye, target, up))
            eye_local = np.asarray(eye) - geo.origin
            k = locate(geo.boxes, top, eye_local)
            if k is None:
                outside += 1
                continue
            d = frame_directions(eye_local, np.asarray(target) - geo.origin, up, fov, *FRAME_SIZE)
            frame_shares.append(false_shares(vis, eye_local[None], d, masks[k])[0][0])
    pvs_sizes = [len(c.pvs) for c in cf.cells]
    return Report(
        cells=len(cf.cells), viewpoints=len(share_all), pixels_per_viewpoint=len(cube),
        false_avg=float(share_all.mean()) if len(share_all) else 0.0,
        false_max=max(worst, 0.0), false_max_cell=worst_cell,
        frames=len(frame_shares), frames_outside=outside,
        frame_false_avg=float(np.mean(frame_shares)) if frame_shares else 0.0,
        frame_false_max=float(np.max(frame_shares)) if frame_shares else 0.0,
        overestimate_avg=float(np.mean(ratios)) if ratios else 1.0,
        overestimate_max=float(np.max(ratios)) if ratios else 1.0,
        pvs_avg=float(np.mean(pvs_sizes)) if pvs_sizes else 0.0,
        visible_avg=float(np.mean(seen_sizes)) if seen_sizes else 0.0)
