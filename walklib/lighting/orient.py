"""Area emitters turned to face the room they light: the paper's first repair program.

Airey, Rohlf and Brooks's first repair program turned polygons that faced
the wrong way. Radiosity here solves both sides of every polygon, so only
emission still depends on which way a polygon faces: an area emitter
shines from its front. Exports from energy models draw every surface
facing out of its zone, so a ceiling marked as an emitter shines into the
plenum or the sky. `emitting_sides` decides, for each area emitter, the
side it shines from; the first rule that applies decides:

1. room: its polygons bound a room of `luminaires.find_rooms` (a zone's
   ceiling, floor or wall, or a ceiling region) and it is not part of a
   drawn fixture: it shines from the side that faces into that room (the
   area-weighted vote of its polygons that bound one);
2. escape: RAYS rays from points spread over its polygons by area, in
   cosine-weighted directions about each side: when at least ESCAPES of
   its front's rays leave the model and at most 1 - ESCAPES of its back's
   do, its front faces out of the building and it shines from its back.

Any other emitter shines from its front, as drawn. Rule 2 misjudges a
fixture that hangs outdoors with nothing in front of its lens and its
housing closed behind it (a floodlight aimed at the sky); `dxf2circuit
--orient off` keeps every emitter as drawn.
"""
from __future__ import annotations

import numpy as np

from formats import poly
from walklib.geom.polygon import axis_frame, polygon_area
from walklib.geom.rays import RayScene
from walklib.geom.triangulate import triangulate
from walklib.lighting.luminaires import Room, roles

RAYS = 256
ESCAPES = 0.9
OFFSET = 1e-5      # ray origins leave their polygon by this fraction of the model's size


def emitting_sides(pf: poly.PolyFile, scene: RayScene, rooms: list[Room],
                   emitters: list[tuple[list[int], bool]], seed: int = 1
                   ) -> list[tuple[str, str]]:
    """(side, rule) of each area emitter: side "front" or "back", rule "room",
    "escape" or "" (as drawn).

    emitters : per area emitter, (indices into pf.polygons, whether the room
               rule may decide it: False for the lenses of drawn fixtures)
    """
    role_of = roles(rooms)
    decided: list[tuple[str, str] | None] = []
    for members, room_rule in emitters:
        votes = {"front": 0.0, "back": 0.0}
        for i in members if room_rule else ():
            if i in role_of:
                room, role = role_of[i]
                p = pf.polygons[i]
                votes[room.side_facing(p, role)] += polygon_area(p.vertices)
        if votes["front"] + votes["back"] > 0:
            decided.append(("back" if votes["back"] > votes["front"] else "front", "room"))
        else:
            decided.append(None)
    # Cast rays from both sides of the emitters no room decides
    open_ = [k for k, d in enumerate(decided) if d is None]
    if open_:
        escaped = _escapes(pf, scene, [emitters[k][0] for k in open_], seed)
        for k, (front, back) in zip(open_, escaped):
            faces_out = front >= ESCAPES and back <= 1.0 - ESCAPES
            decided[k] = ("back", "escape") if faces_out else ("front", "")
    return decided


def _escapes(pf: poly.PolyFile, scene: RayScene, emitters: list[list[int]],
             seed: int) -> list[tuple[float, float]]:
    """(front, back): the share of each emitter's rays that leave the model, per side."""
    rng = np.random.default_rng(seed)
    points = pf.all_vertices()
    eps = OFFSET * float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    origins, normals = [], []
    for members in emitters:
        p_on, n_of = _points_on(pf, members, RAYS, rng)
        origins.append(p_on)
        normals.append(n_of)
    origins, normals = np.concatenate(origins), np.concatenate(normals)
    # Cosine-weighted directions about each point's normal
    u = rng.random((len(origins), 2))
    r, phi = np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
    local = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1.0 - u[:, 0])])
    # One frame per distinct normal (the rays of one polygon share it), the same numbers
    distinct, which = np.unique(normals, axis=0, return_inverse=True)
    frames = np.array([axis_frame(n) for n in distinct]).reshape(-1, 3, 3)[which.ravel()]
    about = np.einsum("nk,nkj->nj", local, frames)
    shares = []
    for sign in (1.0, -1.0):
        dirs = sign * about
        hit, _ = scene.closest(origins + eps * sign * normals, dirs)
        shares.append((hit < 0).reshape(len(emitters), RAYS).mean(axis=1))
    return list(zip(shares[0].tolist(), shares[1].tolist()))


def _points_on(pf: poly.PolyFile, members: list[int], n: int,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n random points on the polygons, spread by area, and the normal at each.

    Returns ((n, 3) float points, (n, 3) float unit normals).
    """
    tris, normal = [], []
    for i in members:
        p = pf.polygons[i]
        idx = triangulate(p.vertices)
        if len(idx):
            tris.append(p.vertices[idx])
            normal.append(np.broadcast_to(p.normal, (len(idx), 3)))
    if not tris:   # no area: the polygons' corners stand in
        corners = np.concatenate([pf.polygons[i].vertices for i in members])
        pick = rng.integers(0, len(corners), n)
        return corners[pick], np.asarray([pf.polygons[members[0]].normal] * n, dtype=np.float64)
    tris, normal = np.concatenate(tris), np.concatenate(normal)
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                axis=1)
    pick = rng.choice(len(tris), n, p=area / area.sum()) if area.sum() > 0 else \
        rng.integers(0, len(tris), n)
    a, b = rng.random(n), rng.random(n)
    flip = a + b > 1.0
    a, b = np.where(flip, 1.0 - a, a), np.where(flip, 1.0 - b, b)
    t = tris[pick]
    return t[:, 0] + a[:, None] * (t[:, 1] - t[:, 0]) + b[:, None] * (t[:, 2] - t[:, 0]), \
        np.asarray(normal[pick], dtype=np.float64)
