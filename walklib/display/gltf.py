"""The lit model as glTF 2.0 binary (.glb): how it leaves the chain for other tools.

Blender, three.js and game engines read glTF 2.0; `to_glb` writes a display
file as one, keeping what the paper's viewer needs beside what any viewer
shows:

- vertex data: POSITION (float, model units), NORMAL (the coarse polygon's
  unit normal), COLOR_0 (the lit colour at the circuits' default levels,
  linear, as a fraction of the white level W and clipped at 1: a viewer
  that writes sRGB shows the PNG frames of render at exposure 0), and one
  application-specific attribute per circuit, `_CIRCUIT_<NAME>`, that
  circuit's colour quantised to 16 bits per channel on a square-root curve
  (q = round(65535 sqrt(c / scale)), c = scale (q / 65535)^2 lm/m^2, with
  the circuit's scale, its largest channel anywhere, in the extras). A
  circuit's attribute is left out of a mesh it does not light, so light is
  stored only where it reaches. The paper's linear combination of circuits
  is then a weighted sum of these attributes.
- meshes grouped by cell: each coarse polygon belongs to the cell in front
  of its centre (the one its visible side faces; "outside" when that is
  outside every cell), and each cell's group has one mesh per hierarchy
  level, "coarse" (the original polygons) and "fine" (the radiosity
  patches), sharing one set of vertex attributes. Triangles run polygon by
  polygon; each mesh's extras name its polygons and where each one's
  triangles begin, so that a viewer can draw any set of polygons exactly.
- two scenes, "fine" (the default) and "coarse", each one root node that
  turns the model's z-up, model-unit coordinates into glTF's y-up metres,
  with one child node per cell group ("cell 12", "outside"): a viewer
  switches whole cells on and off by their nodes.
- the root's extras.walkthrough: a header in the chain's key order (format,
  version, units, meters_per_unit, provenance), then the white level, the
  circuits (id, name, default level, attribute, scale), the coarse
  polygons' .poly ids and sides, the cells (box and potentially visible
  set, as coarse polygon indices), the partition tree for locating the eye,
  the groups (cell and mesh of each level), the bounds, and the template's
  viewpoints and circuit level presets.

Materials are unlit (KHR_materials_unlit): the light is in the colours.
The same display file always gives the same bytes.
"""
from __future__ import annotations

import re
import struct

import numpy as np
import orjson

from formats import display as display_format
from formats import jsonl
from walklib.display import refine
from walklib.display.viewer import white_level
from walklib.geom.polygon import newell_normals

FORMAT = "walkthrough.glb"
VERSION = "1.0"
EXTRAS = "walkthrough"
LEVELS = ("coarse", "fine")
CIRCUIT_ENCODING = "sqrt-unorm16"
CIRCUIT_DECODE = "colour = scale * (q / 65535)^2 lm/m^2, q the attribute's unsigned 16-bit value"
COLOR_DECODE = "colour = white * COLOR_0 lm/m^2 at the circuits' default levels (clipped at white)"
QMAX = 65535

# glTF constants
MAGIC, CONTAINER_VERSION = b"glTF", 2
JSON_CHUNK, BIN_CHUNK = b"JSON", b"BIN\0"
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
UNSIGNED_SHORT, UNSIGNED_INT, FLOAT = 5123, 5125, 5126
TRIANGLES = 4


class GlbError(ValueError):
    """A byte string that is not a glTF 2.0 binary."""


# ---------------------------------------------------------------- circuit colours

def attribute_names(circuits: list[dict]) -> list[str]:
    """`_CIRCUIT_<NAME>` for each circuit: its name upper-cased, other than
    letters and digits as `_`, the circuit's id appended where two would clash."""
    names, seen = [], set()
    for c in circuits:
        name = "_CIRCUIT_" + re.sub(r"[^A-Z0-9]", "_", str(c["name"]).upper())
        if name in seen:
            name += f"_{c['id']}"
        seen.add(name)
        names.append(name)
    return names


def encode_circuit(colours: np.ndarray, scale: float) -> np.ndarray:
    """(n, 4) uint16: (n, 3) colours (lm/m^2) on the square-root curve, a zero fourth
    component (the padding that keeps each vertex 4-byte aligned)."""
    out = np.zeros((len(colours), 4), np.uint16)
    if scale > 0:
        x = np.clip(np.asarray(colours, np.float64) / scale, 0.0, 1.0)
        out[:, :3] = np.rint(QMAX * np.sqrt(x))
    return out


def decode_circuit(q: np.ndarray, scale: float) -> np.ndarray:
    """(n, 3) float64 lm/m^2 of (n, 3 or 4) uint16 circuit values."""
    x = np.asarray(q, np.float64)[:, :3] / QMAX
    return scale * x * x


def circuit_error(colours: np.ndarray, scale: float) -> np.ndarray:
    """The most the square-root curve can be off at each colour: half a step, sqrt(c scale) / 65535."""
    return np.sqrt(np.maximum(colours, 0.0) * scale) / QMAX + 1e-7 * scale


# ---------------------------------------------------------------- grouping

def polygon_normals(df: display_format.DisplayFile) -> np.ndarray:
    """(p, 3) float64 unit Newell normals of the coarse faces (+z for a degenerate one)."""
    faces = [df.vertices[df.face(j)].astype(np.float64) for j in range(len(df.polygons))]
    normals = newell_normals(faces) if faces else np.zeros((0, 3))
    length = np.linalg.norm(normals, axis=1)
    flat = length == 0.0
    normals[flat] = (0.0, 0.0, 1.0)
    length[flat] = 1.0
    return normals / length[:, None]


def home_cells(df: display_format.DisplayFile, normals: np.ndarray) -> np.ndarray:
    """(p,) int64: the cell in front of each coarse polygon's centre (-1 outside every cell).

    The centre (the mean of the face's vertices) is moved off the polygon's
    plane along its normal by a ten-thousandth of the model's diagonal, so
    that a wall on a cell boundary goes to the room it faces.
    """
    step = 1e-4 * float(np.linalg.norm(df.bounds[1] - df.bounds[0]))
    home = np.full(len(df.polygons), -1, np.int64)
    for j in range(len(df.polygons)):
        centre = df.vertices[df.face(j)].astype(np.float64).mean(axis=0)
        cell = df.locate(centre + step * normals[j])
        home[j] = -1 if cell is None else cell
    return home


# ---------------------------------------------------------------- the binary buffer

class _Buffer:
    """The BIN chunk being built, with its bufferViews and accessors."""

    def __init__(self):
        self.chunks: list[bytes] = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, raw: bytes, target: int, stride: int | None = None) -> int:
        view = {"buffer": 0, "byteOffset": self.length, "byteLength": len(raw), "target": target}
        if stride is not None:
            view["byteStride"] = stride
        pad = -len(raw) % 4
        self.chunks.append(raw + b"\0" * pad)
        self.length += len(raw) + pad
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, view: int, component: int, count: int, kind: str, normalized=False,
                 bounds: np.ndarray | None = None) -> int:
        a = {"bufferView": view, "componentType": component, "count": count, "type": kind}
        if normalized:
            a["normalized"] = True
        if bounds is not None:
            a["min"] = bounds.min(axis=0).tolist()
            a["max"] = bounds.max(axis=0).tolist()
        self.accessors.append(a)
        return len(self.accessors) - 1

    def floats(self, values: np.ndarray, bounds: bool = False) -> int:
        values = np.ascontiguousarray(values, "<f4")
        values = values + np.float32(0.0)      # no -0.0
        view = self.view(values.tobytes(), ARRAY_BUFFER)
        return self.accessor(view, FLOAT, len(values), "VEC3",
                             bounds=values.astype(np.float64) if bounds else None)

    def unorm16(self, values: np.ndarray) -> int:
        """(n, 4) uint16, read as normalised VEC3 with a stride of 8 bytes."""
        view = self.view(np.ascontiguousarray(values, "<u2").tobytes(), ARRAY_BUFFER, stride=8)
        return self.accessor(view, UNSIGNED_SHORT, len(values), "VEC3", normalized=True)

    def indices(self, values: np.ndarray, vertex_count: int) -> int:
        # 16-bit where every index stays below 65535 (the primitive restart value)
        small = vertex_count < 0xFFFF
        values = np.ascontiguousarray(values.ravel(), "<u2" if small else "<u4")
        view = self.view(values.tobytes(), ELEMENT_ARRAY_BUFFER)
        return self.accessor(view, UNSIGNED_SHORT if small else UNSIGNED_INT, len(values),
                             "SCALAR")


# ---------------------------------------------------------------- the document

def model_to_gltf(meters_per_unit: float) -> list[float]:
    """Column-major (4, 4): model coordinates (z up, model units) to glTF's (y up, metres)."""
    s = float(meters_per_unit)
    return [s, 0.0, 0.0, 0.0, 0.0, 0.0, -s, 0.0, 0.0, s, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]


def build(df: display_format.DisplayFile, provenance: list, generator: str = "walkthrough"
          ) -> tuple[dict, bytes]:
    """The glTF document (JSON as a dict) and its BIN chunk for a display file."""
    hierarchy = refine.Hierarchy.of(df)
    meshes_of = {"coarse": hierarchy.coarse, "fine": hierarchy.patches}
    normals = polygon_normals(df)
    home = home_cells(df, normals)
    colours = df.vertex_colors()
    defaults = tuple(float(c["level"]) for c in df.circuits)
    white = white_level(df)
    baked = hierarchy.coarse.colours(defaults).astype(np.float64)
    colour_0 = np.zeros((len(df.vertices), 4), np.uint16)
    colour_0[:, :3] = np.rint(QMAX * np.clip(baked / white, 0.0, 1.0))
    scales = [float(colours[:, k].max()) if len(colours) else 0.0
              for k in range(len(df.circuits))]
    names = attribute_names(df.circuits)
    quantised = [encode_circuit(colours[:, k], s) for k, s in enumerate(scales)]
    v = len(df.vertices)

    buf = _Buffer()
    meshes, group_nodes, groups = [], {level: [] for level in LEVELS}, []
    cells = sorted(set(home.tolist()), key=lambda c: (c < 0, c))
    for cell in cells:
        polygons = np.flatnonzero(home == cell)
        # Both levels' triangles, as (polygon, display vertex) corners
        corners, owners, counts = {}, {}, {}
        for level in LEVELS:
            mesh = meshes_of[level]
            per = np.diff(mesh.offsets)[polygons]
            corners[level] = mesh.triangles[mesh.draw_list(polygons)].astype(np.int64)
            owners[level] = np.repeat(polygons, per)
            counts[level] = per
        if not any(len(corners[level]) for level in LEVELS):
            continue
        keys = {level: owners[level][:, None] * v + corners[level] for level in LEVELS}
        pool = np.unique(np.concatenate([keys[level].ravel() for level in LEVELS]))
        vertex, owner = pool % v, pool // v
        attributes = {"POSITION": buf.floats(df.vertices[vertex], bounds=True),
                      "NORMAL": buf.floats(normals[owner]),
                      "COLOR_0": buf.unorm16(colour_0[vertex])}
        for k, name in enumerate(names):
            q = quantised[k][vertex]
            if q.any():
                attributes[name] = buf.unorm16(q)
        label = "outside" if cell < 0 else f"cell {cell}"
        group = {"cell": None if cell < 0 else int(cell), "meshes": {}}
        for level in LEVELS:
            if not len(corners[level]):
                continue
            local = np.searchsorted(pool, keys[level])
            primitive = {"attributes": attributes, "indices": buf.indices(local, len(pool)),
                         "material": 0, "mode": TRIANGLES}
            offsets = np.concatenate([[0], np.cumsum(counts[level])])
            meshes.append({"name": f"{label} {level}", "primitives": [primitive],
                           "extras": {"cell": group["cell"], "level": level,
                                      "polygons": polygons.tolist(),
                                      "triangle_offsets": offsets.tolist()}})
            group["meshes"][level] = len(meshes) - 1
            group_nodes[level].append({"name": label, "mesh": len(meshes) - 1})
        groups.append(group)

    # Nodes: fine root, coarse root, then each level's group nodes
    roots = [{"name": level, "matrix": model_to_gltf(jsonl.UNITS_M.get(df.units, 1.0)),
              "children": []} for level in ("fine", "coarse")]
    nodes = list(roots)
    for root, level in zip(roots, ("fine", "coarse")):
        for node in group_nodes[level]:
            root["children"].append(len(nodes))
            nodes.append(node)
    extras = jsonl.make_header(
        FORMAT, VERSION, df.units, provenance,
        white=white, color_0=COLOR_DECODE,
        circuit_encoding={"name": CIRCUIT_ENCODING, "decode": CIRCUIT_DECODE},
        circuits=[{"id": c["id"], "name": c["name"], "level": c["level"], "attribute": name,
                   "scale": scale} for c, name, scale in zip(df.circuits, names, scales)],
        bounds=df.bounds.tolist(),
        polygons={"ids": df.polygons[:, 0].tolist(), "sides": df.polygons[:, 1].tolist(),
                  "home": home.tolist()},
        cells=[{"box": df.cell_boxes[c].tolist(), "pvs": df.cell_list(c).tolist()}
               for c in range(len(df.cell_boxes))],
        partition={"tree": df.tree.tolist(), "offsets": df.tree_offsets.tolist(),
                   **({} if df.frame is None else {"frame": df.frame.tolist()})},
        groups=groups, viewpoints=df.viewpoints, presets=df.presets)
    document = {
        "asset": {"version": "2.0", "generator": generator},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"name": "fine", "nodes": [0]}, {"name": "coarse", "nodes": [1]}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [{"name": "radiosity", "extensions": {"KHR_materials_unlit": {}},
                       "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": buf.length}],
        "extras": {EXTRAS: extras},
    }
    return document, b"".join(buf.chunks)


# ---------------------------------------------------------------- the container

def dumps(document: dict, binary: bytes) -> bytes:
    """A GLB: the 12-byte header, the JSON chunk (space-padded), the BIN chunk."""
    text = orjson.dumps(document)
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<I4s", len(text), JSON_CHUNK) + text
    if binary:
        chunks += struct.pack("<I4s", len(binary), BIN_CHUNK) + binary
    return struct.pack("<4sII", MAGIC, CONTAINER_VERSION, 12 + len(chunks)) + chunks


def loads(data: bytes) -> tuple[dict, bytes]:
    """(document, BIN chunk) of a GLB; GlbError names what is wrong."""
    if len(data) < 20:
        raise GlbError("too short for a glTF binary")
    magic, version, length = struct.unpack_from("<4sII", data)
    if magic != MAGIC or version != CONTAINER_VERSION:
        raise GlbError("not a glTF 2.0 binary (no glTF header)")
    if length != len(data):
        raise GlbError(f"the header says {length} bytes, the file has {len(data)}")
    size, kind = struct.unpack_from("<I4s", data, 12)
    if kind != JSON_CHUNK or 20 + size > length:
        raise GlbError("the first chunk is not a whole JSON chunk")
    try:
        document = orjson.loads(data[20:20 + size])
    except orjson.JSONDecodeError as exc:
        raise GlbError(f"the JSON chunk does not parse: {exc}") from None
    binary = b""
    at = 20 + size
    if at + 8 <= length:
        size, kind = struct.unpack_from("<I4s", data, at)
        if kind == BIN_CHUNK:
            binary = data[at + 8:at + 8 + size]
    return document, binary


def to_glb(df: display_format.DisplayFile, provenance: list, generator: str = "walkthrough"
           ) -> bytes:
    """The display file as a .glb (see the module page)."""
    return dumps(*build(df, provenance, generator))


def header(document: dict) -> dict:
    """The walkthrough extras of a document (its header and the model's data)."""
    extras = document.get("extras", {}).get(EXTRAS)
    if not isinstance(extras, dict) or extras.get("format") != FORMAT:
        raise GlbError(f"no {FORMAT} extras (not made by mkgltf)")
    return extras


def made_from(document: dict, digest: str) -> bool:
    """Whether the document was written from the display file whose SHA-256 is digest
    (the last step of its provenance read it)."""
    steps = header(document).get("provenance") or [{}]
    return any(isinstance(i, dict) and i.get("sha256") == digest
               for i in steps[-1].get("inputs", []))


def summary(document: dict, size: int) -> list[str]:
    """mkgltf's lines: groups, meshes, triangles per level, vertices, circuit attributes, bytes."""
    extras = header(document)
    accessors, meshes = document["accessors"], document["meshes"]
    lines = [f"{len(extras['groups'])} cell groups, {len(meshes)} meshes, "
             f"{len(extras['circuits'])} circuits"]
    for level in LEVELS:
        ours = [meshes[g["meshes"][level]] for g in extras["groups"] if level in g["meshes"]]
        tris = sum(accessors[m["primitives"][0]["indices"]]["count"] for m in ours) // 3
        lines.append(f"{level}: {len(ours)} meshes, {tris} triangles")
    pools = [meshes[next(iter(g["meshes"].values()))]["primitives"][0]["attributes"]
             for g in extras["groups"]]
    vertices = sum(accessors[a["POSITION"]]["count"] for a in pools)
    stored = sum(1 for a in pools for name in a if name.startswith("_CIRCUIT_"))
    lines.append(f"vertices: {vertices}; circuit attributes stored: {stored} of "
                 f"{len(pools) * len(extras['circuits'])} (groups x circuits)")
    lines.append(f"bytes: {size}")
    return lines
