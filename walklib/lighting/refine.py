"""Adaptive refinement of the display mesh where the direct light changes faster than it.

The display interpolates the vertex colours over each patch, so a shadow
edge that crosses a patch is smeared over it: a point just inside a
partition's shadow reads the light of the lit corner beside it. Before the
vertices are gathered (walklib/lighting/gather.py), the mesh is refined
where the area emitters' direct light needs it. The direct light at a point
is known but for its visibility, which shadow rays sample (gather's
next-event estimation, with more rays in a penumbra): it is what casts
sharp shadows, while the light reflected from the room is smooth.

Each patch whose corners' direct light differs by more than CONTRAST of the
brightest (in any circuit) is a candidate. The direct light is computed at
its edges' midpoints and its centre and compared with what interpolating
its corners shows there; where any differs by more than `tol` of the light
there (or of FLOOR of the circuit's mean direct light, whichever is
greater), the patch is split in four at those midpoints (a quadrilateral
about its centre, a triangle into four) and its children are tested in
turn, up to `depth` times: Cohen, Chen, Wallace and Greenberg's adaptive
subdivision (1986), with the test made where the mesh would have its new
vertices. Smooth light passes; a shadow edge is followed down to its
penumbra.

A split patch leaves the midpoints of its edges on the unsplit patches
beside it; such a patch becomes a fan of triangles about its centre
through all its edge points, so the mesh has no T-junctions. The patches
of the refined mesh keep their shot patch (`parent`): its value is their
own, and the vertex gather reads the shot solution as before.

The test uses every circuit's area emitters, whichever circuits are being
solved, with random numbers of its own, the same whatever the seed: the
mesh depends on the model and its emitters alone, so shards that solve
different circuits (--circuits) refine the same mesh and merge, and two
seeds' files differ in their light only. At most `budget` candidates are
tested in all, the greatest contrast first: each level may take its share
of what is left (what is left over the levels still to come, and at least
LEVEL_SHARE of it), so that a large model's cost stays bounded and every
level gets some.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from walklib.lighting import dice, gather, shoot

CONTRAST = 0.15       # corners differing by this share of the brightest make a candidate
PENUMBRA = 16         # a test point in a penumbra takes this many times the shadow rays again
LEVEL_SHARE = 0.5     # a level may test at least this share of the candidates left
DARK = 0.01           # corners all under this share of FLOOR are dark: no candidate
FLOOR = 0.1           # errors are relative to at least this share of a circuit's mean direct light


@dataclass
class Refined:
    """The refined mesh.

    diced  : per polygon, the refined dice.Diced (patches of 3 or 4 corners)
    parent : (n_leaves,) int, the shot patch (global index) each patch came from
    area   : (n_leaves,) float, each patch's area
    stats  : candidates tested, patches split, vertices added, per level
    """

    diced: list
    parent: np.ndarray
    area: np.ndarray
    stats: dict


class _Poly:
    """One polygon's mesh while it is refined: vertices, their direct light, leaves."""

    def __init__(self, d: dice.Diced, light: np.ndarray):
        self.vertices = [np.asarray(d.vertices, float)]
        self.light = [light]                       # (v, 2, k, 2): direct luminance, two halves
        self.count = len(d.vertices)
        self.leaves = [list(ids) for ids in d.patches]
        self.parent = list(range(len(d.patches)))
        self.level = [0] * len(d.patches)
        self.mid: dict[tuple[int, int], int] = {}

    def flat(self):
        if len(self.vertices) > 1:
            self.vertices = [np.concatenate(self.vertices)]
            self.light = [np.concatenate(self.light)]
        return self.vertices[0], self.light[0]

    def add(self, positions: np.ndarray, light: np.ndarray) -> np.ndarray:
        ids = np.arange(self.count, self.count + len(positions))
        self.count += len(positions)
        self.vertices.append(positions)
        self.light.append(light)
        return ids

    def edge_points(self, a: int, b: int) -> list[int]:
        """The vertices strictly inside edge a -> b left by splits, in order from a."""
        m = self.mid.get((min(a, b), max(a, b)))
        if m is None:
            return []
        return self.edge_points(a, m) + [m] + self.edge_points(m, b)


def identity(diced, patches: shoot.Patches) -> Refined:
    """The unrefined mesh in Refined's terms."""
    return Refined(diced, np.arange(len(patches)), patches.area.copy(),
                   {"tested": [], "split": [], "added": []})


def refine(diced, patches: shoot.Patches, emission: np.ndarray, *, direct: int,
           tol: float, depth: int, budget: int, engine: str = "embree", reach=None,
           owner=None) -> Refined:
    """Refine the mesh where interpolation misses the direct light (module docstring).

    emission : (2, n, K, 3) lm, the area emission of every circuit (walklib/lighting/
               patches.py's emission_of with area_only)
    direct   : shadow rays a point
    reach, owner : the cells' visibility (walklib/lighting/reach.py) and each
               patch's polygon index: a point weighs the emitters its cell sees
    """
    em = gather._emitters(patches, emission, reach, owner) if emission.shape[2] else None
    if depth <= 0 or em is None or direct <= 0:
        return identity(diced, patches)
    starts = np.concatenate([[0], np.cumsum([len(d.patches) for d in diced])]).astype(np.int64)
    caster = shoot.Caster(patches, engine)
    eps = shoot.OFFSET * caster.size
    rng = np.random.default_rng(0x5B1D)
    glows = np.any(emission > 0, axis=(2, 3))                              # (2, n)
    # The sides that reflect and do not glow: their light is what shadows shape
    sides = (patches.rho.max(axis=2) > 0) & ~glows
    side_of = [sides[:, starts[i]] if starts[i] < starts[i + 1] else np.zeros(2, bool)
               for i in range(len(diced))]

    half = max(1, direct // 2)

    def light_at(position, normal):
        # Two independent halves of the shadow rays: (g, k, 2)
        out = np.zeros((len(position), emission.shape[2], 2))
        per = max(1, gather.BATCH_RAYS // max(half * PENUMBRA, 1))
        for a in range(0, len(position), per):
            b = min(len(position), a + per)
            for h in range(2):
                got = gather._direct(caster, em, position[a:b] + eps * normal[a:b],
                                     normal[a:b], half, rng, eps, penumbra=PENUMBRA)
                out[a:b, :, h] = shoot.luminance(got)
        return out

    # The direct light at every vertex of the sides that can be refined
    mesh = []
    pos, nrm, rows = [], [], []
    for i, d in enumerate(diced):
        mesh.append(_Poly(d, np.zeros((len(d.vertices), 2, emission.shape[2], 2))))
        if not side_of[i].any():
            continue
        at = gather.nudged(d)[0]
        normal = patches.normal[starts[i]]
        for s in np.flatnonzero(side_of[i]):
            pos.append(at)
            nrm.append(np.broadcast_to(normal if s == 0 else -normal, at.shape))
            rows.append((i, s, len(at)))
    stats = {"tested": [], "split": [], "added": []}
    if not pos:
        return _close(mesh, starts, stats)
    got = light_at(np.concatenate(pos), np.concatenate(nrm))
    r = 0
    for i, s, count in rows:
        mesh[i].light[0][:, s] = got[r:r + count]
        r += count
    # Each circuit's mean direct light where it has any: errors are relative to FLOOR
    # of it at least
    mean = got.mean(axis=2)
    lit = (mean > 0).sum(axis=0)
    floor = FLOOR * np.divide(mean.sum(axis=0), lit, out=np.zeros(mean.shape[1]),
                              where=lit > 0)
    ctx = (patches, starts, side_of, floor, light_at)
    for level in range(depth):
        left = budget - sum(stats["tested"])
        if left <= 0:
            break
        share = min(left, max(left // (depth - level), int(LEVEL_SHARE * left)))
        tested, split, added = _level(mesh, ctx, level, tol, share)
        stats["tested"].append(tested)
        stats["split"].append(split)
        stats["added"].append(added)
        if not split:
            break
    return _close(mesh, starts, stats)


def _level(mesh, ctx, level, tol, budget):
    """One level: test the candidates, split those that fail. Returns counts
    (candidates tested, patches split, vertices added)."""
    patches, starts, side_of, floor, light_at = ctx
    cands = []                                     # (contrast, polygon, leaf)
    for i, m in enumerate(mesh):
        if not side_of[i].any():
            continue
        _, y = m.flat()
        y = y[:, side_of[i]].mean(axis=3)                                   # (v, s, k)
        for j, ids in enumerate(m.leaves):
            if m.level[j] != level:
                continue
            yc = y[ids]
            hi, lo = yc.max(axis=0), yc.min(axis=0)
            on = hi > DARK * floor
            if not on.any():
                continue
            contrast = float(((hi - lo) / np.maximum(hi, 1e-300))[on].max())
            if contrast > CONTRAST:
                cands.append((contrast, i, j))
    if not cands:
        return 0, 0, 0
    order = sorted(range(len(cands)), key=lambda t: -cands[t][0])[:max(1, budget)]
    cands = [cands[t] for t in sorted(order)]
    # The points a split would add: edge midpoints (each once; none a split beside
    # it already made) and a quadrilateral's centre, each with the vertices whose
    # interpolation it is compared with
    slot_of: dict[tuple, int] = {}
    slots = []                                     # (polygon, position, gather at, ends)
    tests = []                                     # per candidate: [(kind, slot or vertex, ends)]
    for _, i, j in cands:
        m = mesh[i]
        v, _ = m.flat()
        ids = m.leaves[j]
        centre = v[ids].mean(axis=0)
        mine = []
        for a, b in zip(ids, ids[1:] + ids[:1]):
            key = (min(a, b), max(a, b))
            if key in m.mid:
                mine.append(("vertex", m.mid[key], key))
                continue
            if (i, key) not in slot_of:
                mp = 0.5 * (v[a] + v[b])
                slot_of[(i, key)] = len(slots)
                slots.append((i, mp, mp + gather.NUDGE * (centre - mp), key))
            mine.append(("slot", slot_of[(i, key)], key))
        slot_of[(i, ("centre", j))] = len(slots)
        slots.append((i, centre, centre, tuple(ids)))
        mine.append(("slot", len(slots) - 1, tuple(ids)))
        tests.append(mine)
    pos, nrm, row_of = [], [], {}
    for t, (i, _, at, _) in enumerate(slots):
        normal = patches.normal[starts[i]]
        for s in np.flatnonzero(side_of[i]):
            row_of[(t, s)] = len(pos)
            pos.append(at)
            nrm.append(normal if s == 0 else -normal)
    got = light_at(np.array(pos).reshape(-1, 3), np.array(nrm).reshape(-1, 3))
    # A point fails where both halves miss the interpolation of their own corners
    # by more than tol, the same way: noise seldom does that twice
    fail = np.zeros(len(cands), bool)
    for t, (_, i, j) in enumerate(cands):
        _, y = mesh[i].flat()
        for kind, where, ends in tests[t]:
            shown = y[list(ends)].mean(axis=0)                              # (2, k, 2)
            for s in np.flatnonzero(side_of[i]):
                here = got[row_of[(where, s)]] if kind == "slot" else y[where, s]
                scale = np.maximum(np.maximum(here, shown[s]).max(axis=1), floor)
                miss = here - shown[s]                                      # (k, 2)
                both = ((np.abs(miss) > tol * scale[:, None]).all(axis=1) &
                        (np.sign(miss[:, 0]) == np.sign(miss[:, 1])))
                if both.any():
                    fail[t] = True
                    break
            if fail[t]:
                break
    # The failing candidates' points become vertices (a triangle's centre was a
    # test only: its children need no vertex there)
    keep = sorted({where for t in np.flatnonzero(fail) for kind, where, ends in tests[t]
                   if kind == "slot" and len(ends) != 3})
    vid_of = {}
    by_poly: dict[int, list] = {}
    for t in keep:
        by_poly.setdefault(slots[t][0], []).append(t)
    for i, ts in by_poly.items():
        m = mesh[i]
        light = np.zeros((len(ts), 2, len(floor), 2))
        for n, t in enumerate(ts):
            for s in np.flatnonzero(side_of[i]):
                light[n, s] = got[row_of[(t, s)]]
        ids = m.add(np.array([slots[t][1] for t in ts]), light)
        for t, vid in zip(ts, ids):
            vid_of[t] = int(vid)
            if len(slots[t][3]) == 2:
                m.mid[slots[t][3]] = int(vid)
    split = 0
    for t in np.flatnonzero(fail):
        _, i, j = cands[t]
        m = mesh[i]
        ids = m.leaves[j]
        mids = [m.mid[(min(a, b), max(a, b))] for a, b in zip(ids, ids[1:] + ids[:1])]
        if len(ids) == 4:
            c = vid_of[tests[t][-1][1]]
            c0, c1, c2, c3 = ids
            m01, m12, m23, m30 = mids
            kids = [[c0, m01, c, m30], [m01, c1, m12, c], [c, m12, c2, m23], [m30, c, m23, c3]]
        else:
            c0, c1, c2 = ids
            m01, m12, m20 = mids
            kids = [[c0, m01, m20], [m01, c1, m12], [m20, m12, c2], [m01, m12, m20]]
        lev = m.level[j] + 1
        m.leaves[j] = kids[0]
        m.level[j] = lev
        for kid in kids[1:]:
            m.leaves.append(kid)
            m.level.append(lev)
            m.parent.append(m.parent[j])
        split += 1
    return len(cands), split, len(keep)


def _close(mesh, starts, stats) -> Refined:
    """The refined dice: a leaf with split neighbours becomes a fan about its centre."""
    out, parent, area = [], [], []
    for i, m in enumerate(mesh):
        leaves, parents, centres = [], [], []
        v, _ = m.flat()
        count = len(v)
        for ids, par in zip(m.leaves, m.parent):
            loop = []
            for a, b in zip(ids, ids[1:] + ids[:1]):
                loop.append(a)
                loop += m.edge_points(a, b)
            if len(loop) == len(ids):
                leaves.append(ids)
                parents.append(par)
                continue
            c = count + len(centres)
            centres.append(v[ids].mean(axis=0))
            for a, b in zip(loop, loop[1:] + loop[:1]):
                leaves.append([c, a, b])
                parents.append(par)
        if centres:
            v = np.concatenate([v, np.array(centres)])
        out.append(dice.Diced(v, leaves))
        parent.append(starts[i] + np.asarray(parents, np.int64))
        area.append(_areas(v, leaves))
    return Refined(out, np.concatenate(parent) if parent else np.zeros(0, np.int64),
                   np.concatenate(area) if area else np.zeros(0), stats)


def _areas(v: np.ndarray, leaves: list) -> np.ndarray:
    """(p,) the areas of the leaves (3 or 4 corners, planar): half the cross product
    of the diagonals (of a triangle, two of its edges)."""
    out = np.zeros(len(leaves))
    for size in (3, 4):
        rows = [t for t, ids in enumerate(leaves) if len(ids) == size]
        if not rows:
            continue
        p = v[np.array([leaves[t] for t in rows])]
        if size == 3:
            d = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        else:
            d = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
        out[rows] = 0.5 * np.linalg.norm(d, axis=1)
    return out
