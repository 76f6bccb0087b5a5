"""What lies beyond the model: the daylight circuits' sky and ground.

A view that meets no polygon looks out of the model. Where the model has
daylight circuits (the SKY and SUN circuits dxf2circuit adds, schemas/
circuit.md), what it sees there is that daylight's sky above the horizon
and the ground it lights below, each scaled by its circuit's level like any
other light: `render --sky MODEL.circuit` draws it, so that a doorway or
an open side shows the outside the model is lit by rather than a void. The
sky's luminance in each direction is walklib.lighting.daylight's (the CIE
sky of the circuit, the ground of reflectance rho_g lit by the sky, and by
the sun for the sun's circuit); the sun's disc itself is not drawn. A
luminance L is drawn as the exitance pi L of a surface that bright, on the
display file's scale (lm/m^2), so exposure treats both alike.
"""
from __future__ import annotations

import math

import numpy as np

from formats import circuit, display
from walklib.lighting import daylight

DAYLIGHT = ("sky", "sun")


class Outside:
    """The light beyond the model: (display circuit slot, daylight emitter) terms."""

    def __init__(self, terms: list[tuple[int, circuit.Emitter]]):
        self.terms = terms

    @classmethod
    def of(cls, cf: circuit.CircuitFile, df: display.DisplayFile) -> "Outside | None":
        """The daylight emitters of cf whose circuits the display file has (by name),
        None where there is none."""
        slot = {c["name"]: i for i, c in enumerate(df.circuits)}
        name = {c.id: c.name for c in cf.circuits}
        terms = [(slot[name[e.circuit]], e) for e in cf.emitters
                 if e.type in DAYLIGHT and name.get(e.circuit) in slot]
        return cls(terms) if terms else None

    def colours(self, directions: np.ndarray, levels) -> np.ndarray:
        """(n, 3) float32 exitance-scale colour seen along unit world directions (n, 3)
        at the circuits' levels."""
        out = np.zeros((len(directions), 3))
        for i, e in self.terms:
            level = float(levels[i])
            if level != 0.0:
                seen = daylight.diffuse_luminance(e, directions)
                out += (level * math.pi) * seen[:, None] * np.asarray(e.color, dtype=np.float64)
        return out.astype(np.float32)


def view_directions(cam, pixels: np.ndarray, jitter=(0.0, 0.0)) -> np.ndarray:
    """(n, 2) (row, column) pixels of a camera: (n, 3) unit world directions through
    their sample points (the pixel's centre moved by jitter, as the rasteriser
    samples it)."""
    rows, cols = pixels[:, 0].astype(np.float64), pixels[:, 1].astype(np.float64)
    x = (cols + 0.5 + jitter[0]) / cam.width * 2.0 - 1.0
    y = 1.0 - (rows + 0.5 + jitter[1]) / cam.height * 2.0
    p = np.asarray(cam.clip_from_camera, dtype=np.float64)
    local = np.stack([(x + p[0, 2]) / p[0, 0], (y + p[1, 2]) / p[1, 1],
                      -np.ones_like(x)], axis=1)
    world = local @ np.asarray(cam.camera_from_world, dtype=np.float64)[:3, :3]
    return world / np.linalg.norm(world, axis=1)[:, None]
