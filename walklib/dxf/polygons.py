"""The drawing's faces as the model's polygons: dxf2poly's work.

Every entity that makes faces is walked (walklib.dxf.dxfscene), its faces
placed in the world, named by surface (layer, colour, block and the
mapping rules) and cleaned into planar simple polygons
(walklib.dxf.faces); duplicates are dropped and the rest written in walk
order. A drawing with no 3D geometry (a 2D plan) is refused. Units come
from the caller, else from $INSUNITS, else from the geometry
(walklib.dxf.units).

The walk is the only part that goes entity by entity: it notes, for each
entity placement, which of the raw faces (each block's made once, in
block coordinates) it places with which insert's matrix. Everything after
it works on arrays, the faces of one vertex count at a time: placing them
(by the same products as one face at a time, so the numbers do not
change), checking their coordinates, cleaning, dropping duplicates,
measuring the units and writing.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from formats import poly
from walklib import cli
from walklib.dxf import dxfscene, units as drawing_units
from walklib.dxf.faces import Pieces, clean_face_groups
from walklib.geom.polygon import newell_normals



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

# What an entity that makes no face is, besides the error converting it
NOT_GEOMETRY = "not geometry"
UNKNOWN = "unknown entity type"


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
    # Raw faces, in the coordinates of the entity's block (world ones in
    # model space), each array once however often its block is placed
    templates: list[np.ndarray] = []
    placed_first: list[int] = []    # per entity placement: its first face in templates,
    placed_count: list[int] = []    # how many faces it has,
    placed_at: list[int] = []       # and its insert placement (-1: model space)
    placements: list[tuple] = []    # each insert placement: (matrix, whether it mirrors)
    sources: list[tuple[dict, str, object]] = []    # per entity placement: (source, surface, entity)
    surface_of: dict[tuple, str] = {}               # (layer, block, colour) -> surface
    arc = math.radians(arc_angle)
    top = list(doc.modelspace())
    # A block's entities are met once per placement: their faces (in block
    # coordinates, or the error converting them) are worked out once, and
    # their layer, colour and surface, which depend only on the placement's
    # layer, colour and block name, once for each of those
    block_faces: dict[int, tuple] = {}
    block_run: dict[tuple, list] = {}
    last_ctx, at_ctx = None, -1

    def described(entity, ctx) -> tuple:
        """What an entity placed by ctx makes: (kind, layer, what, handle,
        surface, first, count), what being None (faces first..first+count),
        NOT_GEOMETRY, UNKNOWN or the exception that converting it raised."""
        kind = entity.dxftype()
        layer = styles.layer(entity, ctx)
        if kind in dxfscene.NOT_GEOMETRY:
            return kind, layer, NOT_GEOMETRY, None, None, 0, 0
        if kind not in dxfscene.FACE_TYPES and kind not in dxfscene.CURVE_TYPES:
            return kind, layer, UNKNOWN, None, None, 0, 0
        if ctx is None:
            first, count, failure = _templates_of(entity, arc, templates)
        else:
            got = block_faces.get(id(entity))
            if got is None:
                got = block_faces[id(entity)] = _templates_of(entity, arc, templates)
            first, count, failure = got
        if failure is not None:
            return kind, layer, failure, None, None, 0, 0
        # Name the surface from the layer, colour and block (and the mapping rules)
        colour = styles.colour(entity, ctx, layer)
        key = (layer, ctx.block if ctx else None, colour)
        surface = surface_of.get(key)
        if surface is None:
            if scmap is not None:
                surface = scmap.surface_for(layer, key[1], colour)
            surface = surface_of[key] = surface or styles.surface(layer, colour)
        return kind, layer, None, entity.dxf.handle or "", surface, first, count

    # Walk the drawing and collect the raw faces of each entity placement
    for item, ctx, cell in dxfscene.walk_runs(doc, msgs,
                                              msgs.progress(top, len(top), "entities")):
        if cell is not None:
            entity_types[item.dxftype()] += 1
            continue
        if ctx is None:
            run = [described(entity, None) for entity in item]
            last_ctx, at_ctx = None, -1
        else:
            # A block's run of entities is described once per layer, colour and name
            at = (id(item), ctx.layer, ctx.colour, ctx.block)
            run = block_run.get(at)
            if run is None:
                run = block_run[at] = [described(entity, ctx) for entity in item]
            if ctx is not last_ctx:
                last_ctx, at_ctx = ctx, len(placements)
                placements.append((ctx.world_from_block, ctx.mirrored))
            path, block = ctx.path, ctx.block
        for entity, (kind, layer, what, handle, surface, first, count) in zip(item, run):
            entity_types[kind] += 1
            if what is not None:
                if what is NOT_GEOMETRY:
                    notes.add(f"{kind} skipped (not geometry)")
                elif what is UNKNOWN:
                    notes.add(f"{kind} skipped (unknown entity type)",
                              f"{_describe(entity, layer)}: unknown entity type, skipped")
                elif isinstance(what, dxfscene.FlatEntity):
                    flat[kind] += 1
                elif isinstance(what, dxfscene.BadEntity):
                    notes.add(f"{kind} not converted", f"{_describe(entity, layer)}: {what}")
                else:
                    notes.add(f"{kind} not converted",
                              f"{_describe(entity, layer)}: broken entity ({what})")
                continue
            if ctx is None:
                source = {"handle": handle, "type": kind, "layer": layer}
            else:
                source = {"handle": handle, "type": kind, "layer": layer, "path": path,
                          "block": block}
            sources.append((source, surface, entity))
            placed_first.append(first)
            placed_count.append(count)
            placed_at.append(at_ctx)

    # Refuse drawings without 3D geometry
    if not sum(placed_count):
        if flat:
            lines = ", ".join(f"{n} {k}" for k, n in sorted(flat.items()))
            raise cli.StageError(
                f"{name}: a 2D plan: {lines} without thickness and no 3D faces; "
                "plan2dxf makes it 3D (plan2dxf PLAN.dxf -o PLAN.3d.dxf)", cli.EXIT_NO_3D)
        raise cli.StageError(f"{name}: no 3D geometry (no entity in the drawing makes a face)",
                             cli.EXIT_NO_3D)

    # Every raw face in the world, by vertex count: k -> (face numbers, (m, k, 3))
    owners, groups = _placed_faces(templates, placed_first, placed_count, placed_at,
                                   placements)

    # Reject coordinates that are not finite or beyond any building's size
    worst = None
    for index, v in groups.values():
        bad = ~np.isfinite(v).all(axis=2) | (np.abs(v) > poly.MAX_COORDINATE).any(axis=2)
        faces_bad = np.flatnonzero(bad.any(axis=1))
        if len(faces_bad) and (worst is None or index[faces_bad[0]] < worst[0]):
            row = int(faces_bad[0])
            worst = (int(index[row]), v[row][int(np.argmax(bad[row]))])
    if worst is not None:
        face, value = worst
        source = sources[owners[face]][0]
        raise cli.StageError(f"{name}: {_describe(sources[owners[face]][2], source['layer'])}: "
                             "coordinate "
                             f"({', '.join(repr(float(x)) for x in value)}) is not finite "
                             f"or exceeds {poly.MAX_COORDINATE:g} in magnitude")

    # Clean the faces into planar simple polygons
    low = np.min([v.min(axis=(0, 1)) for _, v in groups.values() if v.size], axis=0)
    high = np.max([v.max(axis=(0, 1)) for _, v in groups.values() if v.size], axis=0)
    diagonal = float(np.linalg.norm(high - low))
    tol = merge_tolerance * diagonal
    pieces, counts = clean_face_groups(groups, tol, planarity)

    # Drop duplicates and write polygons in walk order
    kept = _kept_pieces(pieces, low, tol if tol > 0 else 1.0, counts)
    # The kept pieces of every size, in one list each, then in walk order
    places, rows, units_rows, owner_list, twice_list = [], [], [], [], []
    for k, (face, _part, v) in pieces.groups.items():
        keep, unit, twice = kept[k]
        places.append(pieces.order[k][keep])
        rows.extend(v[keep])
        units_rows.extend(unit[keep])
        owner_list.append(owners[face[keep]])
        twice_list.append(twice[keep])
    place = np.concatenate(places)
    order = np.argsort(place, kind="stable").tolist()
    owner_of = np.concatenate(owner_list)[order].tolist()
    polygons = [poly.Polygon(i, sources[o][1], rows[j], units_rows[j], sources[o][0])
                for i, (j, o) in enumerate(zip(order, owner_of))]

    # Decide the units: given, from the header (checked), or from the geometry
    extra: dict = {}
    if units is None:
        # The polygons by vertex count, each with its place in the written order
        rank = np.empty(len(place), dtype=np.int64)
        rank[order] = np.arange(len(place))
        by_size: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        start = 0
        for k, (face, _part, v) in pieces.groups.items():
            keep = kept[k][0]
            n = int(keep.sum())
            if n:
                by_size[k] = (rank[start:start + n], v[keep])
            start += n
        units, guessed = drawing_units.resolve(
            dxfscene.units_of(doc), [p.vertices for p in polygons], name, msgs, by_size,
            np.concatenate(twice_list)[order])
        if guessed is not None:
            extra["units_guessed"] = guessed

    # Gather the counts: cleaning, skipped entities, flat lines, warnings
    for kind, n in flat.items():
        counts[f"{kind} without thickness skipped (2D)"] = n
    counts.update(notes.counts)
    counts.update(msgs.warnings)
    extra["counts"] = dict(sorted(counts.items()))
    return poly.PolyFile(units, polygons, [], extra), dict(sorted(entity_types.items()))


def _templates_of(entity, arc: float, templates: list[np.ndarray]
                  ) -> tuple[int, int, Exception | None]:
    """(first, count, None) for an entity's raw faces appended to templates,
    or (0, 0, the reason it makes none)."""
    faces, failure = _faces_of(entity, arc)
    if failure is not None:
        return 0, 0, failure
    first = len(templates)
    templates.extend(np.asarray(f, dtype=np.float64) for f in faces)
    return first, len(faces), None


def _placed_faces(templates: list[np.ndarray], first: list[int], count: list[int],
                  at: list[int], placements: list[tuple]):
    """Every entity placement's raw faces in the world, in walk order.

    Returns (owners, groups): owners[i] the entity placement that made raw
    face i, groups k -> (the numbers of the faces of k vertices, their
    (m, k, 3) world vertices). A face placed by an insert is its block
    face times the placement's matrix (stacked, by the same products as one
    face at a time); a mirroring placement reverses the face's vertex order
    so that its front stays in front.
    """
    count_a = np.asarray(count, dtype=np.int64)
    owners = np.repeat(np.arange(len(count_a)), count_a)
    starts = np.cumsum(count_a) - count_a
    template = (np.repeat(np.asarray(first, dtype=np.int64) - starts, count_a)
                + np.arange(len(owners)))
    where = np.repeat(np.asarray(at, dtype=np.int64), count_a)
    sizes = np.array([len(t) for t in templates], dtype=np.int64)
    offsets = np.cumsum(sizes) - sizes
    flat_v = np.concatenate(templates) if templates else np.zeros((0, 3))
    if placements:
        matrices = np.stack([m for m, _ in placements])
        mirrored = np.array([flip for _, flip in placements], dtype=bool)
        rotations = np.ascontiguousarray(matrices[:, :3, :3])
        moves = np.ascontiguousarray(matrices[:, 3, :3])
    face_size = sizes[template]
    groups: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for k in dict.fromkeys(face_size.tolist()):
        index = np.flatnonzero(face_size == k)
        v = flat_v[offsets[template[index]][:, None] + np.arange(k)]          # (m, k, 3)
        inside = where[index] >= 0
        if inside.any():
            c = where[index[inside]]
            world = np.matmul(v[inside], rotations[c]) + moves[c][:, None, :]
            flip = mirrored[c]
            world[flip] = world[flip][:, ::-1]
            v[inside] = world
        groups[k] = (index, v)
    return owners, groups


def _kept_pieces(pieces: Pieces, origin: np.ndarray, grid: float, counts: dict[str, int]
                 ) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Which pieces are written, with their unit and Newell normals, by size.

    A piece of zero area is dropped; one whose vertex cycle, in the same
    direction, is that of an earlier piece written is a duplicate and
    dropped; one whose reversed cycle is is counted back-to-back and kept.
    Cycles are compared after snapping vertices to a grid of the given
    spacing from origin: each snapped vertex gets an id, and a cycle's key
    is its ids started at the smallest (any rotation gives the same key).
    Returns k -> (kept (m,) bool, unit normals (m, 3), Newell normals (m, 3)).
    """
    out: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    if not pieces.count:
        return out
    every = np.concatenate([v.reshape(-1, 3) for _, _, v in pieces.groups.values()])
    vertex_id = _row_groups(np.rint((every - origin) / grid).astype(np.int64))
    start = 0
    for k, (_face, _part, v) in pieces.groups.items():
        m = len(v)
        twice = newell_normals(v) if m else np.zeros((0, 3))
        length = np.linalg.norm(twice, axis=1)
        good = np.isfinite(length) & (length > 0.0)
        unit = twice / np.where(good, length, 1.0)[:, None]
        ids = vertex_id[start:start + m * k].reshape(m, k)
        start += m * k
        keys = []
        for cycle in (ids, ids[:, ::-1]):
            first = np.argmin(cycle, axis=1)[:, None]
            keys.append(np.take_along_axis(cycle, (first + np.arange(k)) % k, axis=1))
        place = pieces.order[k]
        group = _row_groups(np.concatenate(keys))
        forward, backward = group[:m], group[m:]
        earliest = np.full(2 * m, pieces.count, dtype=np.int64)
        np.minimum.at(earliest, forward[good], place[good])
        duplicate = good & (earliest[forward] < place)
        kept = good & ~duplicate
        back_to_back = kept & (earliest[backward] < place)
        for kind, n in (("zero-area faces dropped", int((~good).sum())),
                        ("duplicate faces dropped", int(duplicate.sum())),
                        ("back-to-back faces kept", int(back_to_back.sum()))):
            if n:
                counts[kind] = counts.get(kind, 0) + n
        out[k] = (kept, unit, twice)
    return out


def _faces_of(entity, arc: float) -> tuple[list[np.ndarray] | None, Exception | None]:
    """(raw faces, None), or (None, the reason the entity makes none)."""
    try:
        return dxfscene.entity_faces(entity, arc), None
    except (dxfscene.FlatEntity, dxfscene.BadEntity, AttributeError, TypeError, ValueError,
            IndexError, KeyError) as exc:
        return None, exc


def _row_groups(rows: np.ndarray) -> np.ndarray:
    """(n,) int64: for each row of an (n, c) int array, the rank of its value
    among the distinct rows in lexicographic order (equal rows, equal ids)."""
    if not len(rows):
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(rows.T[::-1])
    new = np.any(np.diff(rows[order], axis=0) != 0, axis=1)
    out = np.empty(len(rows), dtype=np.int64)
    out[order] = np.concatenate([[0], np.cumsum(new)])
    return out
