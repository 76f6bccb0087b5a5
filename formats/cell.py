"""The .cell format: cells, their portals and their potentially visible sets.

Producer: cells. Consumers: mkdisplay, pvscheck, walkinfo.
Page: schemas/cell.md. Schema: schemas/cell.schema.json.

Boxes and portal loops are in the coordinates of the partition's frame
(`frame`, a rotation as in formats/partition.py; None for the world's axes).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from formats import jsonl

FORMAT = "walkthrough.cell"
VERSION = "1.1"    # 1.1: the optional frame; a file without one is written as 1.0
MAJOR = 1
FACES = ("-x", "+x", "-y", "+y", "-z", "+z")
METHODS = ("sampling", "conservative", "hybrid")


@dataclass
class Portal:
    """A hole in one face of a cell's box, through which neighbours are seen.

    face      : one of FACES, the box face the portal lies on
    neighbors : ids of the cells on the other side, ascending
    loops     : list of (n, 3) float polygons on the face plane; outer
                boundaries counter-clockwise seen from outside the cell
                (their normal points out of the cell), holes clockwise
    """

    face: str
    neighbors: list[int]
    loops: list[np.ndarray]

    def record(self) -> dict:
        return {"face": self.face, "neighbors": list(self.neighbors), "loops": self.loops}


@dataclass
class Cell:
    """One cell.

    box      : (2, 3) float, [min corner, max corner], as in the .partition
    polygons : ids of the polygons that intersect the cell, ascending
    pvs      : ids of the polygons potentially visible from the cell, ascending
    stats    : informative figures (rays cast, ...); timings only on request
    """

    cell: int
    box: np.ndarray
    portals: list[Portal]
    polygons: list[int]
    pvs: list[int]
    stats: dict | None = None

    def record(self) -> dict:
        r = {"cell": self.cell, "box": self.box,
             "portals": [p.record() for p in self.portals],
             "polygons": list(self.polygons), "pvs": list(self.pvs)}
        if self.stats is not None:
            r["stats"] = self.stats
        return r


@dataclass
class CellFile(jsonl.Framed):
    units: str
    method: str
    parameters: dict                   # {"samples", "seed", ...}
    n_cells: int                       # cells of the whole model (all shards)
    n_polygons: int                    # polygons of the whole .poly
    cells: list[Cell]
    provenance: list = field(default_factory=list)
    shard: tuple[int, int] | None = None   # first and last cell id of a shard
    counts: dict | None = None
    frame: np.ndarray | None = None    # (3, 3) rotation of the partition; None: the identity

    def header(self) -> dict:
        extra: dict = {"method": self.method, "parameters": self.parameters,
                       "cells": self.n_cells, "polygons": self.n_polygons}
        if self.shard is not None:
            extra["shard"] = {"first": self.shard[0], "last": self.shard[1]}
        if self.counts is not None:
            extra["counts"] = self.counts
        if self.frame is not None:
            extra["frame"] = np.asarray(self.frame, dtype=np.float64)
        return jsonl.make_header(FORMAT, VERSION if self.frame is not None else "1.0",
                                 self.units, self.provenance, **extra)


def dumps(cf: CellFile) -> bytes:
    return jsonl.dumps(cf.header(), (c.record() for c in cf.cells))


def read(source, name: str | None = None) -> CellFile:
    """Read and check a .cell file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "cell")
    n_cells, n_polygons = int(header["cells"]), int(header["polygons"])
    shard = None
    first, last = 0, n_cells - 1
    if "shard" in header:
        shard = (int(header["shard"]["first"]), int(header["shard"]["last"]))
        first, last = shard
        if not first <= last < n_cells:
            raise jsonl.FormatError(path, 1, "shard",
                                    f"cells {first}..{last} are not within 0..{n_cells - 1}")
    cells: list[Cell] = []
    for ln in lines:
        cells.append(_cell(ln, path, first + len(cells), n_cells, n_polygons))
        if cells[-1].cell > last:
            raise jsonl.FormatError(path, ln.number, "cell",
                                    f"cell {cells[-1].cell} is beyond the last cell {last}")
    if len(cells) != last - first + 1:
        raise jsonl.FormatError(path, None, None,
                                f"{len(cells)} cells, expected {last - first + 1} "
                                f"(cells {first}..{last})")
    frame = jsonl.read_frame(header, path)
    return CellFile(header["units"], header["method"], header["parameters"], n_cells,
                    n_polygons, cells, header["provenance"], shard, header.get("counts"), frame)


def _cell(ln: jsonl.Line, path: str, expected: int, n_cells: int, n_polygons: int) -> Cell:
    """One record checked: its id is next, references in range, lists ascending."""
    r = ln.record
    if r["cell"] != expected:
        raise jsonl.FormatError(path, ln.number, "cell",
                                f"is {r['cell']}, expected {expected} (ids ascending, no gaps)")
    box = np.asarray(r["box"], dtype=np.float64)
    if np.any(box[0] > box[1]):
        raise jsonl.FormatError(path, ln.number, "box", "min corner above max corner")
    for key in ("polygons", "pvs"):
        _check_ids(r[key], n_polygons, path, ln.number, key)
    # Portals lie on their face of the box and lead to other cells
    tolerance = 1e-9 * max(1.0, float(np.abs(box).max()))
    portals = []
    for i, p in enumerate(r["portals"]):
        where = f"portals[{i}]"
        _check_ids(p["neighbors"], n_cells, path, ln.number, f"{where}.neighbors")
        if expected in p["neighbors"]:
            raise jsonl.FormatError(path, ln.number, f"{where}.neighbors",
                                    "a cell is not its own neighbour")
        axis, side = "xyz".index(p["face"][1]), int(p["face"][0] == "+")
        loops = [np.asarray(loop, dtype=np.float64) for loop in p["loops"]]
        for j, loop in enumerate(loops):
            if np.any(np.abs(loop[:, axis] - box[side][axis]) > tolerance):
                raise jsonl.FormatError(path, ln.number, f"{where}.loops[{j}]",
                                        f"does not lie on the {p['face']} face of the box")
        portals.append(Portal(p["face"], [int(c) for c in p["neighbors"]], loops))
    return Cell(expected, box, portals, [int(i) for i in r["polygons"]],
                [int(i) for i in r["pvs"]], r.get("stats"))


def _check_ids(ids: list, n: int, path: str, line: int, where: str) -> None:
    """A list of ids strictly ascending and below n."""
    for k, value in enumerate(ids):
        if value >= n:
            raise jsonl.FormatError(path, line, f"{where}[{k}]",
                                    f"id {value} out of range (0..{n - 1})")
        if k and value <= ids[k - 1]:
            raise jsonl.FormatError(path, line, f"{where}[{k}]",
                                    "ids must be strictly ascending")


def speedups(cf: CellFile) -> np.ndarray:
    """(n,) float: total polygons over PVS polygons, for cells with a PVS."""
    sizes = np.array([len(c.pvs) for c in cf.cells if c.pvs], dtype=np.float64)
    return cf.n_polygons / sizes


def summary(cf: CellFile) -> list[str]:
    """walkinfo's lines for a .cell file: the paper's Table 1 figures."""
    params = ", ".join(f"{k} {v}" for k, v in cf.parameters.items())
    lines = [f"cells: {len(cf.cells)}"
             + (f" (shard {cf.shard[0]}..{cf.shard[1]} of {cf.n_cells})" if cf.shard else ""),
             f"polygons: {cf.n_polygons}",
             f"method: {cf.method}" + (f" ({params})" if params else "")]
    if cf.cells:
        pvs = np.array([len(c.pvs) for c in cf.cells])
        inside = np.array([len(c.polygons) for c in cf.cells])
        portals = sum(len(c.portals) for c in cf.cells)
        lines += [f"PVS polygons per cell: avg {pvs.mean():.1f}, max {pvs.max()}",
                  f"polygons in cell: avg {inside.mean():.1f}, max {inside.max()}",
                  f"portals: {portals} (avg {portals / len(cf.cells):.1f} per cell)"]
        s = speedups(cf)
        if len(s):
            lines.append(f"speedup: avg {s.mean():.1f}, min {s.min():.1f}")
    return lines
