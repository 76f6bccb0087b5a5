"""Photometric files the project writes itself: distributions known in closed form.

Three luminous intensity distributions, each a function of the direction
d = (dL, dW, dN) in the luminaire's frame (walklib/lighting/photometry.py:
N the photometric axis, L the 0 degree horizontal angle, W = L x N), with
peak intensity I0:

- `lambertian`: I = I0 max(0, dN); flux pi I0;
- `spot(n)`: I = I0 max(0, dN)^n, a cosine-power spot; flux 2 pi I0 / (n + 1);
- `wall_washer`: I = I0 max(0, dN) (1 + dL), throwing its light towards +L
  (none at grazing towards -L); flux pi I0 (the dL term integrates to 0).

Under a luminaire at height h aimed at the nadir, a point of a horizontal
plane at angle t from the axis gets E = I(d) cos^3 t / h^2.

`ies_text` tabulates a distribution as an IES LM-63 file of photometric
type A, B or C, `ldt_text` as an EULUMDAT file of any symmetry indicator;
`write_set` writes one file of each kind into a folder (with a .lum-ready
list of types), for trying the chain on photometric fixtures:

    .venv/bin/python samples/photometry.py OUTDIR
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

LUMENS = 1000.0                     # the flux each written file's table gives


def lambertian(dl, dw, dn):
    return np.maximum(0.0, dn)


def spot(n: float):
    """The cosine-power spot of exponent n."""
    def shape(dl, dw, dn):
        return np.maximum(0.0, dn) ** n
    shape.flux_per_peak = 2.0 * math.pi / (n + 1.0)
    return shape


def wall_washer(dl, dw, dn):
    return np.maximum(0.0, dn) * (1.0 + dl)


lambertian.flux_per_peak = math.pi
wall_washer.flux_per_peak = math.pi


def peak(shape, lumens: float = LUMENS) -> float:
    """I0 (cd) for which `shape` sends `lumens`."""
    return lumens / shape.flux_per_peak


def direction(kind: str, h_deg, v_deg):
    """(dL, dW, dN) of the (horizontal, vertical) angles of photometric type kind."""
    h, v = np.radians(h_deg), np.radians(v_deg)
    if kind == "C":
        return np.sin(v) * np.cos(h), np.sin(v) * np.sin(h), np.cos(v)
    if kind == "B":
        return np.cos(h) * np.sin(v), np.sin(h), np.cos(h) * np.cos(v)
    return np.sin(v), np.cos(v) * np.sin(h), np.cos(v) * np.cos(h)


def _numbers(values, per_line: int = 10) -> str:
    values = [f"{x:.6g}" for x in values]
    return "\n".join(" ".join(values[k:k + per_line]) for k in range(0, len(values), per_line))


def ies_text(shape, kind: str = "C", horizontal=(0.0,), vertical=None,
             lumens: float = LUMENS, efficiency: float | None = None,
             standard: str = "IESNA:LM-63-2002", tilt: str = "NONE", opening=(0.0, 0.0, 0.0),
             multiplier: float = 1.0) -> str:
    """An LM-63 file of `shape` scaled to send `lumens`, photometric type kind.

    efficiency : None writes absolute photometry (lumens -1); else the
                 lumens per lamp are lumens / efficiency (one lamp)
    tilt       : the text after TILT= and, for INCLUDE, the four tilt records
    opening    : (width, length, height) of the luminous opening, metres
    multiplier : the candela multiplier (the values written are divided by it)
    """
    if vertical is None:
        vertical = np.arange(0.0, 90.01, 2.5) if kind == "C" else np.arange(-90.0, 90.01, 2.5)
    i0 = peak(shape, lumens)
    h, v = np.meshgrid(np.asarray(horizontal, float), np.asarray(vertical, float),
                       indexing="ij")
    table = i0 * shape(*direction(kind, h, v)) / multiplier
    per_lamp = -1.0 if efficiency is None else lumens / efficiency
    code = {"C": 1, "B": 2, "A": 3}[kind]
    w, length, height = opening
    return (f"{standard}\n[TEST] {getattr(shape, '__name__', 'spot')} type {kind}\n"
            "[MANUFAC] the walkthrough project\n"
            f"TILT={tilt}\n"
            f"1 {per_lamp:.6g} {multiplier:g} {len(vertical)} {len(horizontal)} {code} 2 "
            f"{w:g} {length:g} {height:g}\n1.0 1.0 20\n"
            f"{_numbers(vertical)}\n{_numbers(horizontal)}\n"
            + "\n".join(_numbers(row) for row in table) + "\n")


LDT_PLANES = {0: (0.0, 360.0), 1: (0.0, 0.0), 2: (0.0, 180.0), 3: (270.0, 450.0),
              4: (0.0, 90.0)}


def ldt_text(shape, symmetry: int = 1, c_step: float = 15.0, g_step: float = 2.5,
             lumens: float = LUMENS, lor: float = 80.0, area_mm=(0.0, 0.0)) -> str:
    """An EULUMDAT file of `shape`: its luminaire flux `lumens`, its lamps'
    lumens / (lor / 100), the stored planes of symmetry indicator `symmetry`."""
    mc = int(round(360.0 / c_step))
    c_angles = [k * c_step for k in range(mc)]
    gamma = np.arange(0.0, 180.01, g_step)
    first, last = LDT_PLANES[symmetry]
    stored = c_angles if symmetry == 0 else list(np.arange(first, last + 0.01, c_step))
    lamp_lumens = lumens / (lor / 100.0)
    i0 = peak(shape, lumens)
    rows = [i0 * shape(*direction("C", np.full_like(gamma, c), gamma)) * 1000.0 / lamp_lumens
            for c in stored]
    head = ["the walkthrough project", "1" if symmetry == 1 else "3", str(symmetry),
            str(mc), f"{c_step:g}", str(len(gamma)), f"{g_step:g}", "report 0",
            f"{getattr(shape, '__name__', 'spot')} symmetry {symmetry}", "0",
            "test.ldt", "2000-01-01", "620", "620", "50",
            f"{area_mm[0]:g}", f"{area_mm[1]:g}", "0", "0", "0", "0", "100",
            f"{lor:g}", "1.0", "0", "1",
            "1", "LED module", f"{lamp_lumens:.6g}", "3000", "80", "20"]
    ratios = ["0.5"] * 10
    lines = (head + ratios + [f"{c:g}" for c in c_angles] + [f"{g:g}" for g in gamma]
             + [f"{x:.6g}" for row in rows for x in row])
    return "\r\n".join(lines) + "\r\n"


def write_set(outdir: str) -> list[dict]:
    """One file of each kind in outdir; the .lum type records that use them."""
    files = {
        "lambert-c.ies": ies_text(lambertian, "C", efficiency=0.8),
        "spot-b.ies": ies_text(spot(8.0), "B", horizontal=np.arange(0.0, 90.01, 2.5)),
        "washer-a.ies": ies_text(wall_washer, "A", horizontal=np.arange(0.0, 90.01, 2.5),
                                 standard="IES:LM-63-2019"),
        "washer-c.ies": ies_text(wall_washer, "C", horizontal=np.arange(0.0, 180.01, 7.5),
                                 opening=(-0.15, -0.15, 0.0)),
        "lambert.ldt": ldt_text(lambertian, 1, area_mm=(600.0, 600.0)),
        "spot.ldt": ldt_text(spot(8.0), 4),
        "washer.ldt": ldt_text(wall_washer, 2),
    }
    os.makedirs(outdir, exist_ok=True)
    for name, text in files.items():
        with open(os.path.join(outdir, name), "w", newline="") as f:
            f.write(text)
    return [{"type": os.path.splitext(name)[0], "file": name} for name in files]


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    for t in write_set(out):
        print(f"{out}/{t['file']}", file=sys.stderr)
