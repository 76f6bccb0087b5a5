"""The drawing's faces as the model's polygons: dxf2poly's work.

Every entity that makes faces is walked (walklib.dxf.dxfscene), its faces
placed in the world, named by surface (layer, colour, block and the
mapping rules) and cleaned into planar simple polygons
(walklib.dxf.faces); duplicates are dropped and the rest written in walk
order. A drawing with no 3D geometry (a 2D plan) is refused. Units come
from the caller, else from $INSUNITS, else from the geometry
(walklib.dxf.units).
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from formats import poly
from walklib import cli
from walklib.dxf import dxfscene, units as drawing_units
from walklib.dxf.faces import clean_faces, unit_normals



class _Notes:
    """Counted oddities, the first few of each kind also named on stderr."""

    SHOWN = 3

    def __init__(self, msgs: cli.Messages):
        self.msgs = msgs
        self.counts: Counter = Counter()

    def add(self, kind: str, detail: str | None = None) -> None:
        self.counts[kind] += 1
        if detail and self.counts[kind] <= self.SHOWN:
            self.msgs.warn(detail)

def _describe(entity, layer: str) -> str:
    return f"{entity.dxftype()} handle {entity.dxf.handle} layer {layer}"

def dxf_to_poly(doc, name: str, units: str | None, msgs: cli.Messages,
                arc_angle: float = dxfscene.ARC_ANGLE, planarity: float = 1e-3,
                merge_tolerance: float = 1e-9, scmap=None
                ) -> tuple[poly.PolyFile, dict[str, int]]:
    """The cleaned polygons of a drawing in walk order, and entities by type.

    units : the model's unit as given (used as it is), or None to take the
    drawing's $INSUNITS, checked against the geometry, and to guess from
    the geometry when it sets none (the header's "units_guessed" then says
    why). The PolyFile's provenance is left empty for the caller to fill.
    """
    notes = _Notes(msgs)
    styles = dxfscene.Styles(doc)
    entity_types: Counter = Counter()
    flat: Counter = Counter()
    raw_faces: list[np.ndarray] = []
    owners: list[int] = []          # raw face -> index into sources
    sources: list[tuple[dict, str, object]] = []   # (source, surface, entity)
    surface_of: dict[tuple, str] = {}               # (layer, block, colour) -> surface
    arc = math.radians(arc_angle)
    top = list(doc.modelspace())
    # A block's entities are met once per placement: their faces (in block
    # coordinates, or the error converting them), layer and colour, which
    # depend only on the placement's layer and colour, are worked out once
    block_faces: dict[int, tuple] = {}
    block_layer: dict[tuple, str] = {}
    block_colour: dict[tuple, object] = {}

    # Walk the drawing and collect the raw faces of each entity in world space
    for entity, ctx, cell in dxfscene.walk(doc, msgs, msgs.progress(top, len(top), "entities")):
        kind = entity.dxftype()
        entity_types[kind] += 1
        if cell is not None:
            continue
        if ctx is None:
            layer = styles.layer(entity, None)
        else:
            at = (id(entity), ctx.layer)
            layer = block_layer.get(at)
            if layer is None:
                layer = block_layer[at] = styles.layer(entity, ctx)
        if kind in dxfscene.NOT_GEOMETRY:
            notes.add(f"{kind} skipped (not geometry)")
            continue
        if kind not in dxfscene.FACE_TYPES and kind not in dxfscene.CURVE_TYPES:
            notes.add(f"{kind} skipped (unknown entity type)",
                      f"{_describe(entity, layer)}: unknown entity type, skipped")
            continue
        if ctx is None:
            faces, failure = _faces_of(entity, arc)
        else:
            got = block_faces.get(id(entity))
            if got is None:
                got = block_faces[id(entity)] = _faces_of(entity, arc)
            faces, failure = got
        if failure is not None:
            if isinstance(failure, dxfscene.FlatEntity):
                flat[kind] += 1
            elif isinstance(failure, dxfscene.BadEntity):
                notes.add(f"{kind} not converted", f"{_describe(entity, layer)}: {failure}")
            else:
                notes.add(f"{kind} not converted",
                          f"{_describe(entity, layer)}: broken entity ({failure})")
            continue
        # Name the surface from the layer, colour and block (and the mapping rules)
        if ctx is None:
            colour = styles.colour(entity, None, layer)
        else:
            at = (id(entity), ctx.colour, layer)
            colour = block_colour.get(at)
            if colour is None:
                colour = block_colour[at] = styles.colour(entity, ctx, layer)
        key = (layer, ctx.block if ctx else None, colour)
        surface = surface_of.get(key)
        if surface is None:
            if scmap is not None:
                surface = scmap.surface_for(layer, key[1], colour)
            surface = surface_of[key] = surface or styles.surface(layer, colour)
        source = {"handle": entity.dxf.handle or "", "type": kind, "layer": layer}
        if ctx is not None:
            source["path"] = ctx.path
            source["block"] = ctx.block
        sources.append((source, surface, entity))
        if ctx is not None:
            world_from_block = ctx.world_from_block
            mirrored = ctx.mirrored
            faces = [f @ world_from_block[:3, :3] + world_from_block[3, :3] for f in faces]
            if mirrored:
                faces = [f[::-1] for f in faces]
        raw_faces.extend(faces)
        owners.extend([len(sources) - 1] * len(faces))

    # Refuse drawings without 3D geometry
    if not raw_faces:
        if flat:
            lines = ", ".join(f"{n} {k}" for k, n in sorted(flat.items()))
            raise cli.StageError(
                f"{name}: a 2D plan: {lines} without thickness and no 3D faces; "
                "plan2dxf makes it 3D (plan2dxf PLAN.dxf -o PLAN.3d.dxf)", cli.EXIT_NO_3D)
        raise cli.StageError(f"{name}: no 3D geometry (no entity in the drawing makes a face)",
                             cli.EXIT_NO_3D)

    # Reject coordinates that are not finite or beyond any building's size
    sizes = np.array([len(f) for f in raw_faces])
    everything = np.concatenate(raw_faces)
    bad = ~np.isfinite(everything).all(axis=1) | (np.abs(everything) > poly.MAX_COORDINATE).any(axis=1)
    if bad.any():
        face = int(np.searchsorted(np.cumsum(sizes), int(np.argmax(bad)), side="right"))
        value = everything[int(np.argmax(bad))]
        source = sources[owners[face]][0]
        raise cli.StageError(f"{name}: {_describe(sources[owners[face]][2], source['layer'])}: "
                             "coordinate "
                             f"({', '.join(repr(float(x)) for x in value)}) is not finite "
                             f"or exceeds {poly.MAX_COORDINATE:g} in magnitude")

    # Clean the faces into planar simple polygons
    diagonal = float(np.linalg.norm(everything.max(axis=0) - everything.min(axis=0)))
    tol = merge_tolerance * diagonal
    pieces, counts = clean_faces(raw_faces, tol, planarity)

    # Drop duplicates and write polygons in walk order
    flat_pieces = [(i, piece) for i, face_pieces in enumerate(pieces) for piece in face_pieces]
    normals, forward_keys, backward_keys = _normals_and_cycle_keys(
        [piece for _, piece in flat_pieces], everything.min(axis=0), tol if tol > 0 else 1.0)
    seen: set[bytes] = set()
    polygons: list[poly.Polygon] = []
    for (face_index, piece), normal, forward, backward in zip(
            flat_pieces, normals, forward_keys, backward_keys):
        source, surface, _ = sources[owners[face_index]]
        if normal is None:
            counts["zero-area faces dropped"] = counts.get("zero-area faces dropped", 0) + 1
            continue
        if forward in seen:
            counts["duplicate faces dropped"] = counts.get("duplicate faces dropped", 0) + 1
            continue
        if backward in seen:
            counts["back-to-back faces kept"] = counts.get("back-to-back faces kept", 0) + 1
        seen.add(forward)
        polygons.append(poly.Polygon(len(polygons), surface, piece, normal, source))

    # Decide the units: given, from the header (checked), or from the geometry
    extra: dict = {}
    if units is None:
        units, guessed = drawing_units.resolve(dxfscene.units_of(doc),
                                               [p.vertices for p in polygons], name, msgs)
        if guessed is not None:
            extra["units_guessed"] = guessed

    # Gather the counts: cleaning, skipped entities, flat lines, warnings
    for kind, n in flat.items():
        counts[f"{kind} without thickness skipped (2D)"] = n
    counts.update(notes.counts)
    counts.update(msgs.warnings)
    extra["counts"] = dict(sorted(counts.items()))
    return poly.PolyFile(units, polygons, [], extra), dict(sorted(entity_types.items()))

def _faces_of(entity, arc: float) -> tuple[list[np.ndarray] | None, Exception | None]:
    """(raw faces, None), or (None, the reason the entity makes none)."""
    try:
        return dxfscene.entity_faces(entity, arc), None
    except (dxfscene.FlatEntity, dxfscene.BadEntity, AttributeError, TypeError, ValueError,
            IndexError, KeyError) as exc:
        return None, exc


def _normals_and_cycle_keys(polygons: list[np.ndarray], origin: np.ndarray, grid: float
                            ) -> tuple[list, list[bytes], list[bytes]]:
    """Unit normals and vertex-cycle keys of polygons, batched by size.

    Vertices are snapped to a grid of the given spacing from origin; each
    snapped vertex gets an id, and a polygon's forward key is its id cycle
    started at its smallest id (so any rotation gives the same key), its
    backward key the same for the reversed cycle.
    """
    normals = unit_normals(polygons)
    forward: list[bytes] = [b""] * len(polygons)
    backward: list[bytes] = [b""] * len(polygons)
    if not polygons:
        return normals, forward, backward
    snapped = np.rint((np.concatenate(polygons) - origin) / grid).astype(np.int64)
    order = np.lexsort(snapped.T[::-1])
    new_vertex = np.any(np.diff(snapped[order], axis=0) != 0, axis=1)
    vertex_id = np.empty(len(snapped), dtype=np.int64)
    vertex_id[order] = np.concatenate([[0], np.cumsum(new_vertex)])
    starts = np.concatenate([[0], np.cumsum([len(p) for p in polygons])])
    by_size: dict[int, list[int]] = {}
    for i, p in enumerate(polygons):
        by_size.setdefault(len(p), []).append(i)
    for k, index in by_size.items():
        ids = vertex_id[starts[index][:, None] + np.arange(k)]          # (m, k)
        for keys, cycle in ((forward, ids), (backward, ids[:, ::-1])):
            first = np.argmin(cycle, axis=1)[:, None]
            rotated = np.take_along_axis(cycle, (first + np.arange(k)) % k, axis=1)
            for i, row in zip(index, rotated):
                keys[i] = row.tobytes()
    return normals, forward, backward
