"""The last bounce gathered at the vertices: the vertex colours of a shot solution.

Shooting (walklib/lighting/shoot.py) gives each patch its mean radiosity;
the display interpolates colours between vertices. Averaging the patches
round a vertex (walklib/lighting/resample.py) smooths every gradient by a
patch and cannot reach a polygon's edge. Here each vertex's colour is
computed where it stands instead (a final gather):

    B(v) = rho(v) (E_direct(v) + E_indirect(v)) + its own exitance,

- E_direct: the light of the area emitters, by next-event estimation:
  each emitting patch side's unoccluded form factor from the vertex is
  computed exactly (Lambert's contour integral, clipped to the vertex's
  horizon) and only its visibility is sampled, with `direct` shadow rays
  a vertex to jittered points on the sides, drawn by systematic sampling
  of their exitance times that form factor (each circuit's exitance
  relative to its own flux, so that every circuit's lamps are sampled as
  well as any other's); a vertex beside an emitter is as exact as one far
  from it, and a vertex in a penumbra (some of its shadow rays blocked,
  some not) is sampled again with PENUMBRA times the rays, since its
  visibility is all the noise there is;
- E_indirect: `rays` cosine-weighted rays (jittered on a square grid)
  that read the reflected radiosity of the patch side they meet (its
  radiosity less its own emission, the emission being in E_direct):
  E = mean of what they read. The patches' error spreads over the whole
  hemisphere seen, so it averages out.

The vertex is moved into its polygon by a thousandth of its patches' size
(a vertex on a wall's foot would otherwise sit in the wall's plane) and
lifted off it as the shooter's rays are. Only what can be gathered is:
sides that reflect nothing keep their patches' own exitance, and circuits
with point-like or daylight emitters (whose direct light no ray can meet)
keep the averaged colours. Gather points are done a bounded number of
rays at a time (BATCH_RAYS), so memory does not grow with the ray count;
the numbers drawn depend on the seed alone, and the kernels' threads each
write their own points, so the result is the same bytes for any number of
threads.
"""
from __future__ import annotations

import numba
import numpy as np

from walklib.geom.polygon import tangent_frames
from walklib.lighting import shoot
from walklib.lighting.reach import everything

BATCH_RAYS = 1 << 20
NUDGE = 1e-3          # a vertex moves this fraction of its patches' size into its polygon
PENUMBRA = 64         # a point in a penumbra is sampled again with this many times the shadow rays


def nudged(d):
    """Where a polygon's vertices are gathered: each moved towards the mean of its
    patches' centres by NUDGE of their distance. Returns (positions (v, 3), used (v,)
    bool: the vertex is a corner of some patch, and the corners' vertex and patch
    indices (c,) int)."""
    ids = d.patches
    sizes = np.fromiter((len(p) for p in ids), np.int64, len(ids))
    corner_vertex = np.fromiter((v for p in ids for v in p), np.int64, int(sizes.sum()))
    corner_patch = np.repeat(np.arange(len(ids)), sizes)
    centre = np.zeros((len(ids), 3))
    np.add.at(centre, corner_patch, d.vertices[corner_vertex])
    centre /= sizes[:, None]
    toward = np.zeros((len(d.vertices), 3))
    count = np.zeros(len(d.vertices))
    np.add.at(toward, corner_vertex, centre[corner_patch] - d.vertices[corner_vertex])
    np.add.at(count, corner_vertex, 1.0)
    at = d.vertices + NUDGE * toward / np.maximum(count, 1.0)[:, None]
    return at, count > 0, corner_vertex, corner_patch


def gather_points(diced, patches: shoot.Patches, lit: np.ndarray,
                  parent: np.ndarray | None = None):
    """Where to gather: every vertex of every lit, reflecting polygon side.

    lit    : (2, n) bool, the shot patch sides that have light in some circuit
    parent : the shot patch each of diced's patches came from, where the mesh
             was refined (walklib/lighting/refine.py); None: they are the shot patches
    Returns (position (g, 3), normal (g, 3) of the side, side (g,) int 0/1,
    polygon (g,) int, vertex (g,) int: the vertex's index in its polygon).
    """
    starts = np.concatenate([[0], np.cumsum([len(d.patches) for d in diced])]).astype(np.int64)
    if parent is not None:
        lit = lit[:, parent]
    pos, nrm, side, poly, vert = [], [], [], [], []
    for i, d in enumerate(diced):
        if starts[i] == starts[i + 1]:
            continue
        first = starts[i] if parent is None else parent[starts[i]]
        at, used, corner_vertex, corner_patch = nudged(d)
        normal = patches.normal[first]
        for s in (0, 1):
            rho = patches.rho[s, first]
            mine = lit[s, starts[i]:starts[i + 1]]
            if rho.max() <= 0 or not mine.any():
                continue
            # Vertices of a lit patch of this side
            hot = np.zeros(len(d.vertices), bool)
            hot[corner_vertex[mine[corner_patch]]] = True
            v = np.flatnonzero(hot & used)
            pos.append(at[v])
            nrm.append(np.broadcast_to(normal * (1.0 if s == 0 else -1.0), (len(v), 3)))
            side.append(np.full(len(v), s))
            poly.append(np.full(len(v), i))
            vert.append(v)
    if not pos:
        z = np.zeros(0, np.int64)
        return np.zeros((0, 3)), np.zeros((0, 3)), z, z, z
    return (np.concatenate(pos), np.concatenate(nrm), np.concatenate(side).astype(np.int64),
            np.concatenate(poly).astype(np.int64), np.concatenate(vert).astype(np.int64))


def gather(patches: shoot.Patches, emission: np.ndarray, reflected: np.ndarray,
           position: np.ndarray, normal: np.ndarray, *, rays: int, direct: int,
           rng: np.random.Generator, engine: str = "embree", reach=None,
           owner=None) -> np.ndarray:
    """(g, k, 3) irradiance at the gather points, direct plus indirect.

    emission  : (2, n, k, 3) lm emitted by each side (area emitters)
    reflected : (2, n, k, 3) lm/m^2, each side's radiosity less its own emission
    rays, direct : rays a point for the indirect and the direct light
    reach, owner : the cells' visibility (walklib/lighting/reach.py) and each
        patch's polygon index: the direct light weighs only the emitters a
        point's cell can see
    """
    n, k = emission.shape[1], emission.shape[2]
    caster = shoot.Caster(patches, engine)
    eps = shoot.OFFSET * caster.size
    g = len(position)
    out = np.zeros((g, k, 3))
    if g == 0:
        return out
    table = np.ascontiguousarray(reflected.reshape(2 * n, k, 3))
    tangent, bitangent = tangent_frames(normal)
    m = max(1, int(np.sqrt(rays)))
    rays = m * m
    emitters = _emitters(patches, emission, reach, owner)
    per = max(1, BATCH_RAYS // max(rays, direct, 1))
    for a in range(0, g, per):
        b = min(g, a + per)
        origin = position[a:b] + eps * normal[a:b]
        # The indirect light: jittered cosine-weighted rays on an m x m grid
        u = rng.random((b - a, rays, 2))
        starts, dirs = _cosine_rays(origin, tangent[a:b], bitangent[a:b], normal[a:b], u, m)
        del u
        hit, _ = caster.cast(starts, dirs)
        _add_hits(hit, dirs, patches.normal, table, rays, out[a:b])
        if emitters is not None and direct > 0:
            out[a:b] += _direct(caster, emitters, origin, normal[a:b], direct, rng, eps)
    return out


def _emitters(patches: shoot.Patches, emission: np.ndarray, reach=None, owner=None):
    """The emitting patch sides as next-event estimation samples them, or None.

    reach, owner : a reach.Reach and the polygon index of each patch, to weigh
    at each point only the sides its cell can see (None: all of them).
    Returns a dict: patch (e,) int, culling (reach's, for these sides, or
    None), corners (e, 4, 3), split (e,),
    normal (e, 3) of the emitting side, exitance (e, k, 3) lm/m^2,
    importance (e,) each side's luminous exitance over its circuit's flux.
    """
    n, k = emission.shape[1], emission.shape[2]
    flat = emission.reshape(2 * n, k, 3)
    lum = shoot.luminance(flat)                                   # (2n, k)
    rows = np.flatnonzero(lum.max(axis=1) > 0)
    if not len(rows):
        return None
    total = lum.sum(axis=0)
    share = np.divide(lum[rows], total, out=np.zeros((len(rows), k)), where=total > 0)
    p = rows % n
    c = patches.corners[p]
    a1 = np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    a2 = np.linalg.norm(np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 0]), axis=1)
    sign = np.where(rows >= n, -1.0, 1.0)[:, None]
    return {"patch": p,
            "culling": None if reach is None else reach.emitters(np.asarray(owner)[p]),
            "corners": np.ascontiguousarray(c),
            "split": a1 / np.maximum(a1 + a2, 1e-300),
            "normal": np.ascontiguousarray(sign * patches.normal[p]),
            "exitance": flat[rows] / patches.area[p][:, None, None],
            "importance": share.sum(axis=1) / np.maximum(patches.area[p], 1e-300)}


def _direct(caster: shoot.Caster, em: dict, origin: np.ndarray, normal: np.ndarray,
            count: int, rng: np.random.Generator, eps: float,
            penumbra: int = PENUMBRA) -> np.ndarray:
    """(g, k, 3) direct irradiance at the points from the emitting sides.

    Each side's unoccluded form factor from the point is exact (Lambert's
    contour integral over the part of the side above the point's horizon),
    so only its visibility is sampled: `count` shadow rays a point, to the
    sides drawn by systematic sampling of their importance times that form
    factor, each ray to a jittered point of its side. A side next to the point
    (a housing beside its lens) is then as exact as a far one. A point in a
    penumbra (some of its shadow rays blocked, some not) is sampled again
    with PENUMBRA times the rays, independently, and that estimate kept:
    visibility is all the noise there is, and it is only there.
    """
    out, mixed = _direct_once(caster, em, origin, normal, count, rng, eps)
    if penumbra <= 1:
        return out
    again = np.flatnonzero(mixed)
    more = count * penumbra
    per = max(1, BATCH_RAYS // more)
    for a in range(0, len(again), per):
        rows = again[a:a + per]
        out[rows] = _direct_once(caster, em, origin[rows], normal[rows], more, rng, eps)[0]
    return out


def _direct_once(caster: shoot.Caster, em: dict, origin: np.ndarray, normal: np.ndarray,
                 count: int, rng: np.random.Generator, eps: float):
    """(direct irradiance (g, k, 3), mixed (g,) bool: some of the point's shadow rays
    blocked and some not) from `count` shadow rays a point."""
    g = len(origin)
    u = rng.random((g, count, 3))
    culling = em["culling"]
    if culling is None:
        group, ptr, idx = everything(g, len(em["patch"]))
    else:
        group, ptr, idx = culling.candidates(origin)
    which, target, weight = _nee_kernel(origin, normal, em["corners"], em["split"],
                                        em["normal"], em["importance"], u, group, ptr, idx)
    # Shadow rays for the samples that found a side above the horizon only
    valid = which >= 0
    rows, at, dirs, dist = _shadow_rays(origin, which, target)
    hit, t = caster.cast(at, dirs)
    own = em["patch"][which.ravel()[rows]]
    seen = np.zeros(g * count, dtype=bool)
    seen[rows] = (hit == own) | (t >= dist * (1 - 1e-6) - 4 * eps)
    seen = seen.reshape(g, count)
    mixed = (seen & valid).any(axis=1) & (~seen & valid).any(axis=1)
    weight = np.where(seen, weight, 0.0) / count
    out = np.zeros((g,) + em["exitance"].shape[1:])
    _add_direct(which, weight, em["exitance"], out)
    return out, mixed


@numba.njit(cache=True)
def _shadow_rays(origin, which, target):
    """The shadow rays of the samples with a side (which >= 0), in order: their
    flat sample index (r,), origin (r, 3), unit direction (r, 3) and distance (r,)."""
    g, count = which.shape
    r = 0
    for i in range(g):
        for s in range(count):
            if which[i, s] >= 0:
                r += 1
    rows = np.empty(r, np.int64)
    at = np.empty((r, 3))
    dirs = np.empty((r, 3))
    dist = np.empty(r)
    q = 0
    for i in range(g):
        for s in range(count):
            if which[i, s] < 0:
                continue
            d0 = target[i, s, 0] - origin[i, 0]
            d1 = target[i, s, 1] - origin[i, 1]
            d2 = target[i, s, 2] - origin[i, 2]
            length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            inv = 1.0 / max(length, 1e-300)
            rows[q] = i * count + s
            at[q, 0], at[q, 1], at[q, 2] = origin[i, 0], origin[i, 1], origin[i, 2]
            dirs[q, 0], dirs[q, 1], dirs[q, 2] = d0 * inv, d1 * inv, d2 * inv
            dist[q] = length
            q += 1
    return rows, at, dirs, dist


@numba.njit(cache=True)
def _form_factor(x, n, quad):
    """The form factor from a point x with normal n to the quad (4, 3) (a triangle
    repeating its last corner), clipped to x's horizon: Lambert's
    (1 / 2 pi) sum over edges of theta_i (n . unit normal of the edge's plane)."""
    clipped = np.empty((8, 3))
    m = 0
    for i in range(4):
        a = quad[i]
        b = quad[(i + 1) % 4]
        da = n[0] * (a[0] - x[0]) + n[1] * (a[1] - x[1]) + n[2] * (a[2] - x[2])
        db = n[0] * (b[0] - x[0]) + n[1] * (b[1] - x[1]) + n[2] * (b[2] - x[2])
        if da >= 0:
            clipped[m] = a
            m += 1
        if (da >= 0) != (db >= 0):
            clipped[m] = a + (b - a) * (da / (da - db))
            m += 1
    total = 0.0
    for i in range(m):
        a = clipped[i] - x
        b = clipped[(i + 1) % m] - x
        la = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        lb = np.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
        if la <= 1e-300 or lb <= 1e-300:
            continue
        c0 = a[1] * b[2] - a[2] * b[1]
        c1 = a[2] * b[0] - a[0] * b[2]
        c2 = a[0] * b[1] - a[1] * b[0]
        sine = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if sine <= 1e-300 * la * lb:
            continue
        cosine = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        theta = np.arctan2(sine, cosine)
        total += theta * (n[0] * c0 + n[1] * c1 + n[2] * c2) / sine
    return abs(total) / (2.0 * np.pi)


@numba.njit(cache=True, parallel=True)
def _nee_kernel(origin, normal, corners, split, e_normal, importance, u, group, ptr, idx):
    """Per point and sample: the emitting side drawn (-1: none), the point on it and
    the weight F / p of the sample (F the side's form factor, p its probability),
    shared among the samples of its side that lie above the point's horizon.
    Point i weighs only the sides idx[ptr[group[i]]:ptr[group[i] + 1]] (ascending;
    walklib/lighting/reach.py), those its cell can see."""
    g, count = u.shape[0], u.shape[1]
    which = np.full((g, count), -1, dtype=np.int64)
    target = np.zeros((g, count, 3))
    weight = np.zeros((g, count))
    for i in numba.prange(g):
        first = ptr[group[i]]
        e = ptr[group[i] + 1] - first
        f = np.zeros(e)
        w = np.zeros(e)
        for q in range(e):
            j = idx[first + q]
            # The side must face the point
            d0 = origin[i] - corners[j, 0]
            if e_normal[j, 0] * d0[0] + e_normal[j, 1] * d0[1] + e_normal[j, 2] * d0[2] <= 0:
                continue
            f[q] = _form_factor(origin[i], normal[i], corners[j])
            w[q] = importance[j] * f[q]
        total = w.sum()
        if total <= 0:
            continue
        cdf = np.cumsum(w) / total
        # Systematic sampling: one draw per stratum of the cumulative importance
        js = np.empty(count, dtype=np.int64)
        q = 0
        for s in range(count):
            x = (s + u[i, s, 0]) / count
            while q < e - 1 and (cdf[q] < x or w[q] <= 0):
                q += 1
            js[s] = q
        s = 0
        while s < count:
            q = js[s]
            j = idx[first + q]
            run = s
            while run < count and js[run] == q:
                run += 1
            # The run's points on side j, jittered on a grid (a quad is two
            # triangles by area, as the shooter places its rays' origins)
            m = int(np.floor(np.sqrt(run - s)))
            above = 0
            for t in range(run - s):
                a, b = u[i, s + t, 1], u[i, s + t, 2]
                if t < m * m:
                    a = (t % m + a) / m
                    b = (t // m + b) / m
                corner = 1
                if a >= split[j]:
                    a = (a - split[j]) / max(1.0 - split[j], 1e-300)
                    corner = 3
                else:
                    a = a / max(split[j], 1e-300)
                r = np.sqrt(min(max(a, 0.0), 1.0))
                y = (corners[j, 0] * (1 - r) + corners[j, corner] * (r * (1 - b))
                     + corners[j, 2] * (r * b))
                d = y - origin[i]
                if normal[i, 0] * d[0] + normal[i, 1] * d[1] + normal[i, 2] * d[2] > 0:
                    which[i, s + t] = j
                    target[i, s + t] = y
                    above += 1
            for t in range(run - s):
                if which[i, s + t] == j:
                    weight[i, s + t] = f[q] / (w[q] / total) * (run - s) / above
            s = run
    return which, target, weight


@numba.njit(cache=True, parallel=True)
def _cosine_rays(origin, tangent, bitangent, normal, u, m):
    """Each point's rays: its origin (g * rays, 3) and jittered cosine-weighted
    directions on an m x m grid of the unit square (u: (g, rays, 2) jitter),
    r cos(phi) t + r sin(phi) b + sqrt(1 - u0) n, r = sqrt(u0), phi = 2 pi u1."""
    g, rays = u.shape[0], u.shape[1]
    starts = np.empty((g * rays, 3))
    dirs = np.empty((g * rays, 3))
    for i in numba.prange(g):
        for c in range(rays):
            u0 = (c % m + u[i, c, 0]) / m
            u1 = (c // m + u[i, c, 1]) / m
            r = np.sqrt(u0)
            phi = 2.0 * np.pi * u1
            x = r * np.cos(phi)
            y = r * np.sin(phi)
            z = np.sqrt(1.0 - u0)
            row = i * rays + c
            for k in range(3):
                starts[row, k] = origin[i, k]
                dirs[row, k] = x * tangent[i, k] + y * bitangent[i, k] + z * normal[i, k]
    return starts, dirs


@numba.njit(cache=True, parallel=True)
def _add_direct(which, weight, exitance, out):
    """out[i] += exitance[which[i, s]] * weight[i, s] over the samples s of point i."""
    g, count = which.shape
    k = exitance.shape[1]
    for i in numba.prange(g):
        for s in range(count):
            j = which[i, s]
            w = weight[i, s]
            if j < 0 or w == 0.0:
                continue
            for c in range(k):
                for ch in range(3):
                    out[i, c, ch] += exitance[j, c, ch] * w


@numba.njit(cache=True, parallel=True)
def _add_hits(hit, dirs, normal, table, rays, out):
    """out[i] += the mean over point i's rays of table[side met] (the side met is the
    back where the ray runs along the patch's normal)."""
    n = len(normal)
    g = out.shape[0]
    k = table.shape[1]
    for i in numba.prange(g):
        for r in range(i * rays, (i + 1) * rays):
            h = hit[r]
            if h < 0:
                continue
            facing = normal[h, 0] * dirs[r, 0] + normal[h, 1] * dirs[r, 1] + \
                normal[h, 2] * dirs[r, 2]
            s = h + n if facing > 0 else h
            for c in range(k):
                for ch in range(3):
                    out[i, c, ch] += table[s, c, ch] / rays


def gather_colours(colours: list[np.ndarray], diced, patches: shoot.Patches,
                   emission: np.ndarray, lights: list, values: np.ndarray, *, rays: int,
                   direct: int, seed: int, engine: str = "embree",
                   parent: np.ndarray | None = None, reach=None, owner=None) -> dict:
    """Replace the averaged vertex colours by gathered ones where they can be gathered.

    colours : per polygon (v, 2, k, 3), the averaged colours (changed in place)
    values  : (2, n, k, 3) the patches' radiosity (lm/m^2) to gather from
    lights  : the point-like and daylight emitters; their circuits keep the
        averaged colours
    parent  : where the mesh was refined, the shot patch of each of diced's patches
    reach, owner : as gather's
    Returns counts: points gathered and rays cast.
    """
    k = emission.shape[2]
    exitance = emission / np.maximum(patches.area, 1e-300)[None, :, None, None]
    mine = np.ones(k, bool)
    for light in lights:
        mine[light.circuit] = False
    lit = np.any(values[:, :, mine] > 0, axis=(2, 3))
    position, normal, side, polygon, vertex = gather_points(diced, patches, lit, parent)
    if not mine.any() or not len(position):
        return {"points": 0, "rays": 0}
    rng = np.random.default_rng([seed, 0x6A7E])
    reflected = np.maximum(values[:, :, mine] - exitance[:, :, mine], 0.0)
    irradiance = gather(patches, emission[:, :, mine], reflected, position, normal, rays=rays,
                        direct=direct, rng=rng, engine=engine, reach=reach, owner=owner)
    # The polygon's own exitance, averaged as before (uniform over an emitter)
    starts = np.concatenate([[0], np.cumsum([len(d.patches) for d in diced])]).astype(np.int64)
    first = starts[polygon] if parent is None else parent[starts[polygon]]
    rho = patches.rho[side, first]                                    # (g, 3)
    glowing = np.flatnonzero(np.any(exitance[side, first][:, mine] > 0, axis=(1, 2)))
    # rho E + own exitance, made in the irradiance's array (the own term is zero
    # but where the side glows)
    value = irradiance
    value *= rho[:, None, :]
    value += 0.0
    value[glowing] += exitance[side[glowing], first[glowing]][:, mine]
    columns = np.flatnonzero(mine)
    for i in np.unique(polygon):
        sel = polygon == i
        block = colours[i]
        for s in (0, 1):
            rows = sel & (side == s)
            if rows.any():
                block[np.ix_(vertex[rows], [s], columns)] = value[rows][:, None]
    m = max(1, int(np.sqrt(rays)))
    return {"points": len(position), "rays": len(position) * (m * m + direct)}
