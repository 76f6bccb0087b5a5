"""The .cell file of a partition: each cell's portals and potentially visible set.

`compute` builds the portals of every cell of a partition's leaves
(walklib/visibility/portals.py) and finds each cell's PVS by the chosen
method (walklib/visibility/pvs.py), one cell at a time, so that a run can
be cut into shards of cells; `merge` joins the shards of one run into the
file the whole run writes. Random numbers are drawn per cell from the
seed, so shards, processes and one run give the same bytes.

Openings the model should not have are reported as they are found: holes
in its outer boundary (leaks to the outside) and cracks between two cells
(walklib/visibility/portals.py, `cracks`); `leak_path` makes of them a
viewer path that stops before each in turn, a leak file to load in render.
"""
from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass

import numpy as np

from formats import cell, jsonl, partition, path, poly, sc
from walklib import cli
from walklib.visibility import portals, pvs, subdivide

# Openings to the outside, and cracks between cells, named one by one on
# stderr; the rest are counted
SHOWN_LEAKS = 5
# Openings between cells narrower than this (metres) are cracks
CRACK_WIDTH_M = 0.05
# The leak path: seconds spent before each opening, and getting to the next
LEAK_STOP, LEAK_MOVE = 2.0, 1.0
# ... the eye this far inside the opening's cell (metres; at most half the cell)
LEAK_STANDOFF_M = 1.5


@dataclass
class Leak:
    """An opening the model should not have: to the outside (neighbor -1) or
    a crack between cells `cell` and `neighbor`.

    face   : the face of `cell` it lies in; area : model units^2
    width  : a crack's width (the largest disc inside it), None otherwise
    at     : (3,) world point in the opening; inward : (3,) unit normal into `cell`
             (both in world coordinates, whatever the partition's frame)
    depth  : the extent of `cell` across the face (model units)
    """

    cell: int
    neighbor: int
    face: str
    area: float
    width: float | None
    at: np.ndarray
    inward: np.ndarray
    depth: float

    def line(self, units: str) -> str:
        """The stderr line that names it."""
        p = self.at
        near = f"near ({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g})"
        if self.neighbor < 0:
            return (f"model open to the outside: cell {self.cell} face {self.face}, "
                    f"{self.area:.6g} {units}^2 {near}")
        return (f"crack between cells {self.cell} and {self.neighbor} (face {self.face} of "
                f"cell {self.cell}): {self.width:.3g} {units} wide, {self.area:.3g} {units}^2 "
                f"{near}")


def _leak(geo: portals.Geometry, op: portals.Opening, region, width: float | None) -> Leak:
    """The Leak of a piece `region` of the opening op."""
    where = region.representative_point()
    at = op.lift(np.array([[where.x, where.y]]))[0] + geo.origin
    box = geo.boxes[op.cell]
    return Leak(op.cell, op.neighbor, op.face, float(region.area), width, at, -op.outward,
                float(box[1][op.axis] - box[0][op.axis]))


def leaks_found(vis: pvs.Visibility, first: int, last: int, crack_width: float) -> list[Leak]:
    """The openings to the outside of cells first..last, then the cracks (thinner
    than crack_width, model units) whose lower-numbered cell is one of them."""
    geo = vis.geo
    out = [_leak(geo, op, op.region, None) for op in vis.leaks if first <= op.cell <= last]
    for crack in portals.cracks(geo, vis.portals, crack_width):
        if first <= crack.portal.cell <= last:
            out.append(_leak(geo, crack.portal, crack.region, crack.width))
    return out


def leak_path(leaks: list[Leak], units: str, provenance: list) -> path.Path:
    """A viewer path to each opening in turn, ericw-tools' leak file for a walkthrough.

    The eye stands inside the opening's cell, LEAK_STANDOFF_M back from it
    (at most half the cell's depth), looks at it for LEAK_STOP seconds and
    moves on to the next in LEAK_MOVE. Openings in floors and ceilings are
    looked at with +y up. No records when nothing leaks.
    """
    standoff = LEAK_STANDOFF_M / jsonl.UNITS_M.get(units, 1.0)
    events: list = []
    for k, leak in enumerate(leaks):
        t = k * (LEAK_STOP + LEAK_MOVE)
        eye = leak.at + leak.inward * min(standoff, 0.5 * leak.depth)
        up = np.array([0.0, 1.0, 0.0]) if abs(leak.inward[2]) > 0.5 else None
        events.append(path.Key(t, eye, 60.0, look_at=leak.at.copy(), up=up))
        events.append(path.Stop(t, LEAK_STOP))
    return path.Path(units, "leaks", 10.0, events, provenance)


def opaque_mask(pf: poly.PolyFile, scf: sc.ScFile | None, sc_name: str = "",
                poly_name: str = "the model") -> np.ndarray:
    """(p,) bool: each polygon's surface blocks visibility (all, without a .sc).

    A surface the .sc does not describe is an error naming the first polygon
    that uses it and how many surfaces are missing.
    """
    if scf is None:
        return np.ones(len(pf.polygons), dtype=bool)
    by_name = scf.by_name()
    missing = [p for p in pf.polygons if p.surface not in by_name]
    if missing:
        count = len({p.surface for p in missing})
        raise cli.StageError(f"{sc_name}: no surface {missing[0].surface!r} (used by polygon "
                             f"{missing[0].id} of {poly_name}; {count} surface"
                             f"{'s' if count > 1 else ''} missing)")
    return np.array([by_name[p.surface].opaque for p in pf.polygons], dtype=bool)


# What the worker processes of --jobs share (set before they are forked)
_SHARED: dict = {}


def _one_cell(c: int) -> tuple[cell.Cell, int]:
    """The record of cell c and the rays it cast, from the shared visibility."""
    vis, method, samples, seed, timings, boxes_world = (
        _SHARED[k] for k in ("vis", "method", "samples", "seed", "timings", "boxes"))
    geo = vis.geo
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, c])
    if method == "conservative":
        found, stats = pvs.conservative(vis, c)
    elif method == "sampling":
        found, stats = pvs.sampled(vis, c, samples, rng)
    else:
        found, stats = pvs.hybrid(vis, c, samples, rng)
    if timings:
        stats["time_ms"] = round(1000 * (time.perf_counter() - t0), 3)
    records = [cell.Portal(op.face, [op.neighbor],
                           portals.loops_world(op, geo.origin,
                                               float(boxes_world[c][op.side][op.axis])))
               for op in vis.portals[c]]
    return cell.Cell(c, boxes_world[c], records,
                     sorted(int(i) for i in geo.ids[vis.members[c]]),
                     sorted(int(i) for i in geo.ids[found]), stats), stats.get("rays", 0)


def compute(part: partition.Partition, pf: poly.PolyFile, opaque: np.ndarray,
            method: str, samples: int, seed: int, shard: tuple[int, int] | None,
            msgs: cli.Messages, provenance: list, timings: bool = False,
            jobs: int = 1, crack_width: float | None = None,
            leaks_out: list | None = None) -> cell.CellFile:
    """The .cell file of a partition and its polygons (or of one shard of cells).

    crack_width : openings between cells narrower than this (model units;
                  default CRACK_WIDTH_M) are reported as cracks
    leaks_out   : where given, the openings reported are appended to it
    """
    leaves = part.leaves()
    n_cells = len(leaves)
    first, last = shard if shard is not None else (0, n_cells - 1)
    if shard is not None and last >= n_cells:
        raise cli.StageError(f"--cells {first}:{last}: the partition has cells "
                             f"0..{n_cells - 1}", cli.EXIT_USAGE)
    # Everything is found in the partition's frame; the leaks are turned back
    boxes_world = np.array([n.box for n in leaves])
    geo = portals.Geometry.build(boxes_world, subdivide.in_frame(pf, part.frame).polygons,
                                 opaque)
    vis = pvs.Visibility.build(geo)
    _SHARED.update(vis=vis, method=method, samples=samples, seed=seed, timings=timings,
                   boxes=boxes_world)
    todo = range(first, last + 1)
    try:
        if jobs > 1 and len(todo) > 1:
            # Forked workers inherit the shared visibility; cells come back in order
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                done = list(msgs.progress(pool.imap(_one_cell, todo, chunksize=4),
                                          len(todo), "cells"))
        else:
            done = [_one_cell(c) for c in msgs.progress(todo, len(todo), "cells")]
    finally:
        _SHARED.clear()
    out = [record for record, _ in done]
    rays = sum(n for _, n in done)
    # Leaks: holes in the model's outer boundary, and cracks between cells
    if crack_width is None:
        crack_width = CRACK_WIDTH_M / jsonl.UNITS_M.get(pf.units, 1.0)
    found = leaks_found(vis, first, last, crack_width)
    if part.frame is not None:
        for k in found:
            k.at, k.inward = part.to_world(k.at), part.to_world(k.inward)
    leaks = [k for k in found if k.neighbor < 0]
    for kind, group in (("openings to the outside", leaks),
                        ("cracks between cells", [k for k in found if k.neighbor >= 0])):
        for k in group[:SHOWN_LEAKS]:
            msgs.warn(k.line(pf.units))
        if len(group) > SHOWN_LEAKS:
            msgs.warn(f"... and {len(group) - SHOWN_LEAKS} more {kind}")
    if leaks_out is not None:
        leaks_out.extend(found)
    counts = {"portals": sum(len(c.portals) for c in out), "leaks": len(leaks)}
    if method != "conservative":
        counts["rays"] = rays
    parameters: dict = {"seed": seed} if method == "conservative" else \
        {"samples": samples, "seed": seed}
    result = cell.CellFile(pf.units, method, parameters, n_cells, len(pf.polygons), out,
                           provenance, shard, counts, part.frame)
    for line in cell.summary(result):
        msgs.info(line)
    return result


def merge(shards: list[cell.CellFile], names: list[str]) -> cell.CellFile:
    """One file from shards of the same run covering every cell once."""
    order = sorted(range(len(shards)), key=lambda i: (shards[i].shard or (0, 0))[0])
    head = shards[order[0]]
    expect = 0
    cells_out, counts = [], {}
    for i in order:
        s, name = shards[i], names[i]
        if (s.method, s.parameters, s.n_cells, s.n_polygons, s.units) != \
                (head.method, head.parameters, head.n_cells, head.n_polygons, head.units) \
                or not _same_frame(s.frame, head.frame):
            raise cli.StageError(f"{name}: not a shard of the same run as {names[order[0]]} "
                                 "(method, parameters or model differ)")
        first, last = s.shard or (0, s.n_cells - 1)
        if first != expect:
            raise cli.StageError(f"{name}: starts at cell {first}, expected {expect} "
                                 "(a shard is missing or overlaps)")
        cells_out.extend(s.cells)
        expect = last + 1
        for k, v in (s.counts or {}).items():
            counts[k] = counts.get(k, 0) + v
    if expect != head.n_cells:
        raise cli.StageError(f"shards end at cell {expect - 1}, the model has "
                             f"{head.n_cells} cells")
    return cell.CellFile(head.units, head.method, head.parameters, head.n_cells,
                         head.n_polygons, cells_out, whole_run_provenance(head.provenance),
                         None, counts or None, head.frame)


def _same_frame(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))


def whole_run_provenance(provenance: list[dict]) -> list[dict]:
    """A shard's provenance as the whole run's: its own step (the last) without
    the --cells range, so that shards merged are the same bytes as one run."""
    if not provenance or provenance[-1].get("program") != "cells":
        return provenance
    args, out, skip = provenance[-1].get("args", []), [], False
    for a in args:
        if skip:
            skip = False
        elif a == "--cells":
            skip = True
        elif not a.startswith("--cells="):
            out.append(a)
    return provenance[:-1] + [{**provenance[-1], "args": out}]
