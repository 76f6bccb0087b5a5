"""An a-posteriori estimate of a solution's own error, from two independent halves.

radiosity solves the model twice with independent samples (half the rays
each, walklib/lighting/patches.py) and writes their mean. What the display
shows at a point is the vertex colours interpolated over the patch that
holds it; its error has three parts, each estimated per patch side:

- noise: half the difference of the two halves at the patch's vertices,
  squared and averaged over its corners (the variance of their mean);
- interpolation: how far the interpolated colour at the patch's centre
  (the mean of its corners, where a linear interpolant strays furthest)
  lies from the light gathered at the centre itself
  (walklib/lighting/gather.py, with a quarter of the vertices' rays), less
  the noise of both in quadrature, where the vertex colours are gathered;
- residual: half the ambient term that stands in for the unshot power (the
  term is a good guess of what that power adds, not an exact one).

The three add in quadrature; relative to the patch's value (over the
patches at least 0.1 of the circuit's mean, where a relative error means
something), weighted by area: the RMS and the 95th percentile per circuit.
Over all circuits, the RMS of theirs and the largest 95th percentile, so
that shards (--circuits) merge exactly.
"""
from __future__ import annotations

import numpy as np

from walklib.lighting import gather, shoot

BRIGHT_FLOOR = 0.1
RESIDUAL_SHARE = 0.5


def _corners(diced) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per polygon: its patches' corner vertex indices (p, 4) (a triangle repeating
    its last corner) and how many distinct corners each has (p,)."""
    at, count = [], []
    for d in diced:
        at.append(np.array([ids + [ids[-1]] * (4 - len(ids)) for ids in d.patches],
                           dtype=np.int64).reshape(-1, 4))
        count.append(np.array([len(ids) for ids in d.patches], dtype=np.int64))
    return at, count


def _mean_over_corners(per_vertex: list[np.ndarray], at, count) -> np.ndarray:
    """(n, ...) the mean over each patch's distinct corners of per-vertex values
    (per polygon (v, ...)), all polygons' patches in order."""
    out = []
    for values, a, c in zip(per_vertex, at, count):
        total = values[a[:, 0]] + values[a[:, 1]] + values[a[:, 2]]
        four = c == 4
        total[four] += values[a[four, 3]]
        out.append(total / c.reshape((-1,) + (1,) * (total.ndim - 1)))
    return np.concatenate(out) if out else np.zeros((0,))


def vertex_noise(first: list[np.ndarray], second: list[np.ndarray]) -> list[np.ndarray]:
    """Per polygon (v, 2, k): the squared half difference of two halves' vertex
    colours' luminance, ((Y_a - Y_b) / 2)^2: what `estimate` takes of the halves."""
    return [(shoot.luminance(a - b) / 2.0) ** 2 for a, b in zip(first, second)]


def estimate(diced, patches: shoot.Patches, emission: np.ndarray, lights: list,
             values: np.ndarray, ambient: np.ndarray | None, noise: list[np.ndarray],
             colours: list[np.ndarray], *, rays: int, direct: int, seed: int,
             engine: str = "embree", parent: np.ndarray | None = None,
             area: np.ndarray | None = None, reach=None, owner=None) -> dict:
    """The error estimate of a solution written as the mean of two halves.

    values  : (2, n, k, 3) the written patch values (lm/m^2)
    ambient : (2, n, k, 3) the ambient term they include, or None
    noise   : vertex_noise of the two halves' vertex colours, per polygon (v, 2, k)
    colours : the written vertex colours (their mean)
    rays, direct : the vertices' gather rays (0: the colours were averaged, not
        gathered, and the interpolation part is not estimated)
    parent, area : where the mesh was refined (walklib/lighting/refine.py), the
        shot patch each of diced's patches came from and its area (None: diced's
        patches are the shot patches)
    reach, owner : the cells' visibility for the direct light (gather.gather's)
    Returns lists per circuit ("rms", "p95", "noise", "interpolation",
    "residual": RMS of each part) and over all circuits ("all_rms", "all_p95").
    """
    k = values.shape[2]
    if parent is None:
        parent, area = np.arange(len(patches)), patches.area
    at, count = _corners(diced)
    # (2, n, k) luminance of what the display shows at each patch's centre
    shown = _mean_over_corners([shoot.luminance(c) for c in colours], at, count)
    shown = np.moveaxis(shown, 1, 0)
    noise2 = np.moveaxis(_mean_over_corners(noise, at, count), 1, 0)
    interp2 = np.zeros_like(noise2)
    if rays > 0:
        interp2 = _interpolation(diced, patches, emission, lights, values, shown, noise2,
                                 rays=rays, direct=direct, seed=seed, engine=engine,
                                 parent=parent, reach=reach, owner=owner)
    resid2 = np.zeros_like(noise2)
    if ambient is not None:
        resid2 = (RESIDUAL_SHARE * shoot.luminance(ambient[:, parent])) ** 2
    rms, p95, parts = [], [], {"noise": [], "interpolation": [], "residual": []}
    for c in range(k):
        value = shown[:, :, c]
        lit = value > 0
        if not lit.any():
            rms.append(0.0)
            p95.append(0.0)
            for v in parts.values():
                v.append(0.0)
            continue
        weight = np.broadcast_to(area, value.shape)
        mean = float((weight * value)[lit].sum() / weight[lit].sum())
        bright = value >= BRIGHT_FLOOR * mean
        w = weight[bright] / weight[bright].sum()
        rel = {name: part[:, :, c][bright] / value[bright] ** 2
               for name, part in (("noise", noise2), ("interpolation", interp2),
                                  ("residual", resid2))}
        total = rel["noise"] + rel["interpolation"] + rel["residual"]
        rms.append(float(np.sqrt(w @ total)))
        order = np.argsort(total, kind="stable")
        cdf = np.cumsum(w[order])
        p95.append(float(np.sqrt(total[order][min(len(order) - 1,
                                                  int(np.searchsorted(cdf, 0.95)))])))
        for name in parts:
            parts[name].append(float(np.sqrt(w @ rel[name])))
    return {"rms": rms, "p95": p95, **parts,
            "all_rms": float(np.sqrt(np.mean(np.square(rms)))) if rms else 0.0,
            "all_p95": float(max(p95, default=0.0))}


def _interpolation(diced, patches, emission, lights, values, shown, noise2, *, rays, direct,
                   seed, engine, parent, reach=None, owner=None) -> np.ndarray:
    """(2, n, k) the squared interpolation error at each of diced's patches' centres,
    noise taken out (parent: the shot patch each came from)."""
    n, k = len(parent), values.shape[2]
    mine = np.ones(k, bool)
    for light in lights:
        mine[light.circuit] = False
    out = np.zeros((2, n, k))
    if not mine.any():
        return out
    exitance = emission / np.maximum(patches.area, 1e-300)[None, :, None, None]
    lit = np.any(values[:, parent][:, :, mine] > 0, axis=(2, 3))
    reflects = patches.rho.max(axis=2)[:, parent] > 0
    side, leaf = np.nonzero(lit & reflects)
    if not len(leaf):
        return out
    patch = parent[leaf]
    at, count = _corners(diced)
    centre = _mean_over_corners([d.vertices for d in diced], at, count)[leaf]
    normal = patches.normal[patch] * np.where(side == 0, 1.0, -1.0)[:, None]
    reflected = np.maximum(values[:, :, mine] - exitance[:, :, mine], 0.0)
    rng = np.random.default_rng([seed, 0xCE47])
    irradiance = gather.gather(patches, emission[:, :, mine], reflected, centre, normal,
                               rays=max(1, rays // 4), direct=max(1, direct // 4), rng=rng,
                               engine=engine, reach=reach, owner=owner)
    here = patches.rho[side, patch][:, None, :] * irradiance + exitance[side, patch][:, mine]
    d2 = (shoot.luminance(here) - shown[side, leaf][:, mine]) ** 2
    # The centre's gather has four times the variance of a vertex's; the mean of
    # the corners about a quarter of theirs
    noise = noise2[side, leaf][:, mine]
    out[side[:, None], leaf[:, None], np.flatnonzero(mine)[None, :]] = \
        np.maximum(d2 - 4.0 * noise - 0.25 * noise, 0.0)
    return out
