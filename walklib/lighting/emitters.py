"""Emitters: how much light each one sends, and in which directions.

An emitter of the .circuit sends its `lumens` in its `color`: the RGB power
is lumens * color / Y(color), with Y the luminance weights, so that the
luminance of what it sends is its luminous flux whatever its tint.

- area emitters (diffuse) send it from the front side of their polygons,
  shared by area, cosine-weighted (the patches shoot it like reflected
  light);
- point emitters send it equally in every direction;
- spot emitters send it inside the falloff cone about their direction:
  full intensity inside the hotspot, falling to zero at the falloff as
  ((cos t - cos f) / (cos h - cos f)) ** exponent;
- photometric emitters ("ies": an IES LM-63 or EULUMDAT file) follow their
  candela table, read in the luminaire's frame by walklib/lighting/
  photometry.py (types A, B and C, their symmetries): the photometric axis
  along the emitter's direction (the nadir, -Z when none is given), the
  0 degree horizontal angle along its length_axis (the insert's X, so
  that an insert turned about its aim turns the table with it; where it
  has none, the world axis least aligned with the photometric axis).
  The table gives the shape; its scale is set so that the emitter sends
  its `lumens`. Their rays leave from the luminous opening the table
  gives (a rectangle or an ellipse across the axis, `origins`), a point
  where it gives none;
- sky and sun emitters send daylight, which comes in through their
  apertures (walklib/lighting/daylight.py).

Directions are sampled uniformly over the solid angle the distribution can
reach (stratified), and each ray carries a weight proportional to the
intensity in its direction; the weights of one emitter's rays sum to 1, so
its power is sent exactly.
"""
from __future__ import annotations

import numpy as np

from walklib.geom.polygon import axis_frame
from walklib.lighting import photometry

LUMINANCE_RGB = np.array([0.2126, 0.7152, 0.0722])
POINT_KINDS = ("point", "spot")


def rgb_power(lumens: float, color) -> np.ndarray:
    """(3,) float: RGB power (lm) whose luminance is `lumens`."""
    c = np.asarray(color, dtype=np.float64)
    y = float(c @ LUMINANCE_RGB)
    if y <= 0.0:
        return np.zeros(3)
    return lumens * c / y


def stratified(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) jittered points of [0, 1)^2: an m x m grid, the rest uniform."""
    m = int(np.sqrt(n))
    u = rng.random((n, 2))
    j = np.arange(m * m)
    u[:m * m, 0] = (j % m + u[:m * m, 0]) / m
    u[:m * m, 1] = (j // m + u[:m * m, 1]) / m
    return u


def directions(emitter, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n sampled directions of a point-like emitter and their weights.

    Returns (directions (n, 3) float unit, weights (n,) float summing to 1).
    """
    kind = emitter.distribution.get("kind", "diffuse")
    axis = np.asarray(emitter.direction if emitter.direction is not None else [0, 0, -1.0],
                      dtype=np.float64)
    world_from_light = (photometry.emitter_frame(emitter) if kind == "ies"
                        else axis_frame(axis))
    cos_min = -1.0
    if kind == "spot" or (kind == "diffuse" and emitter.type == "spot"):
        cos_min = np.cos(np.radians(0.5 * emitter.distribution.get("falloff", 180.0)))
    # Sample the cap cos(theta) >= cos_min uniformly in solid angle
    u = stratified(n, rng)
    cos_t = 1.0 - u[:, 0] * (1.0 - cos_min)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * np.pi * u[:, 1]
    local = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=1)
    d_world = local @ world_from_light
    # Weight each direction by the intensity there
    if kind == "spot":
        intensity = spot_intensity(cos_t, emitter.distribution)
    elif kind == "ies":
        intensity = photometry.intensity(np.degrees(np.arccos(np.clip(cos_t, -1, 1))),
                                         np.degrees(phi), emitter.distribution["candela"])
    else:
        intensity = np.ones(n)
    total = intensity.sum()
    if total <= 0.0:
        return d_world, np.zeros(n)
    return d_world, intensity / total


def spot_intensity(cos_t: np.ndarray, dist: dict) -> np.ndarray:
    """(n,) relative intensity of a spot at angles with cosines cos_t from its axis."""
    cos_h = np.cos(np.radians(0.5 * dist.get("hotspot", 0.0)))
    cos_f = np.cos(np.radians(0.5 * dist.get("falloff", 180.0)))
    if cos_h - cos_f <= 1e-12:
        return (cos_t >= cos_f).astype(np.float64)
    ramp = np.clip((cos_t - cos_f) / (cos_h - cos_f), 0.0, 1.0)
    return ramp ** float(dist.get("exponent", 1.0))


def origins(emitter, n: int, meters_per_unit: float):
    """Where the n rays of a point-like emitter leave: (3,) its position, or (n, 3)
    points spread over the luminous opening of its photometric table.

    The opening lies across the photometric axis, centred on the position,
    its length along the frame's first axis; the points are stratified over
    it and shuffled (so that they do not follow the directions' strata), from
    a generator of the emitter's own (its id), so that the other emitters'
    sampling is the same whatever the openings.
    """
    position = np.asarray(emitter.position, dtype=np.float64)
    if emitter.distribution.get("kind") != "ies":
        return position
    _, kind, length, width = photometry.opening(emitter.distribution["candela"])
    if kind == "point" or length == width == 0.0:
        return position
    rng = np.random.default_rng([0x0BE11, emitter.id])
    u = stratified(n, rng)[rng.permutation(n)]
    if kind == "rectangle":
        along, across = (u[:, 0] - 0.5) * length, (u[:, 1] - 0.5) * width
    else:
        r = np.sqrt(u[:, 0])
        along = 0.5 * length * r * np.cos(2.0 * np.pi * u[:, 1])
        across = 0.5 * width * r * np.sin(2.0 * np.pi * u[:, 1])
    rows = photometry.emitter_frame(emitter)
    return position + (along[:, None] * rows[0] + across[:, None] * rows[1]) / meters_per_unit
