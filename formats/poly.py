"""The .poly format: planar simple polygons in world coordinates.

Producer: dxf2poly (and the repair filters, .poly -> .poly).
Consumers: dxf2circuit, partition, cells, radiosity, mkdisplay, walkinfo.
Page: schemas/poly.md. Schema: schemas/poly.schema.json.
"""
from __future__ import annotations

import gc
from collections import Counter
from itertools import chain
from operator import itemgetter
from dataclasses import dataclass, field

import numpy as np
import orjson

from formats import jsonl
from formats.area import polygon_area

FORMAT = "walkthrough.poly"
VERSION = "1.0"
MAJOR = 1

# What every consumer relies on, checked on read (see `check_geometry`)
MAX_COORDINATE = 1e12     # model units: beyond any building, and far from float64 overflow
MAX_ID = 2**53 - 1        # the largest integer a JSON number holds exactly
PLANARITY = 1e-2          # largest vertex distance from the polygon's plane / its diameter
ALIGNMENT = 0.985         # least cosine between the stated normal and the winding's (10 deg)
MIN_AREA = 1e-14          # least area / diameter^2: below it the polygon has no plane


@dataclass
class Polygon:
    """One planar simple polygon.

    vertices : (n, 3) float, n >= 3, counter-clockwise seen from the front
    normal   : (3,) float, unit, the front side (right-hand rule)
    source   : where it came from: DXF entity handle, type, layer, insert path
    parents  : ids of the input polygons a filter made this one from
    """

    id: int
    surface: str
    vertices: np.ndarray
    normal: np.ndarray
    source: dict = field(default_factory=dict)
    parents: list[int] | None = None

    def record(self) -> dict:
        r = {"id": self.id, "surface": self.surface,
             "vertices": self.vertices, "normal": self.normal}
        if self.source:
            r["source"] = self.source
        if self.parents is not None:
            r["parents"] = list(self.parents)
        return r


@dataclass
class PolyFile:
    units: str
    polygons: list[Polygon]
    provenance: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)   # further header fields (counts, ...)

    def header(self) -> dict:
        return jsonl.make_header(FORMAT, VERSION, self.units, self.provenance, **self.extra)

    def surfaces(self) -> list[str]:
        """Surface names in first-use order."""
        return list(dict.fromkeys(p.surface for p in self.polygons))

    def all_vertices(self) -> np.ndarray:
        if not self.polygons:
            return np.zeros((0, 3))
        return np.concatenate([p.vertices for p in self.polygons])


def dumps(pf: PolyFile) -> bytes:
    """The file's bytes: jsonl.dumps of the header and every record.

    The coordinates of all polygons are checked and made canonical at once
    (finite, -0.0 as 0.0) and each record handed to orjson as plain lists,
    which it writes in the same shortest form as the arrays; a polygon
    whose fields are not of the plain types (float arrays, int id, str
    surface, str source values) is written the general way, and a number
    that is not finite is located and reported by it.
    """
    lines = _dump_records(pf.polygons)
    if lines is None:
        return jsonl.dumps(pf.header(), (p.record() for p in pf.polygons))
    return b"".join([jsonl.dump_line(pf.header()), *lines])


def _dump_records(polygons: list[Polygon]) -> list[bytes] | None:
    """Each polygon's line as jsonl.dump_line writes its record, or None
    where a coordinate is not finite (the caller's general path says where)."""
    sizes = []
    for p in polygons:
        v, n = p.vertices, p.normal
        if (type(v) is not np.ndarray or v.dtype.kind != "f" or v.ndim != 2
                or v.shape[1] != 3 or type(n) is not np.ndarray
                or n.dtype.kind != "f" or n.shape != (3,)):
            return None                   # not plain (k, 3) and (3,) floats: the general way
        sizes.append(len(v))
    if not polygons:
        return []
    every = np.concatenate([p.vertices for p in polygons]).astype(np.float64) + 0.0
    normals = np.concatenate([p.normal for p in polygons]).astype(np.float64).reshape(-1, 3) + 0.0
    if not (np.isfinite(every).all() and np.isfinite(normals).all()):
        return None
    # Each polygon's vertices as a row of one (m, k, 3) array per size k
    size = np.array(sizes)
    start = np.cumsum(size) - size
    views: list = [None] * len(polygons)
    for k in np.unique(size).tolist():
        index = np.flatnonzero(size == k)
        block = every[start[index][:, None] + np.arange(k)]
        for i, rows in zip(index.tolist(), block):
            views[i] = rows
    dump, option = orjson.dumps, orjson.OPT_SERIALIZE_NUMPY
    out = []
    for p, v, normal in zip(polygons, views, normals):
        source = p.source
        if (type(p.id) is not int or type(p.surface) is not str
                or (source and not all(type(x) is str for x in source.values()))):
            out.append(jsonl.dump_line(p.record()))
            continue
        r = {"id": p.id, "surface": p.surface, "vertices": v, "normal": normal}
        if source:
            r["source"] = source
        if p.parents is not None:
            r["parents"] = jsonl._clean(list(p.parents))
        out.append(dump(r, option=option) + b"\n")
    return out


def write(pf: PolyFile, stream) -> None:
    stream.write(dumps(pf))


def read(source, name: str | None = None) -> PolyFile:
    """Read and check a .poly file (path, '-', bytes or binary stream).

    Records of the plain form (the fields the schema names, of the exact
    JSON types it asks for) are checked in bulk, polygons of one vertex
    count at a time; a file with any other line is read line by line
    through the schema validator, which names the line and field of the
    first break (or accepts what the bulk check was too strict for).
    """
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "poly")
    was_on = gc.isenabled()
    gc.disable()                  # many objects made, none garbage: nothing to collect
    try:
        polys = _read_plain(data, path)
        if polys is None:
            polys = _read_lines(lines, path)
    finally:
        if was_on:
            gc.enable()
    extra = {k: v for k, v in header.items()
             if k not in ("format", "version", "units", "meters_per_unit", "provenance")}
    return PolyFile(header["units"], polys, header["provenance"], extra)


def _read_lines(lines, path: str) -> list[Polygon]:
    """The polygons of the records, each validated by the schema, then checked."""
    polys: list[Polygon] = []
    numbers: list[int] = []
    seen: set[int] = set()
    for ln in lines:
        r = ln.record
        if r["id"] in seen:
            raise jsonl.FormatError(path, ln.number, "id", f"duplicate polygon id {r['id']}")
        seen.add(r["id"])
        v = np.asarray(r["vertices"], dtype=np.float64)
        n = np.asarray(r["normal"], dtype=np.float64)
        _check_normal(n, path, ln.number)
        polys.append(Polygon(r["id"], r["surface"], v, n, r.get("source", {}),
                             r.get("parents")))
        numbers.append(ln.number)
    check_geometry(polys, path, numbers)
    return polys


def _check_normal(n: np.ndarray, path: str, line: int) -> None:
    length = float(np.linalg.norm(n))
    if not 0.999 < length < 1.001:
        raise jsonl.FormatError(path, line, "normal", f"not a unit vector (length {length:.6g})")


_REQUIRED = frozenset(("id", "surface", "vertices", "normal"))
_FIELDS = _REQUIRED | {"source", "parents"}
_SOURCE_REQUIRED = frozenset(("handle", "type", "layer"))
_SOURCE_FIELDS = _SOURCE_REQUIRED | {"path", "block"}
_NUMBERS = frozenset((int, float))


def _plain(records: list) -> bool:
    """True when the schema accepts every record whatever its numbers,
    provided each vertex and normal is a list of 3 ints or floats (the
    caller checks those in bulk): every record a dict of the record's
    fields, of the exact types the schema asks for; ids distinct."""
    if set(map(type, records)) != {dict}:
        return False
    for keys in set(map(tuple, map(dict.keys, records))):
        if not _REQUIRED <= set(keys) <= _FIELDS:
            return False
    ids = list(map(itemgetter("id"), records))
    surfaces = list(map(itemgetter("surface"), records))
    vertices = list(map(itemgetter("vertices"), records))
    if (set(map(type, ids)) != {int} or min(ids) < 0 or len(set(ids)) != len(ids)
            or set(map(type, surfaces)) != {str} or not all(surfaces)
            or set(map(type, vertices)) != {list} or min(map(len, vertices)) < 3
            or set(map(type, map(itemgetter("normal"), records))) != {list}):
        return False
    sources = [r["source"] for r in records if "source" in r]
    if sources:
        if set(map(type, sources)) != {dict}:
            return False
        for keys in set(map(tuple, map(dict.keys, sources))):
            if not _SOURCE_REQUIRED <= set(keys) <= _SOURCE_FIELDS:
                return False
        if not set(map(type, chain.from_iterable(map(dict.values, sources)))) <= {str}:
            return False
    parents = [r["parents"] for r in records if "parents" in r]
    if parents:
        if set(map(type, parents)) != {list}:
            return False
        every = list(chain.from_iterable(parents))
        if every and (set(map(type, every)) != {int} or min(every) < 0):
            return False
    return True


def _read_plain(data: bytes, path: str) -> list[Polygon] | None:
    """The polygons of a file whose records are all plain (see `_plain`), its
    vertices parsed and checked for each vertex count at once; None for a
    file with any other line, left to `_read_lines`."""
    first = data.find(b"\n")
    if first < 0:
        return []
    raw = data[first + 1:].split(b"\n")
    if raw and not raw[-1]:
        raw.pop()
    loads = orjson.loads
    try:
        records = [loads(line) for line in raw]
    except orjson.JSONDecodeError:
        return None
    if not records:
        return []
    if not _plain(records):
        return None
    by_size: dict[int, list[int]] = {}
    for i, v in enumerate(map(itemgetter("vertices"), records)):
        by_size.setdefault(len(v), []).append(i)
    groups: dict[int, tuple[list[int], np.ndarray, np.ndarray]] = {}
    views: list = [None] * len(records)
    for k, index in by_size.items():
        vertices = [records[i]["vertices"] for i in index]
        normal = [records[i]["normal"] for i in index]
        try:
            kinds = set(map(type, chain.from_iterable(chain.from_iterable(vertices))))
            kinds.update(map(type, chain.from_iterable(normal)))
            if not kinds <= _NUMBERS:
                return None
            v = np.array(vertices, dtype=np.float64)
            n = np.array(normal, dtype=np.float64)
        except (TypeError, ValueError):     # a vertex that is not a list of 3
            return None
        if v.shape != (len(index), k, 3) or n.shape != (len(index), 3):
            return None
        groups[k] = (index, v, n)
        for i, row, normal_row in zip(index, v, n):
            views[i] = (row, normal_row)
    # Unit normals: any not plainly unit is measured as _read_lines does, in file order
    doubtful = []
    for index, _v, n in groups.values():
        length = np.sqrt((n * n).sum(axis=1))
        doubtful.extend(index[j] for j in
                        np.flatnonzero(~((0.9995 < length) & (length < 1.0005))).tolist())
    for i in sorted(doubtful):
        _check_normal(views[i][1], path, i + 2)
    polys = [Polygon(r["id"], r["surface"], row, normal, r.get("source", {}), r.get("parents"))
             for r, (row, normal) in zip(records, views)]
    _check_groups(polys, path, None, groups)
    return polys


def check_geometry(polygons: list[Polygon], path: str, lines: list[int] | None = None) -> None:
    """The invariants every consumer of a .poly relies on, checked at once
    for the polygons of each vertex count; the first broken one is a
    FormatError naming its line and field:

    - ids at most MAX_ID, coordinates finite and at most MAX_COORDINATE;
    - a plane: area at least MIN_AREA x diameter^2 (no collinear or repeated
      vertices only), every vertex within PLANARITY x diameter of the plane;
    - the stated normal within 10 degrees of the winding's (right-hand rule);
    - simple: no two edges cross (no bow-ties); edges may touch, as the
      seams by which exporters draw a polygon with a hole do.
    """
    lines = lines or [i + 2 for i in range(len(polygons))]
    _check_groups(polygons, path, lines, None)


def _check_groups(polygons: list[Polygon], path: str, lines: list[int] | None,
                  groups: dict | None) -> None:
    """check_geometry's checks; groups: the polygons already stacked by vertex
    count in the order of each count's first polygon, k -> (their numbers,
    (m, k, 3) vertices, (m, 3) normals), else they are stacked here.
    lines None: polygon i is on line i + 2."""
    def line(i: int) -> int:
        return lines[i] if lines is not None else i + 2

    by_size: dict[int, list[int]] = {}
    for i, p in enumerate(polygons):
        if p.id > MAX_ID:
            raise jsonl.FormatError(path, line(i), "id", f"{p.id} exceeds {MAX_ID}")
        if groups is None:
            by_size.setdefault(len(p.vertices), []).append(i)
    if groups is None:
        groups = {k: (index, np.stack([polygons[i].vertices for i in index]),
                      np.stack([polygons[i].normal for i in index]))
                  for k, index in by_size.items()}
    for k, (index, v, stated) in groups.items():
        bad = ~np.isfinite(v).all(axis=(1, 2)) | (np.abs(v) > MAX_COORDINATE).any(axis=(1, 2))
        if bad.any():
            i = index[int(np.argmax(bad))]
            raise jsonl.FormatError(path, line(i), "vertices", "a coordinate is not finite or "
                                    f"exceeds {MAX_COORDINATE:g} in magnitude")
        centred = v - v.mean(axis=1, keepdims=True)
        twice_area = np.cross(centred, np.roll(centred, -1, axis=1)).sum(axis=1)
        length = np.linalg.norm(twice_area, axis=1)
        diameter = 2.0 * np.linalg.norm(centred, axis=2).max(axis=1)
        flat = ~(0.5 * length >= MIN_AREA * diameter ** 2) | (diameter == 0)
        if flat.any():
            i = index[int(np.argmax(flat))]
            raise jsonl.FormatError(path, line(i), "vertices",
                                    "no area: the vertices are collinear or repeated")
        unit = twice_area / length[:, None]
        agree = (unit * stated).sum(axis=1)
        bad = ~(agree >= ALIGNMENT)
        if bad.any():
            i = index[int(np.argmax(bad))]
            raise jsonl.FormatError(path, line(i), "normal", "contradicts the vertex order "
                                    f"(angle {np.degrees(np.arccos(np.clip(agree[bad][0], -1, 1))):.0f}"
                                    " degrees from the right-hand rule's)")
        off = np.abs((centred * unit[:, None, :]).sum(axis=2)).max(axis=1)
        bad = off > PLANARITY * diameter
        if bad.any():
            i = index[int(np.argmax(bad))]
            raise jsonl.FormatError(path, line(i), "vertices", "not planar: a vertex lies "
                                    f"{off[bad][0] / diameter[bad][0]:.3g} of the diameter off "
                                    "the plane")
        if k >= 4:
            crossed = _self_crossing(centred, unit)
            if crossed.any():
                i = index[int(np.argmax(crossed))]
                raise jsonl.FormatError(path, line(i), "vertices",
                                        "not simple: two of its edges cross")


def _self_crossing(centred: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """(m,) bool: polygons (m, k, 3) two of whose non-adjacent edges cross,
    tested in each polygon's plane (dropping its normal's largest axis)."""
    m, k, _ = centred.shape
    drop = np.abs(unit).argmax(axis=1)
    keep = np.array([[1, 2], [0, 2], [0, 1]])[drop]                     # (m, 2)
    xy = np.take_along_axis(centred, keep[:, None, :], axis=2)           # (m, k, 2)
    a, b = xy, np.roll(xy, -1, axis=1)
    out = np.zeros(m, dtype=bool)
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue                                                  # adjacent: share vertex 0
            out |= _segments_meet(a[:, i], b[:, i], a[:, j], b[:, j])
    return out


def _segments_meet(p, q, r, s) -> np.ndarray:
    """(m,) bool: segment p-q crosses segment r-s (in 2D), each passing
    strictly through the other; touching and overlapping edges do not count
    (the seams by which exporters draw a polygon with a hole)."""
    def orient(a, b, c):
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                       - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    return (orient(p, q, r) * orient(p, q, s) < 0) & (orient(r, s, p) * orient(r, s, q) < 0)


def summary(pf: PolyFile) -> list[str]:
    """walkinfo's lines for a .poly file."""
    verts = pf.all_vertices()
    b = jsonl.bounds_of(verts)
    per_surface = Counter(p.surface for p in pf.polygons)
    sizes = Counter(len(p.vertices) for p in pf.polygons)
    area = sum(polygon_area(p.vertices) for p in pf.polygons)
    lines = [f"polygons: {len(pf.polygons)}",
             f"surfaces: {len(per_surface)}",
             f"vertices: {len(verts)}  (per polygon: " +
             ", ".join(f"{k}:{v}" for k, v in sorted(sizes.items())[:8]) + ")",
             f"area: {area:.6g} {pf.units}^2"]
    if b:
        lines.append("bounds: [" + ", ".join(f"{x:.6g}" for x in b[0]) + "] .. [" +
                     ", ".join(f"{x:.6g}" for x in b[1]) + "]")
    lines.append("polygons per surface:")
    for s, c in per_surface.most_common(12):
        lines.append(f"  {c:8d}  {s}")
    if len(per_surface) > 12:
        lines.append(f"  ... and {len(per_surface) - 12} more surfaces")
    return lines

