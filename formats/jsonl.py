"""The JSON Lines container that every text format of the chain shares.

A file is a header line followed by one record per line:

    {"format": "walkthrough.poly", "version": "1.0", "units": "in", ...}
    {"id": 0, "surface": "A-WALL", ...}

This module does the parts that are the same for every format, so that each
format module only says what its header and records hold:

- writing: canonical floats (shortest round-trip form, never -0.0, NaN or
  infinity), keys in the order the writer builds them, one record a line,
  a trailing newline; the same data always gives the same bytes;
- reading: the header's format name and major version are checked, then
  every line is parsed and validated against the format's JSON Schema
  (schemas/NAME.schema.json), and a failure names the file, the line and
  the field.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any, Callable, Iterable, Iterator

import fastjsonschema
import numpy as np
import orjson

# The JSON Schemas are package data of the `schemas` package (schemas/*.schema.json)
SCHEMA_PACKAGE = "schemas"

UNITS_M = {
    # name: metres per unit (DXF $INSUNITS names, abbreviated)
    "unitless": 1.0, "in": 0.0254, "ft": 0.3048, "mi": 1609.344, "mm": 0.001,
    "cm": 0.01, "m": 1.0, "km": 1000.0, "yd": 0.9144, "dm": 0.1, "dam": 10.0,
    "hm": 100.0, "uin": 2.54e-8, "mil": 2.54e-5, "um": 1e-6, "nm": 1e-9,
}


class FormatError(Exception):
    """A file that breaks its format, located by file, line and field."""

    def __init__(self, path: str, line: int | None, field: str | None, message: str):
        self.path, self.line, self.field, self.message = path, line, field, message
        where = path
        if line is not None:
            where += f":{line}"
        if field:
            where += f": field '{field}'"
        super().__init__(f"{where}: {message}")


# ---------------------------------------------------------------- writing

class _NonFinite(Exception):
    """A non-finite number met by the fast pass: located by the slow one."""


def _clean(value: Any, where: str = "") -> Any:
    """Values made canonical for output: -0.0 -> 0.0, numpy scalars -> Python.

    Float arrays are checked for finiteness once and passed on to orjson,
    which writes them element by element in the same shortest form.
    Non-finite numbers are a bug in the producer, never data: raise,
    naming where in the record the number is.
    """
    try:
        return _fast(value)
    except _NonFinite:
        return _located(value, where)


def _fast(value: Any) -> Any:
    """_located's values without the bookkeeping of where each one is: the
    plain types by their exact type, anything else as _located does."""
    kind = type(value)
    if kind is float:
        if value != value or value in (math.inf, -math.inf):
            raise _NonFinite
        return value + 0.0
    if kind is dict:
        return {k: _fast(v) for k, v in value.items()}
    if kind is list or kind is tuple:
        return [_fast(v) for v in value]
    if kind is np.ndarray:
        if value.dtype.kind == "f":
            if not np.isfinite(value).all():
                raise _NonFinite
            return np.ascontiguousarray(value, dtype=np.float64) + 0.0
        if value.dtype.kind == "b":
            return value.tolist()
        return np.ascontiguousarray(value, dtype=np.int64)
    if kind is int or kind is str or kind is bool or value is None:
        return value
    try:
        return _located(value)
    except ValueError:
        raise _NonFinite from None


def _located(value: Any, where: str = "") -> Any:
    """_clean, keeping track of where each value is for the error message."""
    if isinstance(value, float):
        if value != value or value in (math.inf, -math.inf):
            raise ValueError(f"non-finite number in output at {where or 'top'}")
        return value + 0.0  # -0.0 + 0.0 == 0.0
    if isinstance(value, dict):
        return {k: _located(v, f"{where}.{k}" if where else k) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_located(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            if not np.all(np.isfinite(value)):
                raise ValueError(f"non-finite number in output at {where or 'top'}")
            return np.ascontiguousarray(value, dtype=np.float64) + 0.0
        if value.dtype.kind == "b":
            return value.tolist()
        return np.ascontiguousarray(value, dtype=np.int64)
    if isinstance(value, np.floating):
        return _located(float(value), where)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def dump_line(record: dict) -> bytes:
    return orjson.dumps(_clean(record), option=orjson.OPT_SERIALIZE_NUMPY) + b"\n"


def dumps(header: dict, records: Iterable[dict]) -> bytes:
    """The whole file as bytes: header line then one line per record."""
    return b"".join(dump_lines(header, records))


def dump_lines(header: dict, records: Iterable[dict]) -> Iterator[bytes]:
    """The file as dumps writes it, one line at a time (for a file too large to
    hold twice: cli.write_output takes the lines)."""
    yield dump_line(header)
    for r in records:
        yield dump_line(r)


def make_header(fmt: str, version: str, units: str | None, provenance: list,
                **extra) -> dict:
    """A header in the shared key order: format, version, units, provenance, ..."""
    h: dict[str, Any] = {"format": fmt, "version": version}
    if units is not None:
        h["units"] = units
        h["meters_per_unit"] = UNITS_M.get(units, 1.0)
    h["provenance"] = provenance
    h.update(extra)
    return h


# ---------------------------------------------------------------- reading

@lru_cache(maxsize=None)
def schema(name: str) -> dict:
    return json.loads(resources.files(SCHEMA_PACKAGE).joinpath(f"{name}.schema.json")
                      .read_text(encoding="utf-8"))


@lru_cache(maxsize=None)
def validator(name: str, part: str) -> Callable[[Any], Any]:
    """A compiled validator for definitions/<part> of schemas/<name>.schema.json."""
    s = schema(name)
    sub = {"$id": s["$id"], "$ref": f"#/definitions/{part}",
           "definitions": s["definitions"]}
    return fastjsonschema.compile(sub, handlers={"https": _local_schema})


def _local_schema(uri: str) -> dict:
    """Resolve https://walkthrough.invalid/schemas/X.schema.json to schemas/X."""
    base = uri.rsplit("/", 1)[-1]
    return schema(base[: -len(".schema.json")])


def _field_of(exc: fastjsonschema.JsonSchemaValueException) -> str:
    parts = list(exc.path or [])[1:]
    out = ""
    for p in parts:
        out += f"[{p}]" if str(p).isdigit() else (f".{p}" if out else str(p))
    return out


@dataclass
class Line:
    number: int   # 1-based line number in the file
    record: dict


def read_lines(data: bytes, path: str, fmt: str, major: int, schema_name: str,
               record_part: str = "record") -> tuple[dict, Iterator[Line]]:
    """Parse and validate a file; return its header and an iterator of records.

    Every record is validated against definitions/<record_part>; the format
    module checks what a schema cannot say (references, counts).
    """
    if not data:
        raise FormatError(path, None, None, f"empty file (expected a {fmt} header line)")
    first = data.find(b"\n")
    header = _parse(data if first < 0 else data[:first], path, 1)
    if not isinstance(header, dict) or "format" not in header:
        raise FormatError(path, 1, "format", f"not a {fmt} file (no header line)")
    if header.get("format") != fmt:
        raise FormatError(path, 1, "format",
                          f"is {header.get('format')!r}, expected {fmt!r}")
    version = str(header.get("version", ""))
    try:
        file_major = int(version.split(".")[0])
    except ValueError:
        raise FormatError(path, 1, "version", f"bad version {version!r}") from None
    if file_major != major:
        raise FormatError(path, 1, "version",
                          f"major version {file_major} is not supported (this reader "
                          f"knows {major}.x)")
    validate(schema_name, "header", header, path, 1)
    check_units(header, path)
    check = validator(schema_name, record_part)

    def records() -> Iterator[Line]:
        for i, raw in enumerate(_lines_after(data, first), start=2):
            rec = _parse(raw, path, i)
            try:
                check(rec)
            except fastjsonschema.JsonSchemaValueException as exc:
                raise FormatError(path, i, _field_of(exc) or None,
                                  _message(exc)) from None
            yield Line(i, rec)

    return header, records()


def _lines_after(data: bytes, first: int) -> Iterator[bytes]:
    """The lines of data after the one ending at `first` (-1: none), as
    data.split(b"\\n") gives them less a last empty one, one at a time (a
    large file is not held twice)."""
    if first < 0:
        return
    pos, size = first + 1, len(data)
    while pos < size:
        end = data.find(b"\n", pos)
        if end < 0:
            yield data[pos:]
            return
        yield data[pos:end]
        pos = end + 1


def check_units(header: dict, path: str) -> None:
    """A header's meters_per_unit is its units' (relative 1e-9), where it has both."""
    units, mpu = header.get("units"), header.get("meters_per_unit")
    if units in UNITS_M and isinstance(mpu, (int, float)) and units != "unitless":
        if not abs(mpu - UNITS_M[units]) <= 1e-9 * UNITS_M[units]:
            raise FormatError(path, 1, "meters_per_unit",
                              f"is {mpu:g} but units {units!r} are {UNITS_M[units]:g} m")


def _message(exc: fastjsonschema.JsonSchemaValueException) -> str:
    msg = exc.message
    # "data.vertices[0] must be array" -> "must be array"
    head = exc.name or "data"
    if msg.startswith(head + " "):
        msg = msg[len(head) + 1:]
    return msg


def _parse(raw: bytes, path: str, line: int) -> Any:
    if not raw.strip():
        raise FormatError(path, line, None, "blank line")
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError as exc:
        raise FormatError(path, line, None, f"not JSON ({exc.msg})") from None


def validate(schema_name: str, part: str, obj: Any, path: str, line: int) -> None:
    """Check obj against definitions/<part> of a schema; FormatError on a break."""
    try:
        validator(schema_name, part)(obj)
    except fastjsonschema.JsonSchemaValueException as exc:
        raise FormatError(path, line, _field_of(exc) or None, _message(exc)) from None


def read_bytes(source, name: str | None = None) -> tuple[bytes, str]:
    """Bytes and a display name from a path, '-', bytes or a binary stream."""
    import sys
    if isinstance(source, (bytes, bytearray)):
        return bytes(source), name or "<bytes>"
    if isinstance(source, (str, os.PathLike)):
        if str(source) == "-":
            return sys.stdin.buffer.read(), name or "-"
        with open(source, "rb") as f:
            return f.read(), name or str(source)
    return source.read(), name or getattr(source, "name", "<stream>")


def peek_format(data: bytes) -> str | None:
    """The format name in a file's first line, or None if it has none."""
    first = data.split(b"\n", 1)[0]
    try:
        h = orjson.loads(first)
    except orjson.JSONDecodeError:
        return None
    return h.get("format") if isinstance(h, dict) else None


# A frame's rows are unit and perpendicular to within this
FRAME_TOLERANCE = 1e-9


class Framed:
    """Coordinates in a frame: a file whose boxes and points are in the axes of
    `frame` ((3, 3) rotation, rows the frame's axes in world coordinates; None:
    the world's own), as the partition, cell and display files may be."""

    frame: np.ndarray | None

    def to_local(self, points) -> np.ndarray:
        """World points or directions (..., 3) in the frame's coordinates."""
        p = np.asarray(points, dtype=np.float64)
        return p if self.frame is None else p @ np.asarray(self.frame).T

    def to_world(self, points) -> np.ndarray:
        """Points or directions (..., 3) in the frame's coordinates, in world coordinates."""
        p = np.asarray(points, dtype=np.float64)
        return p if self.frame is None else p @ np.asarray(self.frame)


def read_frame(header: dict, path: str) -> np.ndarray | None:
    """The header's frame checked to be a rotation (None where there is none)."""
    if "frame" not in header:
        return None
    frame = np.asarray(header["frame"], dtype=np.float64)
    if frame.shape != (3, 3) or not np.all(np.isfinite(frame)):
        raise FormatError(path, 1, "frame", "is not three rows of three numbers")
    if np.abs(frame @ frame.T - np.eye(3)).max() > FRAME_TOLERANCE or np.linalg.det(frame) < 0.0:
        raise FormatError(path, 1, "frame", "is not a rotation (its rows must be unit, "
                          "perpendicular and right-handed)")
    return frame


def bounds_of(points: np.ndarray) -> list[list[float]] | None:
    """[[xmin, ymin, zmin], [xmax, ymax, zmax]] of (n, 3) points, None if empty."""
    if len(points) == 0:
        return None
    return [points.min(axis=0).tolist(), points.max(axis=0).tolist()]
