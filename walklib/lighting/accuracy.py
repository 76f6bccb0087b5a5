"""What radiosity's --accuracy presets choose: patch size, rays, stopping, gathering.

Each preset is a point on the error-against-time curve of Greg Ward's test
room (samples/wardroom; tests/benchmarks/bench_ward.py measures it against
the Mitsuba 3 reference at its 30 points):

    draft    30 in patches, 2e5 rays, residual 0.01, 256 + 16 gather rays,
             refined twice at 4%
    default  14 in patches, 1e6 rays, residual 0.002, 1024 + 64 gather rays,
             refined 3 times at 2%
    fine      8 in patches, 4e6 rays, residual 0.001, 4096 + 256 gather rays,
             refined 4 times at 1%

All of them grade the mesh within 0.5 m of every polygon's edge (light
changes fastest there), split the display's patches where a shadow edge
crosses them (walklib/lighting/refine.py; the Ward room divided by
partitions measures it: make bench-shadows), add the ambient term for the
unshot rest, gather the last bounce at the vertices
(walklib/lighting/gather.py) and solve in
two independent halves whose difference estimates the error
(walklib/lighting/estimate.py). What each one measured is in the README's
radiosity accuracy section.

The time of a run grows with its patches (the vertices gather the same
rays whatever the model), so draft and default cap them: on a model so
large that their patch size would give more than `max_patches` (by
walklib/lighting/patches.py's estimate from the polygons alone), the patch
size grows until it does not, and the run's error estimate says what that
costs. A --patch-size given on the command line is taken as it is. Draft and
default refine the mesh at shadow edges only on models of up to
`max_refine_patches` estimated patches: the test's cost grows with the
model and its emitters (a --refine given is taken as it is).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Preset:
    """One setting of radiosity's accuracy options (lengths as --patch-size takes them)."""

    patch_size: str
    rays: float
    residual: float
    gather: int
    gather_direct: int
    grade: str = "0.5m"
    refine: int = 0
    refine_tol: float = 0.02
    ambient: bool = True
    halves: bool = True
    max_patches: float = math.inf
    max_refine_patches: float = math.inf


PRESETS = {
    "draft": Preset("30in", 2e5, 0.01, 256, 16, refine=2, refine_tol=0.04, max_patches=2e4,
                    max_refine_patches=2e4),
    "default": Preset("14in", 1e6, 0.002, 1024, 64, refine=3, refine_tol=0.02,
                      max_patches=4e4, max_refine_patches=2e4),
    "fine": Preset("8in", 4e6, 0.001, 4096, 256, refine=4, refine_tol=0.01),
}


def capped_size(area: np.ndarray, perimeter: np.ndarray, size: float,
                max_patches: float) -> float:
    """The patch size (model units): `size`, or the smallest that dices polygons of
    these areas and perimeters into at most max_patches by the estimate
    A / s^2 + P / (2 s) + n (walklib/lighting/patches.py's patch_estimate;
    pass its graded_area as the areas where the mesh is graded)."""
    total, half_perimeter = float(np.sum(area)), float(np.sum(perimeter)) / 2.0
    spare = max_patches - len(area)
    if total <= 0 or not math.isfinite(max_patches):
        return size
    if spare <= 0:
        return max(size, math.sqrt(total))
    inverse = (math.sqrt(half_perimeter ** 2 + 4.0 * total * spare) - half_perimeter) \
        / (2.0 * total)
    return max(size, 1.0 / inverse)
