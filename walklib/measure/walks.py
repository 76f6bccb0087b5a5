"""Whole walks of real and sample models: what lit them, what they cost, how the frames look.

`make M.walk` is run for a model from its DXF alone (and, for a sample, the
viewer path, luminaire schedule and surface map its generator writes), in a
folder of its own; this module reads what came out:

- the lighting chosen, and why: dxf2circuit's own lines on stderr
  ("generated luminaires: on (...)", "daylight: on (...)") and the
  .circuit's circuits and emitters by kind;
- the exit status, the wall time and the peak memory of the whole make;
- the frames: the share of near-black pixels (brightest channel under 2% of
  full scale, NEAR_BLACK) and of saturated ones (brightest channel at 98%
  or more, SATURATED), averaged over at most MAX_FRAMES frames spread along
  the path.

`contact_sheet` lays one frame of each model side by side, named.
"""
from __future__ import annotations

import glob
import os
import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import OpenImageIO as oiio

from formats import circuit

NEAR_BLACK = 0.02
SATURATED = 0.98
MAX_FRAMES = 200
CHOICE = re.compile(r"^dxf2circuit: (generated luminaires|daylight): (on|off) \((.*)\)$")


@dataclass
class Walk:
    """One model's walk: name, exit status, wall seconds, peak MB, what lit it, frames."""

    name: str
    status: int
    seconds: float
    megabytes: float
    choices: dict = field(default_factory=dict)     # "generated luminaires"/"daylight" -> text
    circuits: int = 0
    emitters: Counter = field(default_factory=Counter)
    frames: int = 0
    near_black: float = float("nan")
    saturated: float = float("nan")
    sample_frame: str | None = None

    def lighting(self) -> str:
        """A short account of the light: emitters by kind, and the automatic choices."""
        kinds = ", ".join(f"{n} {k}" for k, n in sorted(self.emitters.items())) or "none"
        said = "; ".join(f"{k} {v}" for k, v in self.choices.items())
        return f"{self.circuits} circuits ({kinds})" + (f"; {said}" if said else "")


def choices(log: str) -> dict:
    """dxf2circuit's automatic lighting choices from a walk's log: {what: 'on (why)'}."""
    out = {}
    for line in log.splitlines():
        m = CHOICE.match(line.strip())
        if m:
            out[m.group(1)] = f"{m.group(2)} ({m.group(3)})"
    return out


def emitter_kinds(circuit_path: str) -> tuple[int, Counter]:
    """(circuits, emitters by type) of a .circuit file."""
    cf = circuit.read(circuit_path)
    return len(cf.circuits), Counter(e.type for e in cf.emitters)


def frame_shares(folder: str, max_frames: int = MAX_FRAMES) -> tuple[int, float, float, str | None]:
    """(frames, near-black share, saturated share, a representative frame) of a folder of
    frame.NNNN.png: shares of pixels by their brightest channel, averaged over at most
    max_frames frames evenly spread; the representative frame is a third of the way in."""
    files = sorted(glob.glob(os.path.join(folder, "frame.*.png")))
    if not files:
        return 0, float("nan"), float("nan"), None
    picked = [files[i] for i in np.unique(np.linspace(0, len(files) - 1,
                                                      min(max_frames, len(files))).astype(int))]
    black = saturated = 0.0
    for name in picked:
        top = read_rgb(name).max(axis=2)
        black += float((top < NEAR_BLACK).mean())
        saturated += float((top >= SATURATED).mean())
    return (len(files), black / len(picked), saturated / len(picked),
            files[len(files) // 3])


def read_rgb(name: str) -> np.ndarray:
    """(h, w, 3) float in 0..1 of an 8-bit image file."""
    image = oiio.ImageInput.open(name)
    if image is None:
        raise OSError(f"{name}: {oiio.geterror()}")
    try:
        pixels = image.read_image(0, 0, 0, 3, "uint8")
    finally:
        image.close()
    return np.asarray(pixels, dtype=np.float64) / 255.0


def contact_sheet(walks: list[Walk], columns: int = 4):
    """A matplotlib Figure: each walk's representative frame, titled with its name."""
    from matplotlib.figure import Figure
    shown = [w for w in walks if w.sample_frame]
    rows = max(1, -(-len(shown) // columns))
    fig = Figure(figsize=(3.2 * columns, 2.7 * rows))
    for i, w in enumerate(shown):
        ax = fig.add_subplot(rows, columns, i + 1)
        ax.imshow(read_rgb(w.sample_frame))
        ax.set_title(w.name, fontsize=9)
        ax.set_axis_off()
    fig.tight_layout()
    return fig
