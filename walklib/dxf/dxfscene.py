"""The one walk over a DXF drawing that every dxf2* stage shares.

A drawing is model space plus blocks placed by INSERT (and MINSERT arrays)
entities, nested to any depth. This module opens a drawing, reads its units,
and walks it in one deterministic order (model space in file order, each
insert's block in block order, depth first), yielding every entity with the
`InsertContext` that places it in the world. It also turns one entity into
its raw faces in block coordinates (`entity_faces`); cleaning those faces
into planar simple polygons is walklib/dxf/faces.py's work.

Bounded work. Before anything is made, `check_expansion` counts what
the drawing expands to (`expansion`: per block, memoised, without
recursion) and refuses one beyond a face limit; nesting deeper than
MAX_DEPTH levels is refused by name, and the walk keeps an explicit stack,
so no drawing, however deep, reaches the interpreter's recursion limit.

Insert path: the "/"-joined handles of the INSERTs from the outermost to the
innermost, a MINSERT cell written HANDLE[row,col], e.g. "2A/3F[1,2]".
Model-space entities have no path.

Matrices follow ezdxf's row-vector convention: a point p (row vector, with
a trailing 1) goes to the world as p @ world_from_block, so the last row
holds the translation.
"""
from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterable, Iterator, NamedTuple

import numpy as np

from walklib import cli
from walklib.dxf import cache as dxfcache, gcpause
from formats.surfaces import ACI_BYBLOCK, ACI_BYLAYER, Colour, surface_name

# $INSUNITS codes -> the unit names of formats/jsonl.UNITS_M
INSUNITS_NAMES = {
    0: "unitless", 1: "in", 2: "ft", 3: "mi", 4: "mm", 5: "cm", 6: "m", 7: "km",
    8: "uin", 9: "mil", 10: "yd", 12: "nm", 13: "um", 14: "dm", 15: "dam", 16: "hm",
}


# The largest angle (degrees) one straight segment of an arc may span, by default
ARC_ANGLE = 15.0
# Faces (and insert placements) a drawing may expand to, by default
MAX_FACES = 10_000_000
# INSERT levels a drawing may nest: deeper is refused, never recursed into
MAX_DEPTH = 64


def face_limit(text: str) -> int:
    """The --max-faces argument: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


MAX_FACES_OPT = cli.Opt(
    "--max-faces", type=face_limit, default=MAX_FACES, metavar="N",
    help="Refuse (exit 1, naming the model-space entity that expands most) a drawing "
         "whose blocks and arrays expand to more than N faces or N insert placements, "
         "counted before anything is made (a curve with thickness counts its segments at "
         "the arc angle). dxf2poly needs about 2.5 kB of memory and 30 microseconds of "
         "CPU a face, reading the DXF included: the default takes some 25 GB and 5 "
         "minutes.")


def open_dxf(path: str, msgs=None, max_faces: int = MAX_FACES, arc_angle: float = ARC_ANGLE,
             cache: str | None = None):
    """Read a DXF file (`-` is stdin) with ezdxf's recover mode.

    A missing or unreadable file is EXIT_IO; a file that is empty, not DXF,
    truncated or beyond recovery is EXIT_DATA, each naming the file, and
    so is one that expands beyond max_faces (see check_expansion).
    """
    return read_dxf(cli.read_input(path), msgs, max_faces, arc_angle, cache)


def read_dxf(inp: cli.Input, msgs=None, max_faces: int = MAX_FACES,
             arc_angle: float = ARC_ANGLE, cache: str | None = None):
    """A drawing from an input already read whole (see open_dxf).

    A sound file is read by ezdxf's ordinary loader; one it rejects goes
    through recover mode, which repairs what it can. The drawing is then
    sized (check_expansion, curves cut at `arc_angle` degrees) before any
    stage expands it. cache: the parse cache's folder (walklib.dxf.cache),
    where a drawing parsed before is taken from, with the warnings its
    reading counted (and its size, when it was sized at this arc angle),
    and a drawing parsed now is kept; None parses.
    """
    arc = math.radians(arc_angle)
    with gcpause.paused():      # the drawing's objects all live on: nothing to collect
        hit = dxfcache.load_sized(cache, inp.sha256)
        if hit is not None:
            doc, counts, sizes = hit
            if msgs is not None:
                for what, n in counts.items():
                    msgs.count(what, n)
            summary = sizes.get(arc) or _summary(doc, arc)
        else:
            before = dict(msgs.warnings) if msgs is not None else {}
            doc = _load(inp, msgs)
            counts = {k: n - before.get(k, 0) for k, n in (msgs.warnings if msgs else {}).items()
                      if n != before.get(k, 0)}
            # The entry keeps the drawing's size at this arc angle, for the next program
            summary = None
            try:
                summary = _summary(doc, arc)
            finally:
                dxfcache.store(cache, inp.sha256, doc, counts,
                               {} if summary is None else {arc: summary})
        _refuse_beyond(summary, inp.name, max_faces)
    return doc


def _load(inp: cli.Input, msgs):
    """The drawing ezdxf reads from the input (see read_dxf)."""
    import io

    import ezdxf
    from ezdxf import recover
    from ezdxf.filemanagement import dxf_stream_info

    if not inp.data.strip():
        raise cli.StageError(f"{inp.name}: not a DXF file (empty)")
    _check_complete(inp, msgs)
    if not inp.data.startswith(b"AutoCAD Binary DXF"):
        try:
            encoding = dxf_stream_info(
                io.StringIO(inp.data[:65536].decode("ascii", errors="ignore"))).encoding
            return _units_as_read(ezdxf.read(io.TextIOWrapper(
                io.BytesIO(inp.data), encoding=encoding, errors="surrogateescape")), inp)
        except Exception:  # damaged: let recover mode try
            pass
    try:
        doc, auditor = recover.read(io.BytesIO(inp.data))
    except Exception as exc:  # ezdxf raises many kinds on garbage input
        raise cli.StageError(f"{inp.name}: not a readable DXF file ({exc})") from None
    if msgs is not None and auditor.has_errors:
        msgs.count("DXF structure errors repaired by recover mode", len(auditor.errors))
    return _units_as_read(doc, inp)


def _units_as_read(doc, inp: cli.Input):
    """The drawing, unitless when the file itself sets no $INSUNITS.

    ezdxf fills a missing HEADER section with its defaults (metres); a file
    without the variable (an R12 export with no HEADER) has no units.
    """
    if b"$INSUNITS" not in inp.data:
        doc.header["$INSUNITS"] = 0
    return doc


_DXF_START = re.compile(rb"\A\s*(?:999\r?\n[^\n]*\n\s*)*0\r?\n\s*SECTION\b")
_SECTION = re.compile(rb"(?:\A|\n)\s*0\r?\n\s*SECTION\r?\n\s*2\r?\n\s*(\w+)")


def _check_complete(inp: cli.Input, msgs) -> None:
    """Refuse an ASCII DXF file cut short inside a section.

    A file whose sections are all complete but which lacks the final
    `0 EOF` is read as it is, with a counted warning; one that ends inside
    a section has lost part of the drawing, which no repair restores:
    EXIT_DATA naming the section.
    """
    if not _DXF_START.match(inp.data):
        return
    tail = inp.data[-64:].split()
    if tail and tail[-1] == b"EOF":
        return
    if tail[-2:] == [b"ENDSEC", b"0"] or tail[-1:] == [b"ENDSEC"]:
        if msgs is not None:
            msgs.count("DXF file ends without EOF after its last section (read as is)")
        return
    sections = _SECTION.findall(inp.data)
    where = f"inside the {sections[-1].decode('ascii', 'replace')} section" if sections else ""
    raise cli.StageError(f"{inp.name}: truncated DXF file: it ends {where} without the final "
                         f"EOF, {len(inp.data)} bytes in; part of the drawing is lost")


def units_of(doc, override: str | None = None) -> str:
    """The units name from $INSUNITS, or the override when one is given."""
    if override:
        return override
    code = doc.header.get("$INSUNITS", 0)
    return INSUNITS_NAMES.get(int(code), "unitless")


@dataclass
class InsertContext:
    """Where one insert (or one MINSERT cell) places its block.

    world_from_block : (4, 4) float, row-vector convention (p @ M)
    layer, colour    : the insert's effective layer and colour, which the
                       block's layer-0 and BYBLOCK entities inherit
    attribs          : ATTRIB tag (upper case) -> text
    """

    path: str
    handle: str
    block: str
    layer: str
    colour: Colour | None
    world_from_block: np.ndarray
    attribs: dict[str, str] = field(default_factory=dict)
    parent: "InsertContext | None" = None

    @cached_property
    def mirrored(self) -> bool:
        """True when the placement reverses orientation (det < 0)."""
        (a, b, c), (d, e, f), (g, h, i) = self.world_from_block[:3, :3].tolist()
        return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) < 0.0


class Styles:
    """Effective layer, colour and surface name of entities in one drawing."""

    def __init__(self, doc):
        self.layer_colours: dict[str, Colour] = {}
        for layer in doc.layers:
            rgb = layer.rgb
            colour = Colour(rgb=tuple(rgb)) if rgb is not None else Colour(aci=abs(layer.color))
            self.layer_colours[layer.dxf.name.lower()] = colour

    def layer(self, entity, ctx: InsertContext | None) -> str:
        if entity.dxf.is_supported("layer"):
            name = entity.dxf.get("layer", "0") or "0"
        else:   # an unknown entity type: ezdxf keeps only its raw tags
            name = _raw_layer(entity)
        if name == "0" and ctx is not None:
            return ctx.layer
        return name

    def colour(self, entity, ctx: InsertContext | None, layer: str) -> Colour:
        if entity.dxf.hasattr("true_color"):
            rgb = entity.rgb
            if rgb is not None:
                return Colour(rgb=tuple(rgb))
        aci = entity.dxf.get("color", ACI_BYLAYER)
        if aci == ACI_BYBLOCK:
            return ctx.colour if ctx is not None and ctx.colour is not None else Colour(aci=7)
        if aci == ACI_BYLAYER:
            return self.layer_colours.get(layer.lower(), Colour(aci=7))
        return Colour(aci=abs(aci))

    def surface(self, layer: str, colour: Colour | None) -> str:
        return surface_name(layer, colour, self.layer_colours.get(layer.lower()))


def _raw_layer(entity) -> str:
    """The layer (group code 8) of an entity ezdxf stores as raw tags."""
    for subclass in getattr(getattr(entity, "xtags", None), "subclasses", []):
        for tag in subclass:
            if tag.code == 8:
                return str(tag.value) or "0"
    return "0"


def _attribs(insert) -> dict[str, str]:
    return {a.dxf.tag.upper(): a.dxf.get("text", "") for a in insert.attribs}


def _cell_count(insert) -> tuple[int, int] | None:
    """(rows, columns) of an INSERT (1 x 1 unless it is a MINSERT array).

    None when either count is not a positive whole number: an array of
    zero, a negative or a fractional number of rows places no copy that
    can be named, so the walk skips it with a counted note.
    """
    counts = []
    for key in ("row_count", "column_count"):
        value = insert.dxf.get(key, 1)
        if value is None:
            value = 1
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            return None
        counts.append(value)
    return counts[0], counts[1]


_IDENTITY = np.eye(4)
_IDENTITY.flags.writeable = False


def _insert_cells(insert, parent: InsertContext | None, styles: Styles,
                  placed: dict | None = None) -> Iterator[InsertContext]:
    """One context per placement of an INSERT (rows x columns for MINSERT).

    placed : where what depends on the INSERT alone (its matrix, attributes,
    handle and counts), and its layer and colour for each parent layer and
    colour, are kept for its next placement, by id (a block's inserts are
    placed once per placement of the block).
    """
    local = placed.get(id(insert)) if placed is not None else None
    if local is None:
        local = (np.array(list(insert.matrix44()), dtype=np.float64).reshape(4, 4),
                 _attribs(insert), insert.dxf.handle or "?", insert.dxf.name,
                 _cell_count(insert) or (0, 0))
        if placed is not None:
            placed[id(insert)] = local
    parent_from_block, attribs, base, block_name, (rows, cols) = local
    world_from_parent = parent.world_from_block if parent is not None else _IDENTITY
    # The insert's layer and colour depend on the parent's alone
    inherited = ((id(insert), parent.layer, parent.colour) if parent is not None
                 else (id(insert),))
    style = placed.get(inherited) if placed is not None else None
    if style is None:
        layer = styles.layer(insert, parent)
        style = (layer, styles.colour(insert, parent, layer))
        if placed is not None:
            placed[inherited] = style
    layer, colour = style
    prefix = parent.path + "/" if parent is not None else ""
    if rows == 1 and cols == 1:
        yield InsertContext(prefix + base, base, block_name, layer, colour,
                            parent_from_block @ world_from_parent, attribs, parent)
        return
    # Place each MINSERT cell: its grid offset is in the insert's OCS, rotated, unscaled
    ocs = insert.ocs()
    angle = math.radians(insert.dxf.get("rotation", 0.0))
    c, s = math.cos(angle), math.sin(angle)
    dx_row = insert.dxf.get("row_spacing", 0.0)
    dx_col = insert.dxf.get("column_spacing", 0.0)
    for row in range(rows):
        for col in range(cols):
            ox, oy = col * dx_col, row * dx_row
            offset = ocs.to_wcs((ox * c - oy * s, ox * s + oy * c, 0.0))
            cell = parent_from_block.copy()
            cell[3, :3] += (offset.x, offset.y, offset.z)
            yield InsertContext(f"{prefix}{base}[{row},{col}]", base, insert.dxf.name,
                                layer, colour, cell @ world_from_parent, attribs, parent)


def _where(insert) -> str:
    return f"INSERT handle {insert.dxf.handle} layer {insert.dxf.get('layer', '0')}"


def _chain(names) -> str:
    """Block names outermost first, joined by arrows; a long chain keeps its ends."""
    names = list(names)
    if len(names) > 8:
        names = names[:3] + [f"... {len(names) - 6} more ..."] + names[-3:]
    return " -> ".join(names)


def _check_nesting(insert, names: tuple[str, ...], key: str) -> None:
    """Refuse an INSERT of block `key` (lower case) inside the blocks `names`.

    names : the blocks being walked, outermost first. A block among them
    inserts itself (fatal: it would never end); an insert below MAX_DEPTH
    levels is too deep to be a drawing anyone means.
    """
    if key in names:
        raise cli.StageError(f"{_where(insert)}: block {insert.dxf.name!r} inserts itself "
                             f"({_chain(names[names.index(key):] + (key,))})")
    if len(names) >= MAX_DEPTH:
        _too_deep(insert, names + (key,))


def _too_deep(insert, chain: tuple[str, ...]) -> None:
    raise cli.StageError(f"{_where(insert)}: blocks nested {len(chain)} levels deep, more "
                         f"than {MAX_DEPTH} ({_chain(chain)})")


def walk(doc, msgs=None, top: Iterable | None = None
         ) -> Iterator[tuple[object, InsertContext | None, InsertContext | None]]:
    """Every entity and every insert placement, in walk order.

    Yields (entity, ctx, None) for a non-INSERT entity placed by ctx (None in
    model space) and (insert, parent, cell) once per placement of an INSERT,
    each placement followed by its block's entities. A block that inserts
    itself, directly or through others, and nesting below MAX_DEPTH levels
    are fatal; an INSERT of a missing block and a MINSERT whose counts are
    not positive whole numbers are skipped and counted. The walk keeps its
    own stack (one suspended iterator per level), so depth costs no
    recursion. `top` replaces model space (to wrap it in a progress bar).
    """
    for item, ctx, cell in walk_runs(doc, msgs, top):
        if cell is not None:
            yield item, ctx, cell
        else:
            for entity in item:
                yield entity, ctx, None


def walk_runs(doc, msgs=None, top: Iterable | None = None
              ) -> Iterator[tuple[object, InsertContext | None, InsertContext | None]]:
    """`walk`, with the entities between two INSERTs of a block together.

    Yields (entities, ctx, None) for a tuple of consecutive non-INSERT
    entities placed by ctx (one at a time in model space), the same tuple
    object for every placement of the block, and (insert, parent, cell)
    as `walk` does.
    """
    styles = Styles(doc)
    blocks = doc.blocks
    # A block is walked once per placement: its entities (runs of them
    # between INSERTs, and the INSERTs) and its inserts' own parts are
    # listed the first time
    listed: dict[int, list] = {}
    placed: dict[int, tuple] = {}
    targets: dict[int, tuple] = {}      # INSERT -> (block key, block, counts sound, entities)

    def layout(entities, parent: InsertContext | None, names: tuple[str, ...]):
        """One layout's items (entities or insert, parent, cell, the cell's block to walk next)."""
        for is_insert, item in entities:
            if not is_insert:
                yield item, parent, None, None
                continue
            entity = item
            target = targets.get(id(entity))
            if target is None:
                name = entity.dxf.get("name", "")
                block = blocks.get(name)
                target = targets[id(entity)] = (
                    name.lower(), block, _cell_count(entity) is not None,
                    None if block is None else _listed(block))
            key, block, counted, below = target
            if block is None:
                if msgs is not None:
                    msgs.count("INSERT of a missing block (skipped)")
                continue
            if not counted:
                if msgs is not None:
                    msgs.count("MINSERT with a row or column count that is not a positive "
                               "whole number (skipped)")
                continue
            _check_nesting(entity, names, key)
            inner = names + (key,)
            for cell in _insert_cells(entity, parent, styles, placed):
                yield entity, parent, cell, (below, cell, inner)

    def _listed(block) -> list:
        """(True, insert) or (False, a tuple of the entities up to the next insert)."""
        got = listed.get(id(block))
        if got is None:
            got, run = [], []
            for e in block:
                if e.dxftype() == "INSERT":
                    if run:
                        got.append((False, tuple(run)))
                        run = []
                    got.append((True, e))
                else:
                    run.append(e)
            if run:
                got.append((False, tuple(run)))
            listed[id(block)] = got
        return got

    def marked(entities):
        for e in entities:
            yield (True, e) if e.dxftype() == "INSERT" else (False, (e,))

    stack = [layout(marked(doc.modelspace() if top is None else top), None, ())]
    while stack:
        item = next(stack[-1], None)
        if item is None:
            stack.pop()
            continue
        entity, parent, cell, below = item
        yield entity, parent, cell
        if below is not None:
            stack.append(layout(*below))


# ---------------------------------------------------------------- sizing

def _segments(sweep: float, arc_angle: float) -> int:
    """Straight segments of an arc of `sweep` radians, as _arc_points cuts it."""
    return max(1, math.ceil(abs(sweep) / arc_angle - 1e-9))


def _bulge_segments(bulges, arc_angle: float) -> int:
    """Segments of a polyline with these bulges (one per vertex, closed or not)."""
    b = np.nan_to_num(np.abs(np.asarray(bulges, dtype=np.float64)))
    return int(np.maximum(1, np.ceil(4.0 * np.arctan(b) / arc_angle - 1e-9)).sum())


def face_estimate(entity, arc_angle: float) -> int:
    """The faces `entity_faces` makes of one non-INSERT entity, counted cheaply.

    A 3DFACE is 1, a SOLID with thickness a prism of 6, a MESH or polyface
    its face count, a polygon mesh its quads, a curve with thickness its
    segments at `arc_angle` (radians) and its caps; anything else counts 1:
    flat lines and text (they make none), broken entities, and ACIS bodies,
    whose faces are not known until their data is read.
    """
    kind = entity.dxftype()
    try:
        thick = entity.dxf.is_supported("thickness") and bool(entity.dxf.get("thickness", 0.0))
        if kind in ("SOLID", "TRACE"):
            return 6 if thick else 1
        if kind == "MESH":
            return max(1, len(entity.faces))
        if kind == "POLYLINE":
            if entity.is_poly_face_mesh:
                return max(1, sum(1 for v in entity.vertices if v.is_face_record))
            if entity.is_polygon_mesh:
                m, n = entity.dxf.m_count, entity.dxf.n_count
                return max(1, (m if entity.is_m_closed else m - 1)
                           * (n if entity.is_n_closed else n - 1))
            if thick and not entity.is_3d_polyline:
                return _bulge_segments([v.dxf.get("bulge", 0.0) for v in entity.vertices],
                                       arc_angle) + 2
            return 1
        if kind == "LWPOLYLINE":
            return _bulge_segments(entity.lwpoints.values[:, 4], arc_angle) + 2 if thick else 1
        if kind == "CIRCLE":
            return _segments(2 * math.pi, arc_angle) + 2 if thick else 1
        if kind == "ARC":
            sweep = ((math.radians(entity.dxf.end_angle) - math.radians(entity.dxf.start_angle))
                     % (2 * math.pi))
            return _segments(sweep or 2 * math.pi, arc_angle) if thick else 1
    except Exception:  # a broken entity: the walk reports it; here it counts 1
        return 1
    return 1


class Size(NamedTuple):
    """What a layout or an entity expands to: faces, and insert placements."""

    faces: int
    placements: int

    def times(self, cells: int) -> "Size":
        """The size of `cells` placements of a block of this size."""
        return Size(cells * self.faces, cells * (1 + self.placements))


@dataclass
class _Tally:
    """One layout being counted: its entities so far and the deepest nesting below."""

    key: str | None                 # block name, lower case; None for model space
    entities: Iterator
    faces: int = 0
    placements: int = 0
    height: int = 0                 # INSERT levels below the layout's own entities
    deepest: str | None = None      # the block inserted along the deepest chain
    waiting: tuple | None = None    # (insert, cells, key) whose block is being counted
    largest: tuple = (None, Size(0, 0))  # model space only: (entity, its size)


def expansion(doc, arc_angle: float) -> tuple[Size, tuple]:
    """What the drawing expands to, counted without making anything.

    A layout makes its entities' face_estimate faces plus, for each
    INSERT of rows x columns cells, rows x columns times its block's faces
    and 1 + its block's placements. Each block is counted once (memoised)
    and the blocks are walked with an explicit stack. Returns the model
    space's Size and (entity, Size) of its entity that expands most.
    Cycles and nesting below MAX_DEPTH are refused as the walk refuses
    them; missing blocks and bad arrays count nothing.
    """
    blocks = doc.blocks
    size: dict[str, Size] = {}
    height: dict[str, int] = {}
    deepest: dict[str, str | None] = {}

    def chain_below(key: str | None) -> tuple[str, ...]:
        out: list[str] = []
        while key is not None:
            out.append(key)
            key = deepest[key]
        return tuple(out)

    def add(tally: _Tally, entity, n: Size, levels: int = 0, key: str | None = None) -> None:
        tally.faces += n.faces
        tally.placements += n.placements
        if levels > tally.height:
            tally.height, tally.deepest = levels, key
        if tally.key is None and sum(n) > sum(tally.largest[1]):
            tally.largest = (entity, n)

    stack = [_Tally(None, iter(doc.modelspace()))]
    while True:
        tally = stack[-1]
        if tally.waiting is not None:
            insert, cells, key = tally.waiting
            tally.waiting = None
            add(tally, insert, size[key].times(cells), 1 + height[key], key)
            continue
        entity = next(tally.entities, None)
        if entity is None:
            if tally.key is None:
                return Size(tally.faces, tally.placements), tally.largest
            size[tally.key] = Size(tally.faces, tally.placements)
            height[tally.key], deepest[tally.key] = tally.height, tally.deepest
            stack.pop()
            continue
        if entity.dxftype() != "INSERT":
            add(tally, entity, Size(face_estimate(entity, arc_angle), 0))
            continue
        name = entity.dxf.get("name", "")
        block = blocks.get(name)
        cells = _cell_count(entity)
        if block is None or cells is None:
            continue
        key = name.lower()
        names = tuple(t.key for t in stack[1:])
        if key in size:
            if len(names) + 1 + height[key] > MAX_DEPTH:
                _too_deep(entity, names + chain_below(key))
            add(tally, entity, size[key].times(cells[0] * cells[1]), 1 + height[key], key)
            continue
        _check_nesting(entity, names, key)
        tally.waiting = (entity, cells[0] * cells[1], key)
        stack.append(_Tally(key, iter(block)))


def _amount(n: int) -> str:
    return f"{n:,}" if n < 10 ** 15 else f"{n:.3g}"


def _sized(n: Size) -> str:
    return f"{_amount(n.faces)} faces in {_amount(n.placements)} insert placements"


def check_expansion(doc, name: str, max_faces: int, arc_angle: float) -> None:
    """Refuse a drawing that expands to more than max_faces faces or placements.

    EXIT_DATA, one line naming the model-space entity that expands most
    (its handle, block and layer) and its size. `arc_angle` in radians,
    as entity_faces takes it.
    """
    _refuse_beyond(_summary(doc, arc_angle), name, max_faces)


def _summary(doc, arc_angle: float) -> tuple:
    """(faces, placements, the largest model-space part named, its faces,
    its placements): the drawing's expansion as check_expansion reads it,
    in plain values (the parse cache keeps it with the drawing)."""
    total, (entity, part) = expansion(doc, arc_angle)
    what = None
    if entity is not None:
        what = f"{entity.dxftype()} handle {entity.dxf.handle}"
        if entity.dxftype() == "INSERT":
            what += f" block {entity.dxf.get('name', '')!r}"
        # An unknown entity type keeps its layer in raw tags
        layer = (entity.dxf.get("layer", "0") if entity.dxf.is_supported("layer")
                 else _raw_layer(entity))
        what += f" layer {layer}"
    return (int(total.faces), int(total.placements), what, int(part.faces),
            int(part.placements))


def _refuse_beyond(summary: tuple, name: str, max_faces: int) -> None:
    faces, placements, what, part_faces, part_placements = summary
    if max(faces, placements) <= max_faces:
        return
    raise cli.StageError(f"{name}: the drawing expands to {_sized(Size(faces, placements))}, "
                         f"more than --max-faces {_amount(max_faces)}; the largest part is "
                         f"{what}, {_sized(Size(part_faces, part_placements))}")


def walk_inserts(doc, msgs=None) -> Iterator[InsertContext]:
    """Every INSERT placement, nested ones and MINSERT cells included."""
    for _entity, _parent, cell in walk(doc, msgs):
        if cell is not None:
            yield cell


def walk_entities(doc, dxftypes: set[str], msgs=None
                  ) -> Iterator[tuple[object, InsertContext | None]]:
    """Every entity of the given DXF types with the insert that places it."""
    for entity, ctx, cell in walk(doc, msgs):
        if cell is None and entity.dxftype() in dxftypes:
            yield entity, ctx


# ---------------------------------------------------------------- raw faces

FACE_TYPES = {"3DFACE", "SOLID", "TRACE", "MESH", "POLYLINE", "LWPOLYLINE", "LINE",
              "ARC", "CIRCLE", "3DSOLID", "BODY", "REGION"}
CURVE_TYPES = {"LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "ELLIPSE", "SPLINE",
               "XLINE", "RAY"}
NOT_GEOMETRY = {"HATCH", "TEXT", "MTEXT", "DIMENSION", "ARC_DIMENSION", "LARGE_RADIAL_DIMENSION",
                "POINT", "VIEWPORT", "ATTDEF", "ATTRIB", "LEADER", "MLEADER", "MULTILEADER",
                "IMAGE", "WIPEOUT", "LIGHT", "ACAD_TABLE", "TOLERANCE", "SHAPE", "OLEFRAME",
                "OLE2FRAME", "UNDERLAY", "PDFUNDERLAY", "DWFUNDERLAY", "DGNUNDERLAY",
                "HELIX", "MLINE", "SURFACE", "EXTRUDEDSURFACE", "LOFTEDSURFACE",
                "REVOLVEDSURFACE", "SWEPTSURFACE", "PLANESURFACE", "NURBSURFACE", "SEQEND",
                "VERTEX", "SUN", "GEOPOSITIONMARKER", "SECTION"}


class FlatEntity(Exception):
    """The entity is a 2D line (no thickness): it yields no face."""


class BadEntity(Exception):
    """The entity cannot be converted; the message says why (non-fatal)."""


def _ocs_matrix(entity) -> np.ndarray:
    """(3, 3) float rows ux, uy, uz: wcs = ocs @ M."""
    from ezdxf.math import OCS
    # From the extrusion vector itself: a LINE's ocs() is the identity in ezdxf
    ocs = OCS(entity.dxf.get("extrusion", (0.0, 0.0, 1.0)))
    return np.array([tuple(ocs.ux), tuple(ocs.uy), tuple(ocs.uz)], dtype=np.float64)


def _arc_points(center, radius, a0, a1, max_angle) -> list[tuple[float, float]]:
    """Points of the counter-clockwise arc a0 -> a1 (radians), both ends included."""
    sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
    n = max(1, math.ceil(sweep / max_angle - 1e-9))
    return [(center[0] + radius * math.cos(a0 + sweep * k / n),
             center[1] + radius * math.sin(a0 + sweep * k / n)) for k in range(n + 1)]


def _bulge_points(p0, p1, bulge, max_angle) -> list[tuple[float, float]]:
    """Points after p0 up to p1 along a bulged segment (bulge = tan(sweep / 4))."""
    if not bulge:
        return [p1]
    sweep = 4.0 * math.atan(bulge)           # signed: positive counter-clockwise
    cx, cy = p1[0] - p0[0], p1[1] - p0[1]
    chord = math.hypot(cx, cy)
    if chord == 0.0:
        return [p1]
    # Centre of the arc: on the chord's left bisector for a counter-clockwise sweep
    offset = (chord / 2.0) / math.tan(sweep / 2.0)
    mx, my = (p0[0] + p1[0]) / 2.0, (p0[1] + p1[1]) / 2.0
    ox, oy = mx - cy / chord * offset, my + cx / chord * offset
    n = max(1, math.ceil(abs(sweep) / max_angle - 1e-9))
    rx, ry = p0[0] - ox, p0[1] - oy
    pts = []
    for k in range(1, n):
        a = sweep * k / n
        c, s = math.cos(a), math.sin(a)
        pts.append((ox + rx * c - ry * s, oy + rx * s + ry * c))
    pts.append(p1)
    return pts


def _prism(base_xy: list, z: float, thickness: float, closed: bool, caps: bool,
           ocs_to_wcs: np.ndarray) -> list[np.ndarray]:
    """Walls (and caps) of a curve in its OCS extruded by thickness along OCS z.

    base_xy : the curve's (x, y) points in order. Closed curves are turned
    counter-clockwise first so walls face outwards, the top cap up and the
    bottom cap down; an open curve's walls face to the right of the drawing
    direction seen from +z.
    """
    pts = np.asarray(base_xy, dtype=np.float64).reshape(-1, 2)
    if closed and len(pts) > 1 and (pts[0] == pts[-1]).all():
        pts = pts[:-1]
    z0, z1 = sorted((z, z + thickness))
    if closed:
        x, y = pts[:, 0], pts[:, 1]
        twice_area = (np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])
                      + x[-1] * y[0] - x[0] * y[-1])
        if twice_area < 0.0:
            pts = pts[::-1]
    n = len(pts)
    bottom = np.column_stack([pts, np.full(n, z0)]) @ ocs_to_wcs
    top = np.column_stack([pts, np.full(n, z1)]) @ ocs_to_wcs
    # Walls: one quad per edge, bottom i, bottom j, top j, top i
    i = np.arange(n if closed else n - 1)
    j = (i + 1) % n
    faces = list(np.stack([bottom[i], bottom[j], top[j], top[i]], axis=1))
    if closed and caps and n >= 3:
        faces.append(top)
        faces.append(bottom[::-1].copy())
    return faces


def _thickness(entity) -> float:
    """The entity's thickness; FlatEntity when it has none (a 2D line).

    Asked before a curve's outline is cut into segments, so a flat curve
    costs nothing however fine the arc angle.
    """
    thickness = float(entity.dxf.get("thickness", 0.0) or 0.0)
    if thickness == 0.0:
        raise FlatEntity()
    return thickness


def _extruded(entity, thickness, base_xy, z, closed, caps) -> list[np.ndarray]:
    """The prism of a curve's (x, y) outline at height z in its OCS (see _prism)."""
    if len(base_xy) < 2:
        raise BadEntity("fewer than 2 vertices")
    return _prism(base_xy, z, thickness, closed, caps, _ocs_matrix(entity))


def _bulged_outline(points, closed: bool, arc_angle: float):
    """(x, y) outline of polyline points (x, y, bulge), arcs as segments.

    points : (n, 3) float or n (x, y, bulge) tuples. Without bulges the
    outline is the points' (x, y) themselves, an (n, 2) array.
    """
    if len(points) == 0:
        return []
    if isinstance(points, np.ndarray) and not points[:, 2].any():
        return points[:, :2]
    out = [(points[0][0], points[0][1])]
    count = len(points) if closed else len(points) - 1
    for i in range(count):
        x0, y0, b = points[i]
        x1, y1, _ = points[(i + 1) % len(points)]
        out.extend(_bulge_points((x0, y0), (x1, y1), b, arc_angle))
    if closed:
        out.pop()   # the last point repeats the first
    return out


def _mesh_faces(vertices, faces) -> list[np.ndarray]:
    v = np.asarray([tuple(p) for p in vertices], dtype=np.float64).reshape(-1, 3)
    out = []
    for face in faces:
        idx = list(face)
        if any(i < 0 or i >= len(v) for i in idx):
            raise BadEntity("a face refers to a missing vertex")
        out.append(v[idx])
    return out


def _polyline_faces(entity, arc_angle) -> list[np.ndarray]:
    if entity.is_poly_face_mesh:
        _vertices, faces = entity.indexed_faces()
        return [np.array([tuple(p) for p in f.points()], dtype=np.float64) for f in faces]
    if entity.is_polygon_mesh:
        # An M x N grid of quads, closed in M and/or N
        cache = entity.get_mesh_vertex_cache()
        m_count, n_count = entity.dxf.m_count, entity.dxf.n_count
        m_edges = m_count if entity.is_m_closed else m_count - 1
        n_edges = n_count if entity.is_n_closed else n_count - 1
        out = []
        for m in range(m_edges):
            for n in range(n_edges):
                m1, n1 = (m + 1) % m_count, (n + 1) % n_count
                out.append(np.array([tuple(cache[m, n]), tuple(cache[m, n1]),
                                     tuple(cache[m1, n1]), tuple(cache[m1, n])]))
        return out
    if entity.is_3d_polyline:
        if not entity.is_closed:
            raise FlatEntity()
        pts = [tuple(v.dxf.location) for v in entity.vertices]
        if len(pts) < 3:
            raise BadEntity(f"closed 3D polyline with {len(pts)} vertices")
        return [np.array(pts, dtype=np.float64)]
    # A 2D polyline: walls when it has thickness
    thickness = _thickness(entity)
    pts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.get("bulge", 0.0)) for v in entity.vertices]
    outline = _bulged_outline(pts, entity.is_closed, arc_angle)
    z = entity.dxf.get("elevation", (0, 0, 0))[2]
    return _extruded(entity, thickness, outline, z, entity.is_closed, True)


def _acis_faces(entity) -> list[np.ndarray]:
    from ezdxf.acis import api as acis
    try:
        bodies = acis.load_dxf(entity)
        meshes = [m for body in bodies for m in acis.mesh_from_body(body)]
    except Exception as exc:
        raise BadEntity(f"ACIS data not converted ({type(exc).__name__}: {exc})") from None
    faces = [f for mesh in meshes for f in _mesh_faces(mesh.vertices, mesh.faces)]
    if not faces:
        raise BadEntity("ACIS data holds no flat polyhedral faces (curved or empty)")
    return faces


def entity_faces(entity, arc_angle: float) -> list[np.ndarray]:
    """The raw faces of one entity, each (n, 3) float in block (or world) coordinates.

    `arc_angle` is the largest angle (radians) one segment of an arc or
    bulge may span. Raises FlatEntity for a 2D line and BadEntity when the
    entity cannot be converted.
    """
    kind = entity.dxftype()
    dxf = entity.dxf
    if kind == "3DFACE":
        v = [tuple(dxf.vtx0), tuple(dxf.vtx1), tuple(dxf.vtx2), tuple(dxf.get("vtx3", dxf.vtx2))]
        if v[3] == v[2]:
            v.pop()
        return [np.array(v, dtype=np.float64)]
    if kind in ("SOLID", "TRACE"):
        ocs_pts = [tuple(dxf.vtx0), tuple(dxf.vtx1), tuple(dxf.get("vtx3", dxf.vtx2)), tuple(dxf.vtx2)]
        z = ocs_pts[0][2]
        xy = [(p[0], p[1]) for p in ocs_pts]
        if xy[2] == xy[3]:
            xy.pop()
        thickness = float(dxf.get("thickness", 0.0) or 0.0)
        if thickness == 0.0:
            # A flat SOLID faces its extrusion direction: the cap of a prism
            return [_prism(xy, z, 0.0, True, True, _ocs_matrix(entity))[-2]]
        return _prism(xy, z, thickness, True, True, _ocs_matrix(entity))
    if kind == "MESH":
        return _mesh_faces(entity.vertices, entity.faces)
    if kind == "POLYLINE":
        return _polyline_faces(entity, arc_angle)
    if kind == "LWPOLYLINE":
        thickness = _thickness(entity)
        pts = entity.lwpoints.values[:, [0, 1, 4]]     # (n, 3) x, y, bulge
        outline = _bulged_outline(pts, entity.closed, arc_angle)
        return _extruded(entity, thickness, outline, float(dxf.get("elevation", 0.0)),
                         entity.closed, True)
    if kind == "LINE":
        ocs_from_wcs = _ocs_matrix(entity).T
        p0 = np.asarray(tuple(dxf.start)) @ ocs_from_wcs
        p1 = np.asarray(tuple(dxf.end)) @ ocs_from_wcs
        thickness = _thickness(entity)
        if abs(p0[2] - p1[2]) > 1e-9 * (1.0 + np.abs(p0).max()):
            raise BadEntity("a LINE with thickness that is not perpendicular to its extrusion")
        return _extruded(entity, thickness, [p0[:2], p1[:2]], float(p0[2]), False, False)
    if kind in ("ARC", "CIRCLE"):
        c = tuple(dxf.center)
        r = float(dxf.radius)
        if not r > 0.0:
            raise BadEntity(f"radius {r}")
        thickness = _thickness(entity)
        if kind == "CIRCLE":
            pts = _arc_points(c, r, 0.0, 2 * math.pi, arc_angle)[:-1]
            return _extruded(entity, thickness, pts, c[2], True, True)
        pts = _arc_points(c, r, math.radians(dxf.start_angle), math.radians(dxf.end_angle),
                          arc_angle)
        return _extruded(entity, thickness, pts, c[2], False, False)
    if kind in ("3DSOLID", "BODY", "REGION"):
        return _acis_faces(entity)
    raise FlatEntity()


__all__ = ["open_dxf", "read_dxf", "units_of", "check_expansion", "expansion", "face_estimate",
           "Size", "face_limit", "MAX_FACES_OPT", "MAX_FACES", "MAX_DEPTH", "ARC_ANGLE", "InsertContext",
           "Styles", "walk", "walk_runs", "walk_inserts", "walk_entities", "entity_faces", "FlatEntity", "BadEntity", "FACE_TYPES",
           "CURVE_TYPES", "NOT_GEOMETRY", "INSUNITS_NAMES"]
