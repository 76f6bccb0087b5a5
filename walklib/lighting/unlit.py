"""Patches that receive no light dropped: the paper's third repair program, unlit's work.

A patch is unlit when its exitance, on both sides and at every circuit's
full level, is below a threshold relative to the model's mean exitance;
a polygon none of whose patches is lit is dropped or kept dark. Where
nothing at all is lit, every polygon is kept dark, so the display still
has something to draw.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formats import patch
from walklib import cli


@dataclass
class Dropped:
    """The patches one polygon lost: indices into its input record."""

    polygon: int
    patches: list[int]
    whole: bool

    def record(self) -> dict:
        return {"polygon": self.polygon, "patches": self.patches, "whole": self.whole}

def mean_exitance(pf: patch.PatchFile) -> float:
    """Area-weighted mean over all patches, sides, circuits and channels."""
    weighted = total_area = 0.0
    every_area = patch.patch_areas(pf.polygons)
    end = 0
    for pp in pf.polygons:
        areas = every_area[end:end + len(pp.patches)]
        end += len(pp.patches)
        for side in pf.sides:
            weighted += float(np.einsum("p,pkc->", areas, pp.radiosity[side]))
        total_area += float(areas.sum()) * len(pf.sides)
    n_values = 3 * max(len(pf.circuits), 1)
    return weighted / (total_area * n_values) if total_area > 0 else 0.0

def nothing_lit(pf: patch.PatchFile) -> str | None:
    """Why no patch of the file is lit at all, or None when some patch is."""
    if not pf.circuits:
        return "the file has no circuits"
    if any(np.any(pp.radiosity[s] > 0) for pp in pf.polygons for s in pf.sides):
        return None
    return f"every patch is black in all {len(pf.circuits)} circuits"

def drop_unlit(pf: patch.PatchFile, threshold: float, keep_dark: bool,
               provenance: list) -> tuple[patch.PatchFile, list[Dropped]]:
    """The patch file without its unlit patches, and what was dropped.

    When nothing is lit at all, every polygon is dark and kept (keep_dark).
    """
    if pf.level != 1:
        raise cli.StageError(f"the input is a level-{pf.level} patch file; unlit reads "
                             "level 1 (.1.patch)")
    keep_dark = keep_dark or nothing_lit(pf) is not None
    limit = threshold * mean_exitance(pf)
    kept: list[patch.PatchPolygon] = []
    dropped: list[Dropped] = []
    dark_kept = 0
    for pp in pf.polygons:
        # Find the patches lit on some side, in some circuit and channel
        brightest = np.max([pp.radiosity[s].reshape(len(pp.patches), -1).max(axis=1,
                                                                             initial=0.0)
                            for s in pf.sides], axis=0)
        lit = brightest > limit
        if lit.all():
            kept.append(pp)
            continue
        if not lit.any():
            if keep_dark:
                kept.append(pp)
                dark_kept += 1
            else:
                dropped.append(Dropped(pp.polygon, list(range(len(pp.patches))), True))
            continue
        dropped.append(Dropped(pp.polygon, np.flatnonzero(~lit).tolist(), False))
        kept.append(_keep_patches(pp, lit))
    counts = dict(pf.counts or {})
    counts["unlit_patches"] = sum(len(d.patches) for d in dropped)
    counts["unlit_polygons"] = sum(d.whole for d in dropped)
    if keep_dark:
        counts["dark_polygons_kept"] = dark_kept
    result = patch.PatchFile(pf.units, 1, pf.circuits, pf.patch_size, pf.sides, kept,
                             provenance, pf.solver, dict(sorted(counts.items())))
    return result, dropped

def _keep_patches(pp: patch.PatchPolygon, lit: np.ndarray) -> patch.PatchPolygon:
    """The polygon with only its lit patches and the vertices they use."""
    patches = [p for p, keep in zip(pp.patches, lit) if keep]
    used = sorted({i for p in patches for i in p})
    new_index = {old: new for new, old in enumerate(used)}
    return patch.PatchPolygon(
        pp.polygon, pp.vertices[used], [[new_index[i] for i in p] for p in patches],
        {s: v[lit] for s, v in pp.radiosity.items()},
        {s: v[used] for s, v in pp.vertex_colors.items()})
