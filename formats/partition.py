"""The .partition format: the tree of axis-aligned splitting planes.

Producer: partition. Consumers: cells, mkdisplay, render, walkinfo.
Page: schemas/partition.md. Schema: schemas/partition.schema.json.

The tree is stored as its nodes in depth-first preorder, node ids 0..n-1 in
that order; an inner node splits its box by a plane `axis = offset` into the
child `below` (coordinate < offset) and the child `above` (coordinate >=
offset); a leaf is a cell, cells numbered 0.. in preorder.

The planes are those of the partition's frame: a rotation whose rows are
the frame's x, y and z axes in world coordinates (the identity, and no
`frame` field, for a model partitioned in the world's axes). Bounds, boxes
and offsets are in frame coordinates, `frame @ p` for a world point p;
`to_local` and `to_world` are the one place points and directions cross.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from formats import jsonl

FORMAT = "walkthrough.partition"
VERSION = "1.1"    # 1.1: the optional frame; a file without one is written as 1.0
MAJOR = 1
FRAME_TOLERANCE = jsonl.FRAME_TOLERANCE    # a frame's rows are unit and perpendicular to this
AXES = ("x", "y", "z")


@dataclass
class Split:
    """A splitting plane and the metrics that chose it.

    axis   : 0, 1, 2 for x, y, z
    offset : the plane's coordinate on that axis, in model units
    priority : the weighted score that won; occlusion, balance, split: its terms
    """

    axis: int
    offset: float
    priority: float
    occlusion: float
    balance: float
    split: float

    def record(self) -> dict:
        return {"axis": AXES[self.axis], "offset": self.offset, "priority": self.priority,
                "occlusion": self.occlusion, "balance": self.balance, "split": self.split}


@dataclass
class Node:
    """One node of the tree.

    box : (2, 3) float, [min corner, max corner]
    An inner node has `split` and `children` (below, above); a leaf has `cell`
    and optionally `polygons`, the number of polygons that intersect it.
    """

    node: int
    depth: int
    box: np.ndarray
    split: Split | None = None
    children: tuple[int, int] | None = None
    cell: int | None = None
    polygons: int | None = None

    @property
    def is_leaf(self) -> bool:
        return self.split is None

    def record(self) -> dict:
        r: dict = {"node": self.node, "depth": self.depth, "box": self.box}
        if self.split is not None:
            r["split"] = self.split.record()
            r["children"] = list(self.children)
        else:
            r["cell"] = self.cell
            if self.polygons is not None:
                r["polygons"] = self.polygons
        return r


@dataclass
class Partition(jsonl.Framed):
    units: str
    bounds: np.ndarray                 # (2, 3) float: the box of the model
    weights: dict                      # {"occlusion", "balance", "split"}
    threshold: float
    limits: dict                       # {"max_depth", "min_cell_size", "max_polygons", ...}
    nodes: list[Node]
    provenance: list = field(default_factory=list)
    counts: dict | None = None
    frame: np.ndarray | None = None    # (3, 3) rotation, rows the axes; None: the identity

    def header(self) -> dict:
        extra = {"bounds": self.bounds, "weights": self.weights,
                 "threshold": self.threshold, "limits": self.limits}
        if self.counts is not None:
            extra["counts"] = self.counts
        if self.frame is not None:
            extra["frame"] = np.asarray(self.frame, dtype=np.float64)
        return jsonl.make_header(FORMAT, VERSION if self.frame is not None else "1.0",
                                 self.units, self.provenance, **extra)

    def world_box(self, box) -> np.ndarray:
        """(2, 3): the world axis-aligned box around a box of the frame."""
        box = np.asarray(box, dtype=np.float64)
        if self.frame is None:
            return box
        corners = np.array([[box[i][0], box[j][1], box[k][2]]
                            for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        world = self.to_world(corners)
        return np.array([world.min(axis=0), world.max(axis=0)])

    def leaves(self) -> list[Node]:
        """The leaf nodes in cell order (cell i is element i)."""
        return [n for n in self.nodes if n.is_leaf]

    def locate(self, point) -> int | None:
        """The cell that holds a point, by descent from the root.

        A point exactly on a splitting plane goes to the child above it; a
        point outside the model's bounds is in no cell (None). The point is
        in world coordinates.
        """
        p = self.to_local(point)
        if np.any(p < self.bounds[0]) or np.any(p > self.bounds[1]):
            return None
        node = self.nodes[0]
        while not node.is_leaf:
            below, above = node.children
            node = self.nodes[below if p[node.split.axis] < node.split.offset else above]
        return node.cell


def dumps(part: Partition) -> bytes:
    return jsonl.dumps(part.header(), (n.record() for n in part.nodes))


def read(source, name: str | None = None) -> Partition:
    """Read and check a .partition file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "partition")
    nodes: list[Node] = []
    line_of: list[int] = []
    for ln in lines:
        r = ln.record
        # Node ids are the preorder positions
        if r["node"] != len(nodes):
            raise jsonl.FormatError(path, ln.number, "node",
                                    f"node {r['node']} out of order (expected {len(nodes)})")
        box = np.asarray(r["box"], dtype=np.float64)
        if np.any(box[0] > box[1]):
            raise jsonl.FormatError(path, ln.number, "box", "min corner above max corner")
        split = children = None
        if "split" in r:
            s = r["split"]
            split = Split(AXES.index(s["axis"]), s["offset"], s["priority"],
                          s["occlusion"], s["balance"], s["split"])
            if not box[0][split.axis] < split.offset < box[1][split.axis]:
                raise jsonl.FormatError(path, ln.number, "split.offset",
                                        f"{split.offset} is not inside the node's box")
            children = (int(r["children"][0]), int(r["children"][1]))
        nodes.append(Node(int(r["node"]), int(r["depth"]), box, split, children,
                          r.get("cell"), r.get("polygons")))
        line_of.append(ln.number)
    if not nodes:
        raise jsonl.FormatError(path, None, None, "no nodes (a partition has at least a root)")
    bounds = np.asarray(header["bounds"], dtype=np.float64)
    _check_tree(nodes, line_of, bounds, path)
    frame = read_frame(header, path)
    return Partition(header["units"], bounds, header["weights"], header["threshold"],
                     header["limits"], nodes, header["provenance"], header.get("counts"),
                     frame)


read_frame = jsonl.read_frame


def _check_tree(nodes: list[Node], line_of: list[int], bounds: np.ndarray, path: str) -> None:
    """The nodes form one tree in preorder whose boxes halve at each split."""
    if not np.array_equal(nodes[0].box, bounds):
        raise jsonl.FormatError(path, line_of[0], "box", "root box differs from header bounds")
    # Walk the tree in preorder: it must visit node ids 0, 1, 2, ... in turn
    stack = [(0, 0)]
    visited = 0
    cells = 0
    while stack:
        node_id, depth = stack.pop()
        if node_id != visited:
            raise jsonl.FormatError(path, line_of[min(visited, len(nodes) - 1)], "node",
                                    f"node {visited} is not next in preorder "
                                    f"(the tree reaches node {node_id})")
        node, line = nodes[node_id], line_of[node_id]
        visited += 1
        if node.depth != depth:
            raise jsonl.FormatError(path, line, "depth", f"is {node.depth}, expected {depth}")
        if node.is_leaf:
            if node.cell != cells:
                raise jsonl.FormatError(path, line, "cell",
                                        f"is {node.cell}, expected {cells} (cells in preorder)")
            cells += 1
            continue
        # Each child's box is the parent's box cut at the plane
        for side, child in enumerate(node.children):
            if child >= len(nodes):
                raise jsonl.FormatError(path, line, f"children[{side}]",
                                        f"node {child} does not exist")
            expect = node.box.copy()
            expect[1 - side][node.split.axis] = node.split.offset
            if not np.array_equal(nodes[child].box, expect):
                raise jsonl.FormatError(path, line_of[child], "box",
                                        f"is not the {('below', 'above')[side]} half of "
                                        f"node {node_id}")
        stack.append((node.children[1], depth + 1))
        stack.append((node.children[0], depth + 1))
    if visited != len(nodes):
        raise jsonl.FormatError(path, line_of[visited], "node",
                                f"node {visited} is not reached from the root")


def summary(part: Partition) -> list[str]:
    """walkinfo's lines for a .partition file."""
    leaves = part.leaves()
    inner = [n for n in part.nodes if not n.is_leaf]
    per_axis = {a: sum(1 for n in inner if n.split.axis == i) for i, a in enumerate(AXES)}
    b = part.bounds
    lines = [f"nodes: {len(part.nodes)}  cells: {len(leaves)}  "
             f"depth: {max(n.depth for n in part.nodes)}",
             "bounds: [" + ", ".join(f"{x:.6g}" for x in b[0]) + "] .. [" +
             ", ".join(f"{x:.6g}" for x in b[1]) + f"] {part.units}",
             *([] if part.frame is None else
               ["frame: " + ", ".join("xyz"[k] + " = (" + ", ".join(f"{c:.6g}" for c in row + 0.0)
                                      + ")" for k, row in enumerate(part.frame))]),
             "splits per axis: " + ", ".join(f"{a}:{c}" for a, c in per_axis.items()),
             "weights: " + ", ".join(f"{k} {v:g}" for k, v in part.weights.items()) +
             f"  threshold: {part.threshold:g}",
             "limits: " + ", ".join(f"{k} {v:g}" for k, v in part.limits.items())]
    counted = [n.polygons for n in leaves if n.polygons is not None]
    if counted:
        lines.append(f"polygons per cell: avg {sum(counted) / len(counted):.1f}, "
                     f"max {max(counted)}")
    return lines
