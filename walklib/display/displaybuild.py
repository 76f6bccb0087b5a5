"""Display-file compilation: polygons once, their patches, per-cell display lists.

The display file (formats/display.py) is built in three steps, as the
paper's display compiler does:

1. every side that can be seen of every original polygon becomes one coarse
   face; a two-sided polygon's back is a further coarse face with its
   vertices reversed and its own colours;
2. each coarse face's refining radiosity patches (the .1.patch) become its
   children, one level down, kept as the triangles and quadrilaterals the
   solver made;
3. each cell's display list is the coarse faces of the polygons of its
   potentially visible set (both sides): references, never copies.

`build` does this from the radiosity files (.0.patch, .1.patch); `build_flat`
builds a preview from the .poly and .sc alone, with each surface's
reflectance as its one "circuit" and no patches. Both return the full
encoding; `with_encoding` gives the paper's compact one. `measure` says what
each encoding costs and how far the compact colours are from the full ones.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from formats import cell, display, partition, patch, poly, sc, template
from walklib import cli

FLAT_CIRCUIT = {"id": 0, "name": "reflectance", "level": 1.0}
# Vertices dimmer than this fraction of the brightest shaded vertex are left
# out of the relative colour error: no exposure shows them beside it.
DIM_FRACTION = 1e-3
ERROR_CHUNK = 1 << 16   # vertices at a time when measuring the compact error


@dataclass
class _Face:
    """One coarse face and its refinement.

    vertices       : (n, 3) float, the face's own vertices
    colors         : (n, k, 3) float, per vertex and circuit
    order          : (n,) int, the face's vertex ids in drawing order
    child_vertices : (m, 3) float, shared by the patches
    child_colors   : (m, k, 3) float
    children       : vertex-id lists into child_vertices, one per patch
    """

    polygon: int
    side: int
    vertices: np.ndarray
    colors: np.ndarray
    order: np.ndarray
    child_vertices: np.ndarray | None = None
    child_colors: np.ndarray | None = None
    children: list[list[int]] = field(default_factory=list)


# ---------------------------------------------------------------- the builds

def build(coarse: patch.PatchFile, fine: patch.PatchFile, part: partition.Partition,
          cells: cell.CellFile, tmpl: template.TemplateFile | None = None,
          msgs: cli.Messages | None = None, provenance: list | None = None,
          names: tuple[str, str, str, str, str] = (".0.patch", ".1.patch", ".partition",
                                                     ".cell", ".template")
          ) -> display.DisplayFile:
    """The display file of a radiosity solution, in the full encoding.

    `names` are the inputs' file names, for the messages.
    """
    msgs = msgs or cli.Messages("mkdisplay", quiet=True)
    _check_patches(coarse, fine, names)
    _check_units([coarse, fine, part, cells] + ([tmpl] if tmpl else []), names)
    solved = (fine.counts or {}).get("polygons")
    if solved is not None and cells.n_polygons != solved:
        raise cli.StageError(f"{names[3]}:1: field 'polygons': says {cells.n_polygons}, the "
                             f"radiosity of {names[1]} was solved on {solved} polygons")
    fine_of = {p.polygon: p for p in fine.polygons}
    coarse_ids = {p.polygon for p in coarse.polygons}
    for p in fine.polygons:
        if p.polygon not in coarse_ids:
            raise cli.StageError(f"{names[1]}: polygon {p.polygon} has patches but no "
                                 f"coarse polygon in {names[0]}")
    # Each side of each coarse polygon, with its patches as children
    faces = []
    for pc in msgs.progress(coarse.polygons, label="polygons"):
        refined = fine_of.get(pc.polygon)
        if refined is None:
            msgs.count("polygons with no patches (drawn coarse only)")
        for side_index, side in enumerate(display.SIDES):
            if side not in coarse.sides:
                continue
            order = np.asarray(pc.patches[0])
            face = _Face(pc.polygon, side_index, pc.vertices, pc.vertex_colors[side],
                         order if side_index == 0 else order[::-1])
            if refined is not None:
                face.child_vertices = refined.vertices
                face.child_colors = refined.vertex_colors[side]
                face.children = [q if side_index == 0 else q[::-1] for q in refined.patches]
            faces.append(face)
    circuits, presets = _circuits(coarse.circuits, tmpl, msgs)
    return _assemble(faces, len(circuits), part, cells, msgs, names[3],
                     units=coarse.units, circuits=circuits, presets=presets,
                     viewpoints=tmpl.of_kind("viewpoint") if tmpl else [],
                     provenance=provenance or [])


def build_flat(pf: poly.PolyFile, scf: sc.ScFile, part: partition.Partition,
               cells: cell.CellFile, tmpl: template.TemplateFile | None = None,
               msgs: cli.Messages | None = None, provenance: list | None = None,
               names: tuple[str, str, str, str, str] = (".poly", ".sc", ".partition",
                                                         ".cell", ".template")
               ) -> display.DisplayFile:
    """A preview display file: reflectance as the colour, no patches.

    The one circuit, "reflectance", holds each side's reflectance (0..1);
    an emitter holds its emission scaled so that its largest channel is 1.
    One-sided surfaces give a front face only.
    """
    msgs = msgs or cli.Messages("mkdisplay", quiet=True)
    _check_units([pf, scf, part, cells] + ([tmpl] if tmpl else []), names)
    surfaces = scf.by_name()
    faces = []
    for p in msgs.progress(pf.polygons, label="polygons"):
        s = surfaces.get(p.surface)
        if s is None:
            raise cli.StageError(f"{names[0]}: polygon {p.id}: surface {p.surface!r} is "
                                 f"not in {names[1]}")
        order = np.arange(len(p.vertices))
        for side_index, rgb in enumerate(_flat_colours(s)):
            if side_index == 1 and not s.two_sided:
                break
            colors = np.broadcast_to(np.asarray(rgb, dtype=np.float64),
                                     (len(p.vertices), 1, 3))
            faces.append(_Face(p.id, side_index, p.vertices, colors,
                               order if side_index == 0 else order[::-1]))
    return _assemble(faces, 1, part, cells, msgs, names[3], units=pf.units,
                     circuits=[dict(FLAT_CIRCUIT)], presets=[],
                     viewpoints=tmpl.of_kind("viewpoint") if tmpl else [],
                     provenance=provenance or [])


def _flat_colours(s: sc.Surface) -> tuple[list[float], list[float]]:
    """Front and back colours of a surface in the preview."""
    if s.emitter and max(s.emission) > 0:
        glow = (np.asarray(s.emission) / max(s.emission)).tolist()
        return glow, glow
    return s.reflectance, s.back_reflectance


# Peak memory of mkdisplay (bytes): a fixed part and, per byte of the inputs
# (read whole, then parsed into records and arrays), what the parsed files and
# the display take. Fitted to the peak resident size (/usr/bin/time) of the
# three samples, lit (3.6 to 3.7 a byte) and flat (18 to 24 a byte: the
# .poly's polygons become faces, vertices and display lists).
MEMORY_FIXED = 45e6
MEMORY_PER_INPUT_BYTE = {False: 3.8, True: 25.0}


def check_memory(input_bytes: int, flat: bool, budget: int) -> float:
    """The bytes building the display would need; over `budget`, a StageError in one line."""
    need = MEMORY_FIXED + MEMORY_PER_INPUT_BYTE[flat] * input_bytes
    if need > budget:
        raise cli.StageError(
            f"the inputs ({input_bytes / 2 ** 20:.4g} MiB) would need about "
            f"{need / 2 ** 30:.3g} GiB to compile, over the budget of {budget / 2 ** 30:.3g} "
            "GiB: a coarser radiosity (its --patch-size) or a smaller model would fit, or "
            "raise --max-memory")
    return need


def with_encoding(df: display.DisplayFile, encoding: str) -> display.DisplayFile:
    """The same display file with its colours in `encoding` ("full" or "compact")."""
    if encoding == df.encoding:
        return df
    colors = df.vertex_colors()
    if encoding == "full":
        return replace(df, encoding="full", colors=colors, chroma=None, intensity=None,
                       scale=None)
    chroma, intensity, scale = display.encode_compact(colors)
    return replace(df, encoding="compact", colors=None, chroma=chroma,
                   intensity=intensity, scale=scale)


# ---------------------------------------------------------------- checks

def _check_patches(coarse: patch.PatchFile, fine: patch.PatchFile, names) -> None:
    """The two patch files are the two levels of one solution."""
    for pf, name, level in ((coarse, names[0], 0), (fine, names[1], 1)):
        if pf.level != level:
            raise cli.StageError(f"{name}:1: field 'level': is {pf.level}, expected {level}")
    if [(c["id"], c["name"]) for c in coarse.circuits] != \
            [(c["id"], c["name"]) for c in fine.circuits]:
        raise cli.StageError(f"{names[0]}:1: field 'circuits': differ from those of {names[1]}")
    if list(coarse.sides) != list(fine.sides):
        raise cli.StageError(f"{names[0]}:1: field 'sides': {coarse.sides} differ from "
                             f"{fine.sides} in {names[1]}")


def _check_units(files: list, names) -> None:
    for f, name in zip(files[1:], names[1:]):
        if f.units != files[0].units:
            raise cli.StageError(f"{name}:1: field 'units': is {f.units!r}, "
                                 f"{names[0]} has {files[0].units!r}")


def _circuits(circuits: list[dict], tmpl: template.TemplateFile | None,
              msgs: cli.Messages) -> tuple[list[dict], list[dict]]:
    """The circuits with their default levels, and the template's level presets."""
    presets = tmpl.of_kind("levels") if tmpl else []
    default = presets[0]["levels"] if presets and presets[0]["name"] == "default" else {}
    known = {c["name"] for c in circuits}
    for preset in presets:
        unknown = set(preset["levels"]) - known
        if unknown:
            msgs.count("preset levels for circuits the patches do not have", len(unknown))
    return ([{"id": c["id"], "name": c["name"], "level": float(default.get(c["name"], 1.0))}
             for c in circuits], presets)


# ---------------------------------------------------------------- assembly

def _tree(part: partition.Partition) -> tuple[np.ndarray, np.ndarray]:
    """(t, 3) int32 tree rows and (t,) float64 plane offsets, in preorder."""
    rows = np.zeros((len(part.nodes), 3), dtype=np.int32)
    offsets = np.zeros(len(part.nodes))
    for node in part.nodes:
        if node.is_leaf:
            rows[node.node] = (-1, node.cell, -1)
        else:
            rows[node.node] = (node.split.axis, *node.children)
            offsets[node.node] = node.split.offset
    return rows, offsets


def _display_lists(faces: list[_Face], part: partition.Partition, cells: cell.CellFile,
                   msgs: cli.Messages, cell_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Cell offsets (c + 1,) and coarse face references (r,) of every cell's PVS."""
    leaves = part.leaves()
    if cells.shard is not None:
        raise cli.StageError(f"{cell_name}:1: field 'shard': holds cells {cells.shard[0]}.."
                             f"{cells.shard[1]} only; merge the shards first")
    if len(cells.cells) != len(leaves):
        raise cli.StageError(f"{cell_name}: {len(cells.cells)} cells, the partition has "
                             f"{len(leaves)}")
    if cells.n_polygons <= max((f.polygon for f in faces), default=-1):
        raise cli.StageError(f"{cell_name}:1: field 'polygons': says {cells.n_polygons}, the "
                             "patches name polygon "
                             f"{max(f.polygon for f in faces)}")
    if (cells.frame is None) != (part.frame is None) or (
            part.frame is not None and not np.array_equal(cells.frame, part.frame)):
        raise cli.StageError(f"{cell_name}:1: field 'frame': differs from the partition's")
    faces_of: dict[int, list[int]] = {}
    for j, f in enumerate(faces):
        faces_of.setdefault(f.polygon, []).append(j)
    offsets, refs = [0], []
    for c, leaf in zip(cells.cells, leaves):
        if not np.array_equal(c.box, leaf.box):
            raise cli.StageError(f"{cell_name}: cell {c.cell}: its box differs from the "
                                 "partition's")
        missing = sum(1 for pid in c.pvs if pid not in faces_of)
        if missing:
            msgs.count("PVS polygons with no coarse face (not drawn)", missing)
        refs.extend(sorted(j for pid in c.pvs for j in faces_of.get(pid, ())))
        offsets.append(len(refs))
    return np.asarray(offsets, dtype=np.uint32), np.asarray(refs, dtype=np.uint32)


def _assemble(faces: list[_Face], k: int, part: partition.Partition, cells: cell.CellFile,
              msgs: cli.Messages, cell_name: str, **header) -> display.DisplayFile:
    """Flat arrays from the faces: coarse vertices and nodes first, then the patches."""
    p = len(faces)
    # Coarse faces: nodes 0..p-1, their vertices first
    coarse_sizes = np.array([len(f.vertices) for f in faces], dtype=np.int64)
    coarse_base = np.concatenate([[0], np.cumsum(coarse_sizes)])
    vertices = [f.vertices for f in faces]
    colors = [f.colors for f in faces]
    face_lists = [f.order + coarse_base[j] for j, f in enumerate(faces)]
    # Patches: one level down, each face's children contiguous after all coarse nodes
    base = int(coarse_base[-1])
    nodes = np.zeros((p, 4), dtype=np.int32)
    nodes[:, 0], nodes[:, 1] = -1, -1
    child_rows = []
    for j, f in enumerate(faces):
        if not f.children:
            continue
        first = p + len(child_rows)
        nodes[j, 1:3] = first, len(f.children)
        vertices.append(f.child_vertices)
        colors.append(f.child_colors)
        face_lists.extend(np.asarray(q) + base for q in f.children)
        child_rows.extend([j, -1, 0, 1] for _ in f.children)
        base += len(f.child_vertices)
    if child_rows:
        nodes = np.concatenate([nodes, np.asarray(child_rows, dtype=np.int32)])
    sizes = np.array([len(q) for q in face_lists], dtype=np.int64)
    cell_offsets, cell_polygons = _display_lists(faces, part, cells, msgs, cell_name)
    tree, tree_offsets = _tree(part)
    return display.DisplayFile(
        encoding="full", bounds=part.world_box(part.bounds), frame=part.frame,
        vertices=np.concatenate(vertices).astype(np.float32) if vertices
        else np.zeros((0, 3), np.float32),
        face_offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.uint32),
        face_indices=(np.concatenate(face_lists) if face_lists
                      else np.zeros(0)).astype(np.uint32),
        nodes=nodes,
        polygons=np.array([(f.polygon, f.side) for f in faces], dtype=np.uint32).reshape(p, 2),
        colors=np.concatenate(colors).astype(np.float32) if colors
        else np.zeros((0, k, 3), np.float32),
        cell_offsets=cell_offsets, cell_polygons=cell_polygons,
        cell_boxes=np.array([leaf.box for leaf in part.leaves()]).reshape(-1, 2, 3),
        tree=tree, tree_offsets=tree_offsets, **header)


# ---------------------------------------------------------------- measuring

def level_sets(k: int, n: int, seed: int) -> np.ndarray:
    """(n + 1, k) float: all k circuits at 1, then n seeded uniform level vectors."""
    rng = np.random.default_rng(seed)
    return np.concatenate([np.ones((1, k)), rng.uniform(0.0, 1.0, (n, k))])


def shade(colors: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """(v, 3) vertex colours at circuit levels: sum_c levels[c] * colors[:, c].

    colors : (v, k, 3) float; levels : (k,) float
    """
    return np.einsum("vkc,k->vc", np.asarray(colors, dtype=np.float64),
                     np.asarray(levels, dtype=np.float64))


def compact_bound(colors: np.ndarray, chroma: np.ndarray, intensity: np.ndarray,
                  scale: float) -> np.ndarray:
    """(v, k, 3) float: how far each decoded compact colour may be from the full one.

    With unit u = scale * 2^e, peak_c the circuit's largest channel, a_c its
    colour over peak_c and t the all-circuits colour over its largest
    channel, the decoded colour is q_c * r with |q_c - peak_c| <= u / 510
    (8-bit intensity) and |r - t| <= 1/510 (8-bit chroma), so

        |decoded_c - colour_c| <= u / 510 + peak_c * (1/510 + |t - a_c|).

    The last term is the encoding's own error (all circuits share one
    chroma); it vanishes where the circuits' colours agree in hue.
    """
    colors = np.asarray(colors, dtype=np.float64)
    unit = scale * np.exp2(chroma[:, 3].astype(np.float64) - 128.0)
    peak_c = colors.max(axis=2, keepdims=True)
    total = colors.sum(axis=1, keepdims=True)
    t = total / np.maximum(total.max(axis=2, keepdims=True), np.finfo(float).tiny)
    a = colors / np.maximum(peak_c, np.finfo(float).tiny)
    bound = unit[:, None, None] / 510.0 + peak_c * (1.0 / 510.0 + np.abs(t - a))
    lit = chroma[:, 3] > 0
    bound[~lit] = 0.0
    # float32 storage of the decoded colours
    return bound + 2.0 * np.finfo(np.float32).eps * peak_c


def compact_error(colors: np.ndarray, level_sets: np.ndarray) -> dict:
    """The compact encoding's error on shaded vertex colours, and its bound.

    colors : (v, k, 3) float, the full colours; level_sets : (s, k) float.
    For each level vector, each vertex's error is the largest channel of
    |shade(compact) - shade(full)| over the largest channel of shade(full),
    over vertices at least DIM_FRACTION as bright as the brightest. Returns
    {"max", "rms"} of that relative error over all vectors, "max_abs" (the
    largest absolute error over the largest shaded channel) and "within_bound"
    (whether every absolute error is within `compact_bound`).
    """
    chroma, intensity, scale = display.encode_compact(colors)
    level_sets = np.atleast_2d(level_sets)
    full = [shade(colors, levels) for levels in level_sets]
    peaks = [f.max(axis=1) if len(f) else np.zeros(0) for f in full]
    brightest = [float(p.max()) if len(p) else 0.0 for p in peaks]
    relative, worst_abs, within = [], 0.0, True
    # Vertices in chunks, so that the per-circuit arrays stay small
    for start in range(0, len(colors), ERROR_CHUNK):
        part = slice(start, start + ERROR_CHUNK)
        decoded = display.decode_compact(chroma[part], intensity[part], scale)
        bound = compact_bound(colors[part], chroma[part], intensity[part], scale)
        for levels, f, peak, top in zip(level_sets, full, peaks, brightest):
            error = np.abs(shade(decoded, levels) - f[part])
            within &= bool(np.all(error <= shade(bound, levels)))
            if top <= 0.0:
                continue
            bright = peak[part] >= DIM_FRACTION * top
            relative.append(error[bright].max(axis=1, initial=0.0) / peak[part][bright])
            worst_abs = max(worst_abs, float(error.max()) / top)
    rel = np.concatenate(relative) if relative else np.zeros(1)
    return {"max": float(rel.max(initial=0.0)),
            "rms": float(np.sqrt(np.mean(rel ** 2))) if len(rel) else 0.0,
            "max_abs": worst_abs, "within_bound": within}


def _array_bytes(df: display.DisplayFile, names: tuple[str, ...]) -> int:
    """Bytes the named arrays take in the file, alignment padding included."""
    total = 0
    for name in names:
        n = np.asarray(getattr(df, name)).nbytes
        total += n + (-n % display.ALIGN)
    return total


def measure(df: display.DisplayFile, level_sets: np.ndarray) -> dict:
    """What the display file holds and costs in each encoding.

    df is in the full encoding; level_sets (s, k) are the level vectors on
    which the compact colours are compared with the full ones. The
    reference overhead is the bytes of the per-cell display lists over the
    bytes of everything else, for the whole file and for the coarse level
    alone (vertices, faces and colours of the level-0 polygons).
    """
    compact = with_encoding(df, "compact")
    refs = _array_bytes(df, ("cell_offsets", "cell_polygons"))
    # The coarse level: its vertices come first, then those of the patches
    p, k = len(df.polygons), len(df.circuits)
    coarse_indices = df.face_indices[:df.face_offsets[p]]
    n_coarse_vertices = int(coarse_indices.max()) + 1 if len(coarse_indices) else 0
    coarse_fixed = (12 * n_coarse_vertices + 4 * len(coarse_indices) + 4 * (p + 1)
                    + 16 * p + 8 * p)
    out = {"polygons": len(df.polygons), "patches": len(df.nodes) - len(df.polygons),
           "vertices": len(df.vertices), "circuits": k, "cells": len(df.cell_boxes),
           "references": len(df.cell_polygons), "reference_bytes": refs,
           "bytes": {}, "colour_bytes": {}, "overhead": {}, "coarse_overhead": {},
           "compact_error": compact_error(df.colors, level_sets)}
    for name, d in (("full", df), ("compact", compact)):
        size = len(display.dumps(d))
        colour_names = display.COLOUR_ARRAYS[name]
        per_vertex = 12 * k if name == "full" else k + 4
        out["bytes"][name] = size
        out["colour_bytes"][name] = _array_bytes(d, colour_names)
        out["overhead"][name] = 100.0 * refs / (size - refs)
        out["coarse_overhead"][name] = 100.0 * refs / (coarse_fixed +
                                                       per_vertex * n_coarse_vertices)
    return out


def report_lines(m: dict) -> list[str]:
    """measure()'s figures as the lines mkdisplay prints on stderr."""
    e = m["compact_error"]
    return [
        f"{m['polygons']} coarse polygons, {m['patches']} patches, {m['vertices']} vertices, "
        f"{m['circuits']} circuits, {m['cells']} cells",
        f"bytes: full {m['bytes']['full']} (colours {m['colour_bytes']['full']}), "
        f"compact {m['bytes']['compact']} (colours {m['colour_bytes']['compact']})",
        f"compact colour error (relative, shaded at random levels): max {e['max']:.3%}, "
        f"RMS {e['rms']:.3%}; max absolute {e['max_abs']:.3%} of the brightest; "
        + ("within its bound" if e["within_bound"] else "OUTSIDE ITS BOUND"),
        f"cell references: {m['references']} ({m['reference_bytes']} bytes) add "
        f"{m['overhead']['full']:.1f}% (full) / {m['overhead']['compact']:.1f}% (compact) "
        f"to the file, {m['coarse_overhead']['compact']:.1f}% to the coarse level (compact)",
    ]
