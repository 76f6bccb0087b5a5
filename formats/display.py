"""The .display format: the compiled hierarchical display file (binary).

Producer: mkdisplay. Consumers: render, walkinfo (`walkinfo --dump` prints
it as diffable text with `dump_text`).
Page: schemas/display.md (the byte layout). Schema: schemas/display.schema.json
(the header line).

The file is one JSON header line, padded with spaces so that the blob after
its newline starts at a multiple of 8 bytes, then a blob of little-endian
arrays, each at an offset (from the blob start) that is a multiple of 8. The
header's `arrays` table names each array's dtype, shape, offset and length.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np
import orjson

from formats import jsonl

FORMAT = "walkthrough.display"
VERSION = "1.1"    # 1.1: the blob's SHA-256 in the header (blob_sha256)
FRAME_VERSION = "1.2"   # 1.2: the optional frame of the partition (written only with one)
MAJOR = 1
ALIGN = 8
SIDES = ("front", "back")
AXES = ("x", "y", "z")

# name: (dtype, trailing shape; "k" is the number of circuits), in blob order
ARRAYS = {
    "vertices": ("<f4", (3,)),
    "face_offsets": ("<u4", ()),
    "face_indices": ("<u4", ()),
    "nodes": ("<i4", (4,)),
    "polygons": ("<u4", (2,)),
    "colors": ("<f4", ("k", 3)),
    "chroma": ("|u1", (4,)),
    "intensity": ("|u1", ("k",)),
    "cell_offsets": ("<u4", ()),
    "cell_polygons": ("<u4", ()),
    "cell_boxes": ("<f8", (2, 3)),
    "tree": ("<i4", (3,)),
    "tree_offsets": ("<f8", ()),
}
COLOUR_ARRAYS = {"full": ("colors",), "compact": ("chroma", "intensity")}


@dataclass
class DisplayFile(jsonl.Framed):
    """A display file in memory.

    vertices      : (v, 3) float32, model units
    face_offsets  : (n + 1,) uint32: face j is face_indices[face_offsets[j]:face_offsets[j + 1]]
    face_indices  : (m,) uint32, vertex ids, counter-clockwise from the visible side
    nodes         : (n, 4) int32: parent (-1 for a coarse polygon), first_child
                    (-1 if none), child_count, level (0 coarse, 1 patches, ...);
                    node j draws face j; coarse polygons are nodes 0..p-1
    polygons      : (p, 2) uint32: the .poly id and side (0 front, 1 back) of
                    coarse polygon j
    colors        : (v, k, 3) float32, lm/m^2 per circuit ("full" encoding)
    chroma        : (v, 4) uint8: r, g, b of the all-circuits colour normalised by
                    its maximum to 255, and a shared exponent byte ("compact")
    intensity     : (v, k) uint8: per-circuit intensity ("compact")
    scale         : the compact encoding's per-file scale, lm/m^2
    viewpoints    : named views, as the .template's viewpoint records
    presets       : named circuit levels, as the .template's levels records
    cell_offsets  : (c + 1,) uint32: cell c draws cell_polygons[cell_offsets[c]:cell_offsets[c + 1]]
    cell_polygons : (r,) uint32, coarse polygon indices (node ids 0..p-1)
    cell_boxes    : (c, 2, 3) float64, each cell's box
    tree          : (t, 3) int32: axis (0, 1, 2; -1 for a leaf), below, above
                    (for a leaf: cell id, -1); the .partition tree in preorder
    tree_offsets  : (t,) float64, splitting plane offsets (0 for leaves)
    """

    units: str
    encoding: str
    circuits: list[dict]               # [{"id", "name", "level"}] in colour order
    bounds: np.ndarray                 # (2, 3) float
    vertices: np.ndarray
    face_offsets: np.ndarray
    face_indices: np.ndarray
    nodes: np.ndarray
    polygons: np.ndarray
    cell_offsets: np.ndarray
    cell_polygons: np.ndarray
    cell_boxes: np.ndarray
    tree: np.ndarray
    tree_offsets: np.ndarray
    colors: np.ndarray | None = None
    chroma: np.ndarray | None = None
    intensity: np.ndarray | None = None
    scale: float | None = None
    provenance: list = field(default_factory=list)
    viewpoints: list[dict] = field(default_factory=list)  # the .template's viewpoint records
    presets: list[dict] = field(default_factory=list)     # the .template's levels records
    frame: np.ndarray | None = None    # (3, 3): the partition's frame; None: the identity

    def counts(self) -> dict:
        return {"vertices": len(self.vertices), "nodes": len(self.nodes),
                "polygons": len(self.polygons), "circuits": len(self.circuits),
                "cells": len(self.cell_boxes), "tree_nodes": len(self.tree)}

    def face(self, node: int) -> np.ndarray:
        """(n,) uint32: the vertex ids of node's face."""
        return self.face_indices[self.face_offsets[node]:self.face_offsets[node + 1]]

    def children(self, node: int) -> range:
        first, count = int(self.nodes[node, 1]), int(self.nodes[node, 2])
        return range(first, first + count) if count else range(0)

    def cell_list(self, cell: int) -> np.ndarray:
        """(r,) uint32: the coarse polygons of cell's display list."""
        return self.cell_polygons[self.cell_offsets[cell]:self.cell_offsets[cell + 1]]

    def vertex_colors(self) -> np.ndarray:
        """(v, k, 3) float32 per-vertex colours per circuit, decoded if compact."""
        if self.encoding == "full":
            return self.colors
        return decode_compact(self.chroma, self.intensity, self.scale)

    def locate(self, point) -> int | None:
        """The cell holding a world point (ties on a plane go above), None outside
        the bounds (the cells' bounds in the frame where there is one)."""
        p = self.to_local(point)
        lo, hi = self.bounds if self.frame is None or not len(self.cell_boxes) else (
            self.cell_boxes[:, 0].min(axis=0), self.cell_boxes[:, 1].max(axis=0))
        if np.any(p < lo) or np.any(p > hi):
            return None
        node = 0
        while self.tree[node, 0] >= 0:
            axis, below, above = self.tree[node]
            node = below if p[axis] < self.tree_offsets[node] else above
        return int(self.tree[node, 1])


# ---------------------------------------------------------------- compact colours

def encode_compact(colors: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The paper's compact vertex colours: (v, k, 3) float -> chroma, intensity, scale.

    For each vertex, peak_c is the largest component of circuit c's colour
    and peak the largest peak_c. chroma[:, :3] is the sum over circuits,
    normalised by its largest component to 255; chroma[:, 3] is e + 128 with
    e <= 0 the smallest integer such that peak <= scale * 2^e;
    intensity[:, c] is peak_c / (scale * 2^e) in 1/255 steps. scale is the
    largest peak in the file.
    """
    colors = np.asarray(colors, dtype=np.float64)
    peak_c = colors.max(axis=2) if colors.size else np.zeros(colors.shape[:2])
    peak = peak_c.max(axis=1) if peak_c.size else np.zeros(len(colors))
    scale = float(peak.max()) if len(peak) and peak.max() > 0 else 1.0
    total = colors.sum(axis=1)
    total_max = total.max(axis=1, keepdims=True) if total.size else np.zeros((len(colors), 1))
    chroma = np.zeros((len(colors), 4), dtype=np.uint8)
    lit = total_max[:, 0] > 0
    chroma[lit, :3] = np.rint(255.0 * total[lit] / total_max[lit])
    exponent = np.zeros(len(colors), dtype=np.int64)
    with np.errstate(divide="ignore"):
        exponent[lit] = np.clip(np.ceil(np.log2(peak[lit] / scale)), -128, 0)
    chroma[lit, 3] = exponent[lit] + 128
    unit = scale * np.exp2(exponent.astype(np.float64))
    intensity = np.clip(np.rint(255.0 * peak_c / unit[:, None]), 0, 255).astype(np.uint8)
    intensity[~lit] = 0
    return chroma, intensity, scale


def decode_compact(chroma: np.ndarray, intensity: np.ndarray, scale: float) -> np.ndarray:
    """(v, k, 3) float32: colour_c = scale * 2^(e-128) * intensity_c/255 * rgb/255."""
    unit = scale * np.exp2(chroma[:, 3].astype(np.float64) - 128.0)
    level = unit[:, None] * intensity.astype(np.float64) / 255.0
    rgb = chroma[:, :3].astype(np.float64) / 255.0
    return (level[:, :, None] * rgb[:, None, :]).astype(np.float32)


# ---------------------------------------------------------------- writing

def _array_names(encoding: str) -> list[str]:
    skip = {n for enc, names in COLOUR_ARRAYS.items() if enc != encoding for n in names}
    return [n for n in ARRAYS if n not in skip]


def dumps(df: DisplayFile) -> bytes:
    """Header line and blob; the same display file always gives the same bytes."""
    table, chunks, offset = [], [], 0
    for name in _array_names(df.encoding):
        dtype, _ = ARRAYS[name]
        values = np.ascontiguousarray(getattr(df, name), dtype=dtype)
        if values.dtype.kind == "f":
            if not np.all(np.isfinite(values)):
                raise ValueError(f"non-finite number in display array {name}")
            values = values + values.dtype.type(0.0)   # no -0.0
        raw = values.tobytes()
        table.append({"name": name, "dtype": dtype, "shape": list(values.shape),
                      "offset": offset, "length": len(raw)})
        pad = -len(raw) % ALIGN
        chunks.append(raw + b"\0" * pad)
        offset += len(raw) + pad
    extra: dict = {"encoding": df.encoding, "circuits": df.circuits, "bounds": df.bounds}
    if df.encoding == "compact":
        extra["scale"] = df.scale
    if df.viewpoints:
        extra["viewpoints"] = df.viewpoints
    if df.presets:
        extra["presets"] = df.presets
    if df.frame is not None:
        extra["frame"] = np.asarray(df.frame, dtype=np.float64)
    extra["counts"] = df.counts()
    blob = b"".join(chunks)
    extra["blob_sha256"] = hashlib.sha256(blob).hexdigest()
    extra["arrays"] = table
    header = jsonl.make_header(FORMAT, VERSION if df.frame is None else FRAME_VERSION,
                               df.units, df.provenance, **extra)
    line = jsonl.dump_line(header)[:-1]
    line += b" " * (-(len(line) + 1) % ALIGN) + b"\n"
    return line + blob


# ---------------------------------------------------------------- reading

def read(source, name: str | None = None) -> DisplayFile:
    """Read and check a display file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    end = data.find(b"\n")
    if end < 0:
        raise jsonl.FormatError(path, 1, None, f"no header line (not a {FORMAT} file)")
    # The header line alone: a display file has no JSON records
    header, _ = jsonl.read_lines(data[:end + 1], path, FORMAT, MAJOR, "display",
                                 record_part="header")
    blob = memoryview(data)[end + 1:]
    k = len(header["circuits"])
    arrays = _arrays(header, blob, k, path)
    df = DisplayFile(header["units"], header["encoding"], header["circuits"],
                     np.asarray(header["bounds"], dtype=np.float64),
                     provenance=header["provenance"], scale=header.get("scale"),
                     viewpoints=header.get("viewpoints", []), presets=header.get("presets", []),
                     frame=jsonl.read_frame(header, path), **arrays)
    if df.encoding == "compact" and df.scale is None:
        raise jsonl.FormatError(path, 1, "scale", "the compact encoding needs a scale")
    if df.counts() != header["counts"]:
        raise jsonl.FormatError(path, 1, "counts",
                                f"say {header['counts']}, the arrays hold {df.counts()}")
    _check(df, path)
    _check_blob(header, blob, path)
    return df


def _check_blob(header: dict, blob: memoryview, path: str) -> None:
    """The blob is the one the header describes: its length is the padded end
    of the last array and, from version 1.1 on, its SHA-256 is the header's
    blob_sha256 (a flipped bit anywhere in the arrays is refused)."""
    table = header["arrays"]
    if table:
        last = table[-1]
        size = last["offset"] + last["length"] + (-last["length"] % ALIGN)
        if len(blob) > size:
            raise jsonl.FormatError(path, None, "arrays",
                                    f"{len(blob) - size} bytes after the last array")
    minor = int(str(header["version"]).split(".")[1]) if "." in str(header["version"]) else 0
    digest = header.get("blob_sha256")
    if digest is None:
        if minor >= 1:
            raise jsonl.FormatError(path, 1, "blob_sha256", "missing (required from version 1.1)")
        return
    if hashlib.sha256(blob).hexdigest() != digest:
        raise jsonl.FormatError(path, None, "blob_sha256",
                                "the arrays do not match the header's digest (a damaged file)")


def _arrays(header: dict, blob: memoryview, k: int, path: str) -> dict[str, np.ndarray]:
    """The header's array table checked against the layout and the blob, then read."""
    wanted = _array_names(header["encoding"])
    table = header["arrays"]
    names = [a["name"] for a in table]
    if names != wanted:
        raise jsonl.FormatError(path, 1, "arrays", f"are {names}, expected {wanted}")
    out, end = {}, 0
    for i, a in enumerate(table):
        where = f"arrays[{i}]"
        dtype, trailing = ARRAYS[a["name"]]
        trailing = tuple(k if d == "k" else d for d in trailing)
        shape = tuple(a["shape"])
        if a["dtype"] != dtype:
            raise jsonl.FormatError(path, 1, f"{where}.dtype", f"is {a['dtype']}, expected {dtype}")
        if len(shape) != 1 + len(trailing) or shape[1:] != trailing:
            raise jsonl.FormatError(path, 1, f"{where}.shape",
                                    f"is {list(shape)}, expected [n, {', '.join(map(str, trailing))}]"
                                    if trailing else f"is {list(shape)}, expected [n]")
        if a["length"] != math.prod(shape) * np.dtype(dtype).itemsize:
            raise jsonl.FormatError(path, 1, f"{where}.length", "does not match dtype and shape")
        if a["offset"] % ALIGN or a["offset"] < end:
            raise jsonl.FormatError(path, 1, f"{where}.offset",
                                    f"{a['offset']} is not 8-aligned after the previous array")
        end = a["offset"] + a["length"]
        if end > len(blob):
            raise jsonl.FormatError(path, None, a["name"],
                                    f"ends at byte {end} of a {len(blob)}-byte blob (truncated)")
        out[a["name"]] = np.frombuffer(blob, dtype=dtype, count=math.prod(shape),
                                       offset=a["offset"]).reshape(shape)
    return out


def _fail(path: str, field_: str, message: str):
    raise jsonl.FormatError(path, None, field_, message)


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _check_offsets(offsets: np.ndarray, total: int, name: str, path: str) -> None:
    if offsets[0] != 0 or offsets[-1] != total:
        _fail(path, name, f"must run from 0 to {total}")
    bad = np.diff(offsets.astype(np.int64)) < 0
    if bad.any():
        _fail(path, f"{name}[{_first(bad) + 1}]", "offsets must not decrease")


def _check(df: DisplayFile, path: str) -> None:
    """What the table cannot say: references in range, a consistent refinement tree."""
    v, n, p = len(df.vertices), len(df.nodes), len(df.polygons)
    c, t = len(df.cell_boxes), len(df.tree)
    for name in ("vertices", "colors", "cell_boxes", "tree_offsets"):
        values = getattr(df, name)
        if values is not None and not np.all(np.isfinite(values)):
            _fail(path, name, "holds a non-finite number")
    if df.colors is not None and np.any(df.colors < 0):
        _fail(path, "colors", "holds a negative colour")
    if df.scale is not None and not df.scale > 0:
        _fail(path, "scale", "must be positive")
    # Faces: offsets, at least three vertices each, vertex ids in range
    if len(df.face_offsets) != n + 1:
        _fail(path, "face_offsets", f"has {len(df.face_offsets)} entries for {n} nodes")
    _check_offsets(df.face_offsets, len(df.face_indices), "face_offsets", path)
    short = np.diff(df.face_offsets.astype(np.int64)) < 3
    if short.any():
        _fail(path, f"face_offsets[{_first(short)}]", "a face has fewer than 3 vertices")
    if np.any(df.face_indices >= v):
        _fail(path, f"face_indices[{_first(df.face_indices >= v)}]", f"vertex id out of range (0..{v - 1})")
    # Refinement tree: coarse polygons first, each finer node a child of one parent
    parent, first, count, level = (df.nodes[:, j].astype(np.int64) for j in range(4))
    is_root = parent < 0
    if p > n or not np.array_equal(is_root, np.arange(n) < p) or np.any(level[is_root] != 0):
        _fail(path, "nodes", f"the first {p} nodes must be the level-0 polygons, and only they")
    bad = (parent < -1) | (parent >= n) | (count < 0) | ((count > 0) & ((first < 0) | (first + count > n)))
    if bad.any():
        _fail(path, f"nodes[{_first(bad)}]", "parent or children out of range")
    if count.sum() != n - p:
        _fail(path, "nodes", "child counts do not add up to the refined nodes")
    j = np.flatnonzero(~is_root)
    pj = parent[j]
    bad = (first[pj] > j) | (j >= first[pj] + count[pj]) | (level[j] != level[pj] + 1)
    if bad.any():
        _fail(path, f"nodes[{j[_first(bad)]}]", "is not among its parent's children one level down")
    if p and np.any(df.polygons[:, 1] > 1):
        _fail(path, f"polygons[{_first(df.polygons[:, 1] > 1)}]", "side must be 0 or 1")
    # Display lists: per-cell ranges of coarse polygons
    if len(df.cell_offsets) != c + 1:
        _fail(path, "cell_offsets", f"has {len(df.cell_offsets)} entries for {c} cells")
    _check_offsets(df.cell_offsets, len(df.cell_polygons), "cell_offsets", path)
    if np.any(df.cell_polygons >= p):
        _fail(path, f"cell_polygons[{_first(df.cell_polygons >= p)}]", f"polygon out of range (0..{p - 1})")
    # Partition tree: preorder, children after their parent, leaves name cells
    if t == 0:
        _fail(path, "tree", "is empty (a partition has at least a root)")
    axis, below, above = (df.tree[:, j].astype(np.int64) for j in range(3))
    leaf = axis < 0
    index = np.arange(t)
    bad = (axis > 2) | (axis < -1) | ~leaf & ((below <= index) | (below >= t) | (above <= index) | (above >= t))
    bad |= leaf & ((below < 0) | (below >= c) | (above != -1))
    if bad.any():
        _fail(path, f"tree[{_first(bad)}]", "bad axis, child or cell")


# ---------------------------------------------------------------- text

def _num(x) -> str:
    return np.format_float_positional(x, unique=True, trim="-")


def dump_text(df: DisplayFile) -> str:
    """The file as diffable text: the header, then one line per vertex, node, cell, tree node."""
    head = orjson.loads(dumps(df).split(b"\n", 1)[0])
    out = [json.dumps(head, indent=1)]
    colours = df.vertex_colors()
    for i, p in enumerate(df.vertices):
        text = f"vertex {i}: " + " ".join(_num(x) for x in p)
        if df.encoding == "compact":
            text += " | chroma " + " ".join(map(str, df.chroma[i, :3])) + \
                    f" e {int(df.chroma[i, 3]) - 128} | " + " ".join(map(str, df.intensity[i]))
        else:
            text += " | " + " ; ".join(" ".join(_num(x) for x in rgb) for rgb in colours[i])
        out.append(text)
    for j, (parent, first, count, level) in enumerate(df.nodes):
        text = f"node {j}: level {level}"
        if j < len(df.polygons):
            text += f" polygon {df.polygons[j, 0]} {SIDES[df.polygons[j, 1]]}"
        else:
            text += f" parent {parent}"
        if count:
            text += f" children {first}+{count}"
        out.append(text + " face " + " ".join(map(str, df.face(j))))
    for cell in range(len(df.cell_boxes)):
        out.append(f"cell {cell}: " + " ".join(map(str, df.cell_list(cell))))
    for j, (axis, below, above) in enumerate(df.tree):
        if axis < 0:
            out.append(f"tree {j}: cell {below}")
        else:
            out.append(f"tree {j}: {AXES[axis]} {_num(df.tree_offsets[j])} -> {below} {above}")
    return "\n".join(out) + "\n"


def summary(df: DisplayFile) -> list[str]:
    """walkinfo's lines for a display file."""
    levels = np.bincount(df.nodes[:, 3], minlength=1) if len(df.nodes) else np.zeros(1, int)
    lists = np.diff(df.cell_offsets.astype(np.int64))
    lines = [f"encoding: {df.encoding}" + (f" (scale {df.scale:.6g} lm/m^2)"
                                           if df.encoding == "compact" else ""),
             f"vertices: {len(df.vertices)}  polygons: {len(df.polygons)}  "
             f"nodes: {len(df.nodes)}",
             "nodes per level: " + ", ".join(f"{lv}:{c}" for lv, c in enumerate(levels)),
             f"circuits: {len(df.circuits)}" + (" (" + ", ".join(
                 str(c["name"]) for c in df.circuits[:12]) + ")" if df.circuits else ""),
             f"cells: {len(df.cell_boxes)}  tree nodes: {len(df.tree)}"]
    if len(lists) and len(df.polygons):
        lines.append(f"display list per cell: avg {lists.mean():.1f}, max {lists.max()}; "
                     f"speedup avg {np.mean(len(df.polygons) / np.maximum(lists, 1)):.1f}")
    bytes_per_vertex = 4 * 3 + (len(df.circuits) + 4 if df.encoding == "compact"
                                else 12 * len(df.circuits))
    lines.append(f"bytes per vertex: {bytes_per_vertex} (position and colours)")
    return lines
