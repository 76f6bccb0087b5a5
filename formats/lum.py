"""The .lum format: the luminaire schedule (types, assignments, circuits).

Written by hand. Consumer: dxf2circuit. Page: schemas/lum.md.
Schema: schemas/lum.schema.json.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from formats import jsonl, named

FORMAT = "walkthrough.lum"
VERSION = "1.1"    # 1.1: a photometric type may leave its lumens to its file
MAJOR = 1

TYPE_KEYS = ("kind", "type", "lumens", "color", "distribution")
ASSIGN_KEYS = ("kind", "match", "layer", "block", "surface", "color", "zone", "part",
               "circuit", "type")
# What each kind of assign rule may name: INSERTs and LIGHTs, or polygons
FIXTURE_KEYS = ("layer", "block")
SURFACE_KEYS = ("layer", "surface", "color", "zone", "part")
CIRCUIT_KEYS = ("kind", "name", "level", "label")


@dataclass
class LumFile:
    """A schedule; `directory` is where its photometric files are looked up.

    types      : type name -> its record (lumens, color, distribution; a photometric
                 type without lumens sends its file's flux)
    assigns    : assign records in file order (first match wins)
    circuits   : circuit name -> its record (level, label)
    type_lines : type name -> the line of its record (for messages)
    """

    types: dict[str, dict] = field(default_factory=dict)
    assigns: list[dict] = field(default_factory=list)
    circuits: dict[str, dict] = field(default_factory=dict)
    provenance: list = field(default_factory=list)
    directory: str = "."
    path: str = "-"
    type_lines: dict[str, int] = field(default_factory=dict)

    def photometric_files(self, roots=()) -> named.Folder:
        """Where the photometric files (.ies, .ldt) the types name are read: relative
        to the schedule's folder, inside it or one of `roots` (formats/named.py)."""
        return named.Folder(self.directory, [self.directory, *roots])

    def fixture_rules(self) -> list[dict]:
        """The assign rules that make INSERTs and LIGHT entities fixtures, in file order."""
        return [r for r in self.assigns if r.get("match", "fixtures") == "fixtures"]

    def surface_rules(self) -> list[dict]:
        """The assign rules that make polygons area emitters, in file order."""
        return [r for r in self.assigns if r.get("match") == "surfaces"]


def dumps(lf: LumFile) -> bytes:
    header = jsonl.make_header(FORMAT, VERSION, None, lf.provenance)

    def ordered(rec: dict, keys) -> dict:
        return {k: rec[k] for k in keys if k in rec}

    records = ([ordered(r, TYPE_KEYS) for r in lf.types.values()] +
               [ordered(r, ASSIGN_KEYS) for r in lf.assigns] +
               [ordered(r, CIRCUIT_KEYS) for r in lf.circuits.values()])
    return jsonl.dumps(header, records)


def read(source, name: str | None = None) -> LumFile:
    """Read and check a .lum file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "lum")
    directory = os.path.dirname(path) if isinstance(source, (str, os.PathLike)) or name \
        else "."
    lf = LumFile(provenance=header["provenance"], directory=directory or ".", path=path)
    assign_lines = []
    for ln in lines:
        r = ln.record
        if r["kind"] == "type":
            if r["type"] in lf.types:
                raise jsonl.FormatError(path, ln.number, "type",
                                        f"type {r['type']!r} is declared twice")
            lf.types[r["type"]] = r
            lf.type_lines[r["type"]] = ln.number
        elif r["kind"] == "assign":
            _check_assign(r, path, ln.number)
            lf.assigns.append(r)
            assign_lines.append(ln.number)
        else:
            if r["name"] in lf.circuits:
                raise jsonl.FormatError(path, ln.number, "name",
                                        f"circuit {r['name']!r} is declared twice")
            lf.circuits[r["name"]] = r
    # Check that every assignment names a declared type
    for r, number in zip(lf.assigns, assign_lines):
        if r["type"] not in lf.types:
            raise jsonl.FormatError(path, number, "type",
                                    f"type {r['type']!r} has no type record")
    return lf


def _check_assign(r: dict, path: str, number: int) -> None:
    """An assign rule names something, and only what its kind of rule can match."""
    surfaces = r.get("match") == "surfaces"
    allowed = SURFACE_KEYS if surfaces else FIXTURE_KEYS
    wrong = [k for k in SURFACE_KEYS + FIXTURE_KEYS if k in r and k not in allowed]
    if wrong:
        raise jsonl.FormatError(path, number, wrong[0],
                                f"a {'surface' if surfaces else 'fixture'} rule cannot name "
                                f"a {wrong[0]}" + ("" if surfaces else
                                                   ' (add "match": "surfaces")'))
    if not any(k in r for k in allowed):
        raise jsonl.FormatError(path, number, "layer",
                                "a surface rule needs a layer, surface, color, zone or part"
                                if surfaces else "an assign rule needs a layer or block glob")


def summary(lf: LumFile) -> list[str]:
    """walkinfo's lines for a .lum file."""
    lines = [f"types: {len(lf.types)}  assignments: {len(lf.assigns)}  "
             f"circuits: {len(lf.circuits)}"]
    for t in lf.types.values():
        dist = t["distribution"]
        flux = f"{t['lumens']:g} lm" if "lumens" in t else "the file's lumens"
        lines.append(f"  type {t['type']}: {flux}, {dist['kind']}"
                     + (f" {dist['file']}" if "file" in dist else ""))
    for c in lf.circuits.values():
        lines.append(f"  circuit {c['name']}: level {c['level']:g}"
                     + (f"  {c['label']}" if "label" in c else ""))
    return lines
