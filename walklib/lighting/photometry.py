"""Photometric tables as the .circuit stores them: what each angle means, and checks.

A table (the `candela` of an "ies" distribution: an IES LM-63 file read by
formats/ies.py, or an EULUMDAT file read by formats/ldt.py and laid out as
LM-63 type C) gives candela on a grid of two angles. Its angles are
measured in the luminaire's frame: N, the photometric axis (the
emitter's direction; the nadir when it has none), L (the frame's first
axis: the luminaire's length, the 0 degree horizontal angle: the
emitter's `length_axis`, which dxf2circuit takes from the insert's X
axis, so that turning an insert about its aim turns the C0 plane with
it; where an emitter has none, the world axis least aligned with N, made
orthogonal to it, as walklib.geom.polygon's axis_frame gives) and
W = L x N (its width, the 90 degree horizontal angle: horizontal angles
run counterclockwise seen from above for a downlight, as LM-63-2002
defines type C and EULUMDAT its C planes; with L along +x, C90 is +y). A
direction d is

- type C (LM-63 type C, EULUMDAT's C-planes and gamma angles): vertical
  angle V from N, horizontal angle H about N from L towards W:
  d = sin V (cos H L + sin H W) + cos V N;
- type B (floodlights): polar axis W; V turns about it from N towards L,
  H is the angle out of that plane towards W:
  d = cos H (cos V N + sin V L) + sin H W;
- type A (automotive): polar axis L; H turns about it from N towards W,
  V is the angle out of that plane towards L:
  d = cos V (cos H N + sin H W) + sin V L.

So a type B table and a type A table describe light about N just as a
type C one does, and a type B file's (H, V) web is a type C web turned a
quarter about W. Symmetries follow the angle ranges (formats/ies.py checks
them): type C one horizontal angle (the same all round), 0..90 (mirrored
into each quadrant), 0..180 and 90..270 (mirrored about that plane),
0..360 (none); types A and B horizontal angles 0..90 are mirrored about
H = 0 (lateral symmetry), -90..90 none. Intensity is bilinear in the table
and zero outside its angles (type C vertical angles 0..90: no light above
the horizontal; types A and B cover the half of the sphere about N).

The flux of a table is the integral of that bilinear intensity over the
sphere, exactly (piecewise linear in one angle times the sine or cosine
of the other). The file's own numbers declare a flux too: an LM-63 file
its lamps' lumens (lamps x lumens per lamp x multiplier; absolute
photometry, lumens -1, declares none), an EULUMDAT file its luminaire's
(the lamps' flux x LOR). `flux_check` compares the two.

What an emitter sends: a schedule type's `lumens`, where the .lum gives
them (the table then gives only the shape); else the file's own flux
(`file_lumens`): the table's candela as they stand (times the candela
multiplier: absolute photometry's measured luminaire, or relative
photometry's luminaire with its rated lamps), times an LM-63 file's
ballast factor (and, up to LM-63-1995, its ballast-lamp photometric
factor). The TILT factor at the emitter's aim scales either.
"""
from __future__ import annotations

import math

import numpy as np

from formats import ies, ldt
from walklib.geom.polygon import axis_frame

TYPE_NAMES = {1: "C", 2: "B", 3: "A"}


def is_eulumdat(table: dict) -> bool:
    return table.get("standard") == ldt.STANDARD


def frame(direction, length_axis=None) -> np.ndarray:
    """(3, 3) rows L, W, N: the luminaire's frame for an emitter aimed along `direction`
    (None: the nadir), its 0 degree horizontal angle along `length_axis` (made
    orthogonal to N; None: axis_frame's choice of tangent).

    W = L x N, so that horizontal angles, measured from L towards W, run
    counterclockwise seen from above for a downlight (N the nadir), as LM-63
    defines type C angles and EULUMDAT its C planes: with L along +x, C90
    points along +y. The frame is left-handed (L x W = -N).
    """
    n_axis = np.asarray(direction if direction is not None else [0, 0, -1.0],
                        dtype=np.float64)
    n_axis = n_axis / np.linalg.norm(n_axis)
    l_axis = None
    if length_axis is not None:
        l_axis = np.asarray(length_axis, dtype=np.float64)
        l_axis = l_axis - (l_axis @ n_axis) * n_axis
        norm = np.linalg.norm(l_axis)
        l_axis = l_axis / norm if norm > 1e-9 else None
    if l_axis is None:
        l_axis = axis_frame(n_axis)[0]
    return np.stack([l_axis, np.cross(l_axis, n_axis), n_axis])


def length_axis_across(direction, candidates) -> list[float] | None:
    """The first of `candidates` (world vectors: an insert's X, then its Y) that is not
    along `direction`, made orthogonal to it and unit: an emitter's `length_axis`
    (None where every candidate lies along the aim)."""
    n_axis = np.asarray(direction, dtype=np.float64)
    n_axis = n_axis / np.linalg.norm(n_axis)
    for c in candidates:
        c = np.asarray(c, dtype=np.float64)
        size = float(np.linalg.norm(c))
        if size <= 0.0:
            continue
        across = c / size - (c @ n_axis / size) * n_axis
        norm = float(np.linalg.norm(across))
        if norm > 1e-6:
            # Components of rounding size (a cos 90 degrees) are written as 0
            across = np.where(np.abs(across / norm) < 1e-12, 0.0, across / norm)
            return [0.0 if x == 0.0 else float(x) for x in across / np.linalg.norm(across)]
    return None


def emitter_frame(emitter) -> np.ndarray:
    """(3, 3) rows L, W, N of a .circuit emitter (its direction and length_axis)."""
    return frame(emitter.direction, getattr(emitter, "length_axis", None))


def intensity(theta_deg: np.ndarray, phi_deg: np.ndarray, table: dict) -> np.ndarray:
    """(n,) candela of a table in the directions at angle theta from N and phi about it
    (from L towards W), degrees.

    Bilinear in the table, zero outside its angles.
    """
    v = np.asarray(table["vertical_angles"], dtype=np.float64)
    h = np.asarray(table["horizontal_angles"], dtype=np.float64)
    cd = np.asarray(table["candela"], dtype=np.float64) * float(table.get("multiplier", 1.0))
    kind = int(table.get("photometric_type", 1))
    if kind == 1:
        vertical, horizontal = theta_deg, _fold_c(phi_deg, h)
        inside = np.ones(len(theta_deg), dtype=bool)
    else:
        vertical, horizontal = _angles_ab(kind, np.radians(theta_deg), np.radians(phi_deg))
        if h[0] == 0.0:
            horizontal = np.abs(horizontal)
        inside = (horizontal >= h[0]) & (horizontal <= h[-1])
    # Interpolate along the horizontal angles, then the vertical ones
    if len(h) == 1:
        rows = np.broadcast_to(cd[0], (len(horizontal), len(v)))
    else:
        k = np.clip(np.searchsorted(h, horizontal, side="right") - 1, 0, len(h) - 2)
        f = np.clip((horizontal - h[k]) / (h[k + 1] - h[k]), 0.0, 1.0)[:, None]
        rows = (1 - f) * cd[k] + f * cd[k + 1]
    out = np.zeros(len(vertical))
    inside &= (vertical >= v[0]) & (vertical <= v[-1])
    if len(v) == 1:
        out[inside] = rows[inside, 0]
        return out
    k = np.clip(np.searchsorted(v, vertical, side="right") - 1, 0, len(v) - 2)
    f = np.clip((vertical - v[k]) / (v[k + 1] - v[k]), 0.0, 1.0)
    i = np.arange(len(vertical))
    value = (1 - f) * rows[i, k] + f * rows[i, k + 1]
    out[inside] = value[inside]
    return out


def _fold_c(phi_deg: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Type C horizontal angles folded into the table's range by its symmetry."""
    phi = np.mod(phi_deg, 360.0)
    if len(h) == 1:
        return np.zeros_like(phi)
    if h[0] == 90.0 and h[-1] == 270.0:
        phi = np.where(phi < 90.0, 180.0 - phi, phi)
        return np.where(phi > 270.0, 540.0 - phi, phi)
    if h[-1] <= 90.0:
        phi = np.where(phi > 180.0, 360.0 - phi, phi)
        return np.where(phi > 90.0, 180.0 - phi, phi)
    if h[-1] <= 180.0:
        return np.where(phi > 180.0, 360.0 - phi, phi)
    return phi


def _angles_ab(kind: int, theta: np.ndarray, phi: np.ndarray):
    """(vertical, horizontal) degrees of type B (kind 2) or A (kind 3) for the
    directions at theta from N and phi about it (radians)."""
    along_l = np.sin(theta) * np.cos(phi)
    along_w = np.sin(theta) * np.sin(phi)
    along_n = np.cos(theta)
    if kind == 2:
        return (np.degrees(np.arctan2(along_l, along_n)),
                np.degrees(np.arcsin(np.clip(along_w, -1.0, 1.0))))
    return (np.degrees(np.arcsin(np.clip(along_l, -1.0, 1.0))),
            np.degrees(np.arctan2(along_w, along_n)))


def local_angles(directions: np.ndarray, direction,
                 length_axis=None) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) degrees of world directions (n, 3) in the frame of an emitter aimed
    along `direction`, its 0 degree horizontal angle along `length_axis`."""
    local = np.asarray(directions, dtype=np.float64) @ frame(direction, length_axis).T
    theta = np.degrees(np.arccos(np.clip(local[:, 2], -1.0, 1.0)))
    return theta, np.degrees(np.arctan2(local[:, 1], local[:, 0]))


# ---------------------------------------------------------------- flux

def flux(table: dict) -> float:
    """The table's flux (lm): its bilinear intensity integrated over the sphere."""
    v = np.radians(np.asarray(table["vertical_angles"], dtype=np.float64))
    h = np.radians(np.asarray(table["horizontal_angles"], dtype=np.float64))
    cd = np.asarray(table["candela"], dtype=np.float64) * float(table.get("multiplier", 1.0))
    kind = int(table.get("photometric_type", 1))
    if kind == 1:
        # Over each C-plane range (radians), times the copies its symmetry makes
        if len(h) == 1:
            around = 2.0 * math.pi * cd[0]
        else:
            copies = 360.0 / math.degrees(h[-1] - h[0])
            around = copies * _trapezoid(cd, h, axis=0)
        return _weighted(around, v, np.sin)
    # Types A, B: integrate across the turning angle, then over the polar latitude
    copies = 2.0 if h[0] == 0.0 else 1.0
    if kind == 2:      # V turns about W, H is the latitude towards W
        across = _trapezoid(cd, v, axis=1) if len(v) > 1 else np.zeros(len(h))
        return copies * _weighted(across, h, np.cos)
    across = _trapezoid(cd, h, axis=0) if len(h) > 1 else np.zeros(len(v))
    return copies * _weighted(across, v, np.cos)


def _trapezoid(values: np.ndarray, x: np.ndarray, axis: int) -> np.ndarray:
    """The trapezoid rule along one axis of a table (exact for what is linear there)."""
    values = np.moveaxis(values, axis, 0)
    dx = np.diff(x)[:, None]
    return (0.5 * (values[1:] + values[:-1]) * dx).sum(axis=0)


def _weighted(f: np.ndarray, t: np.ndarray, weight) -> float:
    """Exactly the integral of f (piecewise linear through (t, f)) times sin or cos of t."""
    if len(t) < 2:
        return 0.0
    a, b = t[:-1], t[1:]
    fa, slope = f[:-1], np.diff(f) / np.diff(t)
    if weight is np.sin:
        total = fa * (np.cos(a) - np.cos(b)) + slope * (-(b - a) * np.cos(b) + np.sin(b)
                                                         - np.sin(a))
    else:
        total = fa * (np.sin(b) - np.sin(a)) + slope * ((b - a) * np.sin(b) + np.cos(b)
                                                         - np.cos(a))
    return float(total.sum())


def declared(table: dict) -> tuple[float | None, str]:
    """The flux the file's own numbers declare, and what it is (None: none declared)."""
    if is_eulumdat(table):
        return ldt.declared_lumens(table), "lamp flux x LOR"
    if table["lumens_per_lamp"] == -1:
        return None, "absolute photometry"
    return (table["lamps"] * table["lumens_per_lamp"] * table["multiplier"],
            "lamps x lumens per lamp x multiplier")


def flux_check(table: dict, tolerance: float) -> tuple[float, float | None, str, bool]:
    """(table flux lm, declared lm or None, what is declared, whether they agree).

    An EULUMDAT table must give its declared luminaire flux within
    `tolerance` (a fraction). An LM-63 file declares its lamps' lumens, of
    which a luminaire sends its efficiency's share: its table must not give
    more than the lamps by over `tolerance`; absolute photometry always agrees.
    """
    got = flux(table)
    want, what = declared(table)
    if want is None:
        return got, None, what, True
    if is_eulumdat(table):
        return got, want, what, abs(got - want) <= tolerance * want
    return got, want, what, got <= (1.0 + tolerance) * want


def file_lumens(table: dict) -> tuple[float, str]:
    """(lm, how) the file itself gives its luminaire: the table's flux (its candela
    times the multiplier), times an LM-63 file's ballast factor (and ballast-lamp
    photometric factor up to LM-63-1995). An EULUMDAT file has no ballast factor."""
    got = flux(table)
    if is_eulumdat(table):
        return got, "the table's flux"
    factor = ies.ballast(table)
    how = ("absolute photometry" if table["lumens_per_lamp"] == -1 else "the table's flux")
    if factor != 1.0:
        how += f" x ballast factor {factor:g}"
    return got * factor, how


def describe(table: dict) -> str:
    """A table in a few words: its standard, type and symmetry (for summaries)."""
    if is_eulumdat(table):
        return f"EULUMDAT, symmetry {table['symmetry']} ({ldt.SYMMETRIES[table['symmetry']]})"
    h = table["horizontal_angles"]
    tilt = "TILT=NONE" if "tilt" not in table else \
        f"TILT {'file ' + table['tilt']['file'] if 'file' in table['tilt'] else 'INCLUDE'}"
    planes = "one horizontal angle" if len(h) == 1 else f"horizontal {h[0]:g}..{h[-1]:g}"
    return f"{table['standard']} type {TYPE_NAMES[table['photometric_type']]}, {planes}, {tilt}"


# ---------------------------------------------------------------- size, tilt, illuminance

def opening(table: dict) -> tuple[str, str, float, float]:
    """(shape, footprint "point" | "rectangle" | "ellipse", length m, width m) of the
    luminous opening: length along L, width along W."""
    return ldt.opening(table) if is_eulumdat(table) else ies.opening(table)


def tilt_factor(table: dict, direction, length_axis=None) -> float:
    """The TILT multiplying factor of a luminaire aimed along `direction` (1 without TILT).

    The tilt angle is how far the lamp is turned from its photometered
    position: for lamp-to-luminaire geometry 1 (lamp vertical) the angle of
    the photometric axis N from the nadir; for 2 and 3 (lamp horizontal in
    the 0-180 or 90-270 plane) the angle of L or W from the horizontal.
    Linear between the file's angles, its end factors beyond them.
    """
    tilt = table.get("tilt")
    if not tilt:
        return 1.0
    rows = frame(direction, length_axis)
    if tilt["geometry"] == 1:
        angle = math.degrees(math.acos(max(-1.0, min(1.0, -float(rows[2, 2])))))
    else:
        along = rows[0] if tilt["geometry"] == 2 else rows[1]
        angle = math.degrees(math.asin(min(1.0, abs(float(along[2])))))
    return float(np.interp(angle, tilt["angles"], tilt["factors"]))


def illuminance(table: dict, lumens: float, position, direction, points: np.ndarray,
                normal, length_axis=None) -> np.ndarray:
    """(n,) lx at points (n, 3, metres) on a surface of unit `normal` from a point
    emitter of `lumens` with this table (aimed along `direction`, its 0 degree
    horizontal angle along `length_axis`): I cos(incidence) / r^2, the table scaled
    to send `lumens` (as radiosity scales it)."""
    to_points = np.asarray(points, dtype=np.float64) - np.asarray(position, dtype=np.float64)
    r2 = np.einsum("ij,ij->i", to_points, to_points)
    d = to_points / np.sqrt(r2)[:, None]
    theta, phi = local_angles(d, direction, length_axis)
    cd = intensity(theta, phi, table) * (lumens / flux(table))
    cos_in = np.clip(-(d @ np.asarray(normal, dtype=np.float64)), 0.0, None)
    return cd * cos_in / r2
