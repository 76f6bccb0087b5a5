"""The .1.patch and .0.patch format: radiosity patches, one solution per circuit.

Producers: radiosity (level 1), coarsen (level 0), unlit (level 1 filter).
Consumers: coarsen, unlit, mkdisplay, walkinfo.
Page: schemas/patch.md. Schema: schemas/patch.schema.json.

Radiosity is radiant exitance in lm/m^2, one [r, g, b] per light circuit at
level 1 (its default level does not enter): the colour seen with circuit c
alone at level L is L times the stored value for c.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from formats import jsonl
from formats.area import newell_normal, polygon_area

FORMAT = "walkthrough.patch"
VERSION = "1.0"
MAJOR = 1
SIDES = ("front", "back")


@dataclass
class PatchPolygon:
    """The patches of one parent polygon.

    vertices      : (v, 3) float, shared by the polygon's patches
    patches       : list of vertex-index lists, counter-clockwise from the
                    front; level 1: triangles or quads; level 0: one patch,
                    the polygon itself
    radiosity     : side -> (n_patches, n_circuits, 3) float, lm/m^2
    vertex_colors : side -> (v, n_circuits, 3) float, lm/m^2
    """

    polygon: int
    vertices: np.ndarray
    patches: list[list[int]]
    radiosity: dict[str, np.ndarray]
    vertex_colors: dict[str, np.ndarray]

    def record(self) -> dict:
        # Patches of one length go out as one integer array (the same text, written faster)
        same = len({len(p) for p in self.patches}) == 1
        patches = np.asarray(self.patches, dtype=np.int64) if same else \
            [list(p) for p in self.patches]
        return {"polygon": self.polygon, "vertices": self.vertices,
                "patches": patches,
                "radiosity": {s: self.radiosity[s] for s in SIDES if s in self.radiosity},
                "vertex_colors": {s: self.vertex_colors[s] for s in SIDES
                                  if s in self.vertex_colors}}

    def patch_areas(self) -> np.ndarray:
        """(n_patches,) float: the area of each patch in model units squared."""
        return patch_areas([self])


@dataclass
class PatchFile:
    units: str
    level: int                         # 1: patches; 0: one patch per polygon
    circuits: list[dict]               # [{"id", "name"}]: the order of every per-circuit vector
    patch_size: float                  # target patch edge, model units
    sides: list[str]                   # ["front"] or ["front", "back"]
    polygons: list[PatchPolygon]
    provenance: list = field(default_factory=list)
    solver: dict | None = None         # {"shots", "seed", "residual": [per circuit]}
    counts: dict | None = None

    def header(self) -> dict:
        extra: dict = {"level": self.level, "circuits": self.circuits,
                       "patch_size": self.patch_size, "sides": list(self.sides)}
        if self.solver is not None:
            extra["solver"] = self.solver
        if self.counts is not None:
            extra["counts"] = self.counts
        return jsonl.make_header(FORMAT, VERSION, self.units, self.provenance, **extra)


def patch_areas(polygons: list[PatchPolygon]) -> np.ndarray:
    """(P,) float: the area of every patch of the polygons, in order.

    polygon_area's numbers to the last bit, computed for all the patches
    of one vertex count at once rather than patch by patch.
    """
    sizes, flat, blocks = [], [], []
    base = 0
    for pp in polygons:
        blocks.append(pp.vertices)
        for p in pp.patches:
            sizes.append(len(p))
            flat.extend(i + base for i in p)
        base += len(pp.vertices)
    vertices = np.concatenate(blocks) if blocks else np.zeros((0, 3))
    sizes = np.asarray(sizes, dtype=np.int64)
    flat = np.asarray(flat, dtype=np.int64)
    starts = np.cumsum(sizes) - sizes
    out = np.empty(len(sizes))
    for size in np.unique(sizes):
        rows = np.flatnonzero(sizes == size)
        if size < 3:
            out[rows] = [polygon_area(vertices[flat[starts[r]:starts[r] + size]]) for r in rows]
            continue
        v = vertices[flat[starts[rows][:, None] + np.arange(size)]]
        out[rows] = 0.5 * np.linalg.norm(newell_normal(v - v.mean(axis=1, keepdims=True)),
                                         axis=1)
    return out


def dumps(pf: PatchFile) -> bytes:
    return jsonl.dumps(pf.header(), (p.record() for p in pf.polygons))


def dump_lines(pf: PatchFile):
    """dumps(pf) a line at a time (jsonl.dump_lines)."""
    return jsonl.dump_lines(pf.header(), (p.record() for p in pf.polygons))


def read(source, name: str | None = None) -> PatchFile:
    """Read and check a patch file of either level (path, '-', bytes or stream).

    Records hold no literals (true, false, null) where the file is valid, so a
    file without them is validated against the schema's outline and its
    number arrays are checked with numpy; a record that fails that check, or
    a file with literals, is validated against the full record schema.
    """
    data, path = jsonl.read_bytes(source, name)
    first = data.find(b"\n")
    literals = first >= 0 and any(data.find(word, first + 1) >= 0
                                  for word in (b"true", b"false", b"null"))
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "patch",
                                     "record" if literals else "outline")
    level, sides = header["level"], header["sides"]
    n_circuits = len(header["circuits"])
    ids = [c["id"] for c in header["circuits"]]
    if len(set(ids)) != len(ids):
        raise jsonl.FormatError(path, 1, "circuits", "circuit ids must be unique")
    solver = header.get("solver")
    if solver and "residual" in solver and len(solver["residual"]) != n_circuits:
        raise jsonl.FormatError(path, 1, "solver.residual",
                                f"{len(solver['residual'])} values for {n_circuits} circuits")
    polygons: list[PatchPolygon] = []
    for ln in lines:
        polygons.append(_polygon(ln, path, level, sides, n_circuits))
        if len(polygons) > 1 and polygons[-1].polygon <= polygons[-2].polygon:
            raise jsonl.FormatError(path, ln.number, "polygon",
                                    "polygon ids must be strictly ascending")
    counts = header.get("counts") or {}
    if level == 1 and "polygons" in counts and "unlit_polygons" not in counts:
        # radiosity writes one record per polygon of its .poly, and says how many
        if len(polygons) != counts["polygons"]:
            raise jsonl.FormatError(path, 1, "counts.polygons",
                                    f"says {counts['polygons']}, the file holds {len(polygons)}")
        held = sum(len(p.patches) for p in polygons)
        if "patches" in counts and held != counts["patches"]:
            raise jsonl.FormatError(path, 1, "counts.patches",
                                    f"says {counts['patches']}, the file holds {held}")
    return PatchFile(header["units"], level, header["circuits"], header["patch_size"],
                     sides, polygons, header["provenance"], solver, header.get("counts"))


def _polygon(ln: jsonl.Line, path: str, level: int, sides: list[str],
             n_circuits: int) -> PatchPolygon:
    """One record checked: indices in range, one colour per patch/vertex and circuit."""
    r = ln.record
    fast = _polygon_arrays(r, level, sides, n_circuits)
    if fast is not None:
        return fast
    # The arrays' check failed: the schema names the field, or the checks below do
    jsonl.validate("patch", "record", r, path, ln.number)
    vertices = np.asarray(r["vertices"], dtype=np.float64)
    patches = [[int(i) for i in p] for p in r["patches"]]
    if level == 0 and len(patches) != 1:
        raise jsonl.FormatError(path, ln.number, "patches",
                                f"level 0 has one patch per polygon, not {len(patches)}")
    for k, patch in enumerate(patches):
        if level == 1 and len(patch) > 4:
            raise jsonl.FormatError(path, ln.number, f"patches[{k}]",
                                    f"{len(patch)} vertices (level 1 patches are "
                                    "triangles or quads)")
        for j, index in enumerate(patch):
            if index >= len(vertices):
                raise jsonl.FormatError(path, ln.number, f"patches[{k}][{j}]",
                                        f"vertex index {index} out of range "
                                        f"(0..{len(vertices) - 1})")
    colours = {}
    for key, count in (("radiosity", len(patches)), ("vertex_colors", len(vertices))):
        if set(r[key]) != set(sides):
            raise jsonl.FormatError(path, ln.number, key,
                                    f"has sides {sorted(r[key])}, the header says {sides}")
        colours[key] = {}
        for side in sides:
            rows = r[key][side]
            if len(rows) != count:
                raise jsonl.FormatError(path, ln.number, f"{key}.{side}",
                                        f"{len(rows)} entries, expected {count}")
            for k, row in enumerate(rows):
                if len(row) != n_circuits:
                    raise jsonl.FormatError(path, ln.number, f"{key}.{side}[{k}]",
                                            f"{len(row)} colours for {n_circuits} circuits")
            colours[key][side] = np.asarray(rows, dtype=np.float64).reshape(
                count, n_circuits, 3)
    return PatchPolygon(int(r["polygon"]), vertices, patches, colours["radiosity"],
                        colours["vertex_colors"])


def _polygon_arrays(r: dict, level: int, sides: list[str],
                    n_circuits: int) -> PatchPolygon | None:
    """One outline-valid record checked as whole arrays; None where any check fails.

    Passing means what the full schema and _polygon's checks ask: numbers
    where numbers belong (integers for indices), finite, colours >= 0, the
    shapes the header calls for, vertex indices in range.
    """
    try:
        vertices = np.asarray(r["vertices"])
        indices = np.asarray([i for p in r["patches"] for i in p])
        colours = {key: {side: np.asarray(r[key][side]) for side in sides}
                   for key in ("radiosity", "vertex_colors")
                   if set(r[key]) == set(sides)}
    except (ValueError, TypeError, OverflowError):
        return None
    patches = r["patches"]
    if (vertices.dtype.kind not in "fi" or vertices.shape != (len(vertices), 3)
            or not np.isfinite(vertices).all()):
        return None
    if (indices.dtype.kind != "i" or indices.min() < 0 or indices.max() >= len(vertices)
            or (level == 0 and len(patches) != 1)
            or (level == 1 and max(map(len, patches)) > 4)):
        return None
    if len(colours) != 2:
        return None
    for key, count in (("radiosity", len(patches)), ("vertex_colors", len(vertices))):
        for side, values in colours[key].items():
            if (values.dtype.kind not in "fi" or values.shape != (count, n_circuits, 3)
                    or not (values >= 0).all() or not np.isfinite(values).all()):
                return None
            colours[key][side] = values.astype(np.float64)
    return PatchPolygon(int(r["polygon"]), vertices.astype(np.float64), patches,
                        colours["radiosity"], colours["vertex_colors"])


def summary(pf: PatchFile) -> list[str]:
    """walkinfo's lines for a patch file."""
    n_patches = np.array([len(p.patches) for p in pf.polygons], dtype=np.int64)
    n_vertices = sum(len(p.vertices) for p in pf.polygons)
    lines = [f"level: {pf.level}  sides: {', '.join(pf.sides)}  "
             f"patch size: {pf.patch_size:g} {pf.units}",
             f"polygons: {len(pf.polygons)}  patches: {int(n_patches.sum())}  "
             f"vertices: {n_vertices}"]
    if len(n_patches):
        lines.append(f"patches per polygon: avg {n_patches.mean():.2f}, max {n_patches.max()}")
    residual = (pf.solver or {}).get("residual")
    lines.append(f"circuits: {len(pf.circuits)}")
    for k, c in enumerate(pf.circuits):
        peak = max((float(p.radiosity["front"][:, k].max()) for p in pf.polygons
                    if len(p.patches)), default=0.0)
        text = f"  {c['id']:4d}  {c['name']}  max exitance {peak:.4g} lm/m^2"
        if residual is not None:
            text += f"  residual {residual[k]:.3g}"
        lines.append(text)
    if pf.solver:
        rest = {k: v for k, v in pf.solver.items() if k != "residual"}
        if rest:
            lines.append("solver: " + ", ".join(f"{k} {v}" for k, v in rest.items()))
    return lines
