"""The numerical hard cases run on a whole model: how far its visibility and
lighting move when the model is translated by 1e6 units, turned a quarter
about each axis, or given reflectance 0.99 everywhere.

Each moved model's PVSs are found in the model's own partition moved with
it, so that every cell can be compared with itself; the moved model is also
partitioned afresh by the partition program, whose cut may differ (its plane
choice breaks ties between equal candidates by axis order).
"""
from __future__ import annotations

import dataclasses
import os
import shlex
import tempfile
import time

import numpy as np

from formats import circuit, partition, poly, sc
from walklib import cli
from walklib.lighting import patches, photometry
from walklib.lighting.shoot import luminance
from walklib.measure.output import table
from walklib.measure.timing import stage_argv, timed
from walklib.visibility import cells


def moved(model, world_from_model: np.ndarray, offset: np.ndarray):
    """The model's .poly and .circuit under p -> R p + offset (R (3, 3) orthonormal)."""
    pf, scf, cf = model
    R = np.asarray(world_from_model, float)
    polys = [poly.Polygon(p.id, p.surface, p.vertices @ R.T + offset, p.normal @ R.T,
                          p.source, p.parents) for p in pf.polygons]
    lights = []
    for e in cf.emitters:
        pos = None if e.position is None else list(np.asarray(e.position) @ R.T + offset)
        aim = None if e.direction is None else list(np.asarray(e.direction) @ R.T)
        length = e.length_axis
        if e.distribution.get("kind") == "ies" and e.type in ("point", "spot"):
            length = photometry.emitter_frame(e)[0]   # the table's C0 turns with the model
        length = None if length is None else list(np.asarray(length) @ R.T)
        lights.append(circuit.Emitter(e.id, e.circuit, e.type, e.fixture, e.fixture_type,
                                      e.lumens, e.color, e.distribution, e.polygons, pos, aim,
                                      e.side, length))
    return (poly.PolyFile(pf.units, polys, pf.provenance, pf.extra), scf,
            circuit.CircuitFile(cf.units, cf.circuits, lights, cf.provenance, cf.counts))


def rotation(axis: int) -> np.ndarray:
    """(3, 3) a quarter turn about one coordinate axis."""
    R = np.eye(3)
    i, j = [a for a in range(3) if a != axis]
    R[[i, i, j, j], [i, j, i, j]] = [0.0, -1.0, 1.0, 0.0]
    return R


def moved_partition(part: partition.Partition, R: np.ndarray,
                    offset: np.ndarray) -> partition.Partition:
    """The partition's boxes and planes under p -> R p + offset (R a signed permutation).

    Boxes are re-sorted into min and max corners; a plane on axis a moves to
    the axis R maps it to. (Where R flips an axis the children's below and
    above trade places; only the leaf boxes, which is all `cells` reads,
    are used here.)
    """
    R = np.asarray(R, float)

    def box(b: np.ndarray) -> np.ndarray:
        corners = b @ R.T + offset
        return np.stack([corners.min(axis=0), corners.max(axis=0)])

    nodes = []
    for n in part.nodes:
        split = n.split
        if split is not None:
            a = int(np.flatnonzero(R[:, split.axis])[0])
            split = dataclasses.replace(split, axis=a,
                                        offset=float(R[a, split.axis] * split.offset + offset[a]))
        nodes.append(dataclasses.replace(n, box=box(n.box), split=split))
    return dataclasses.replace(part, bounds=box(part.bounds), nodes=nodes)


def partition_cells(model, partition_flags: str, folder: str) -> int:
    """The cells the partition program cuts the model into (its files written in folder)."""
    pf, scf, _ = model
    stem = os.path.join(folder, "moved")
    with open(stem + ".poly", "wb") as f:
        f.write(poly.dumps(pf))
    with open(stem + ".sc", "wb") as f:
        f.write(sc.dumps(scf))
    # the .sc was made from the unmoved .poly: trusted, the model was moved on purpose
    timed(stage_argv("partition", "--trust-inputs", stem + ".poly", "--sc", stem + ".sc",
                     *shlex.split(partition_flags)), stem + ".partition")
    return len(partition.read(stem + ".partition").leaves())


def outcome(model, part: partition.Partition, patch_size: float, rays: float,
            residual: float, seed: int) -> dict:
    """What the hard cases compare: PVS size per cell of `part` (conservative),
    mean patch luminance per polygon and side (p, 2), the residual and shots."""
    pf, scf, cf = model
    opaque = cells.opaque_mask(pf, scf, "")
    quiet = cli.Messages("cells", quiet=True)
    cf_cells = cells.compute(part, pf, opaque, "conservative", 0, seed, None, quiet, [])
    pfile, sol = patches.radiosity(pf, scf, cf, patch_size=patch_size, rays=rays,
                                   residual=residual, seed=seed)
    lum = np.array([[luminance(pp.radiosity[s]).mean() if pp.radiosity[s].size else 0.0
                     for s in ("front", "back")] for pp in pfile.polygons])
    return {"pvs": [len(c.pvs) for c in cf_cells.cells], "lum": lum,
            "residual": float(np.max(sol.residual, initial=0.0)), "shots": sol.shots}


def rel_rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of a - b relative to the mean magnitude of b."""
    return float(np.sqrt(np.mean((a - b) ** 2)) / max(float(np.mean(np.abs(b))), 1e-300))


def hard_cases(model, part: partition.Partition, partition_flags: str, patch_size: float,
               rays: float, residual: float, max_shots: int, seed: int,
               msgs: cli.Messages) -> str:
    """The hard cases' Markdown: each moved model against the model itself.

    part : the model's own partition (the chain's, cut with partition_flags)
    patch_size : in model units; rays, residual : the radiosity budget;
    max_shots : the bound on the shots at reflectance 0.99
    """
    base = outcome(model, part, patch_size, rays, residual, seed)
    noise = rel_rms(outcome(model, part, patch_size, rays, residual, seed + 1)["lum"],
                    base["lum"])
    cases = [("translated by 1e6 units", np.eye(3), np.full(3, 1e6))] + \
        [(f"rotated 90 degrees about {'xyz'[a]}", rotation(a), np.zeros(3)) for a in range(3)]
    rows = []
    n_cells = len(part.leaves())
    with tempfile.TemporaryDirectory() as folder:
        for label, R, offset in cases:
            t0 = time.perf_counter()
            turned = moved(model, R, offset)
            got = outcome(turned, moved_partition(part, R, offset), patch_size, rays, residual,
                          seed)
            own_cells = partition_cells(turned, partition_flags, folder)
            differ = int(np.sum(np.array(got["pvs"]) != np.array(base["pvs"])))
            rows.append([label, "same" if not differ else f"{differ} of {n_cells} cells differ",
                         rel_rms(got["lum"], base["lum"]), noise,
                         f"{own_cells} cells" + (" (same)" if own_cells == n_cells
                                                 else f" (not {n_cells})"),
                         time.perf_counter() - t0])
            msgs.info(f"hard case {label}")
    text = table(["case", "PVS of each cell (partition moved with the model)",
                  "radiosity moved (rel RMS)", "seed-to-seed noise (rel RMS)",
                  "partition of the moved model", "s"], rows)
    text += ("\nThe conservative portal search depends on the model alone, not on its "
             "frame (walklib/visibility/pvs.py, conservative): every cell should keep its "
             "PVS, polygon for polygon, in every moved frame.\n")
    # Reflectance near 1: every surface at 0.99, the shots bounded
    pf, scf, cf = model
    bright = sc.ScFile(scf.units, [dataclasses.replace(s, reflectance=[0.99] * 3,
                                                       back_reflectance=[0.99] * 3)
                                   for s in scf.surfaces], scf.provenance)
    t0 = time.perf_counter()
    _, sol = patches.radiosity(pf, bright, cf, patch_size=patch_size, rays=rays,
                               residual=residual, max_shots=max_shots, seed=seed)
    finite = bool(np.all(np.isfinite(sol.radiosity)))
    text += (f"\nReflectance 0.99 on every surface ({max_shots} shots at most): "
             f"{sol.shots} shots in {time.perf_counter() - t0:.2f} s, unshot fraction left "
             f"{float(np.max(sol.residual, initial=0.0)):.4g} (the model's own reflectances: "
             f"{base['residual']:.4g} after {base['shots']} shots); values finite: "
             f"{'yes' if finite else 'NO'}.\n")
    return text + ("\nThe PVSs are found in the model's own partition moved with it, so "
                   "each cell can be compared with itself; the last column partitions the "
                   "moved model afresh (the plane choice breaks ties between equal "
                   "candidates by axis order, so a rotated model may be cut differently). "
                   "Radiosity moved: RMS over polygons and sides of the change in mean "
                   "patch luminance, relative to its mean; the seed-to-seed noise is the same "
                   "measure between two seeds of the unmoved model, the bound it should stay "
                   "near.\n")
