"""The .circuit format: the independent sets of lights and their emitters.

Producer: dxf2circuit. Consumers: radiosity, mkdisplay, dxf2template,
walkinfo. Page: schemas/circuit.md. Schema: schemas/circuit.schema.json.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from formats import jsonl

FORMAT = "walkthrough.circuit"
VERSION = "1.1"    # 1.1: a photometric emitter's length_axis (1.0 files read as before)
MAJOR = 1

# How far from unit length, and from square to its direction, a length_axis may be
AXIS_TOLERANCE = 1e-6


@dataclass
class Circuit:
    id: int
    name: str
    label: str
    level: float

    def record(self) -> dict:
        return {"kind": "circuit", "id": self.id, "name": self.name,
                "label": self.label, "level": self.level}


@dataclass
class Emitter:
    """One light: area polygons, a point, spot or distant light, or daylight (sky, sun).

    polygons  : .poly ids (area); the lumens are shared by polygon area;
                sky, sun: the aperture polygons daylight comes in through
    side      : "front" or "back": the side of the polygons that emits (area)
    position  : (3,) float, world units (point, spot)
    direction : (3,) float, unit, world (spot, distant, sun: the way sunlight travels;
                a point or a sky may have one)
    color     : (3,) float, 0..1
    length_axis : (3,) float, unit, world, across the direction (point, spot): where
                a photometric table's 0 degree horizontal angle points (None: the
                world axis least aligned with the direction)
    """

    id: int
    circuit: int
    type: str
    fixture: str
    fixture_type: str
    lumens: float
    color: list[float]
    distribution: dict
    polygons: list[int] | None = None
    position: list[float] | None = None
    direction: list[float] | None = None
    side: str = "front"
    length_axis: list[float] | None = None

    def record(self) -> dict:
        r = {"kind": "emitter", "id": self.id, "circuit": self.circuit, "type": self.type,
             "fixture": self.fixture, "fixture_type": self.fixture_type}
        for key in ("polygons", "position", "direction", "length_axis"):
            value = getattr(self, key)
            if value is not None:
                r[key] = value
        if self.side != "front":   # written only where it is not the default
            r["side"] = self.side
        r.update({"lumens": self.lumens, "color": self.color,
                  "distribution": self.distribution})
        return r


@dataclass
class CircuitFile:
    units: str
    circuits: list[Circuit]
    emitters: list[Emitter]
    provenance: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)

    def emitters_of(self, circuit_id: int) -> list[Emitter]:
        return [e for e in self.emitters if e.circuit == circuit_id]


def dumps(cf: CircuitFile) -> bytes:
    header = jsonl.make_header(FORMAT, VERSION, cf.units, cf.provenance)
    if cf.counts:
        header["counts"] = dict(sorted(cf.counts.items()))
    records = [c.record() for c in cf.circuits] + [e.record() for e in cf.emitters]
    return jsonl.dumps(header, records)


def read(source, name: str | None = None) -> CircuitFile:
    """Read and check a .circuit file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "circuit")
    circuits: list[Circuit] = []
    emitters: list[Emitter] = []
    for ln in lines:
        r = dict(ln.record)
        kind = r.pop("kind")
        if kind == "circuit":
            if emitters:
                raise jsonl.FormatError(path, ln.number, "kind",
                                        "a circuit record after the emitter records")
            if r["id"] != len(circuits):
                raise jsonl.FormatError(path, ln.number, "id",
                                        f"circuit id {r['id']}, expected {len(circuits)}")
            if circuits and r["name"] <= circuits[-1].name:
                raise jsonl.FormatError(path, ln.number, "name",
                                        f"circuit {r['name']!r} is a duplicate or out of "
                                        "name order")
            circuits.append(Circuit(**r))
        else:
            if r["id"] != len(emitters):
                raise jsonl.FormatError(path, ln.number, "id",
                                        f"emitter id {r['id']}, expected {len(emitters)}")
            if r["circuit"] >= len(circuits):
                raise jsonl.FormatError(path, ln.number, "circuit",
                                        f"circuit id {r['circuit']} is not declared")
            if "length_axis" in r:
                _check_length_axis(r, path, ln.number)
            emitters.append(Emitter(**r))
    return CircuitFile(header["units"], circuits, emitters, header["provenance"],
                       header.get("counts", {}))


def _check_length_axis(r: dict, path: str, number: int) -> None:
    """A length_axis is a unit vector square to its emitter's direction (the nadir
    where it has none)."""
    axis = r["length_axis"]
    aim = r.get("direction") or [0.0, 0.0, -1.0]
    size = sum(x * x for x in axis) ** 0.5
    aim_size = sum(x * x for x in aim) ** 0.5
    if abs(size - 1.0) > AXIS_TOLERANCE:
        raise jsonl.FormatError(path, number, "length_axis", "is not a unit vector")
    if aim_size == 0.0 or abs(sum(a * b for a, b in zip(axis, aim))) > \
            AXIS_TOLERANCE * aim_size:
        raise jsonl.FormatError(path, number, "length_axis",
                                "is not square to the emitter's direction")


def summary(cf: CircuitFile) -> list[str]:
    """walkinfo's lines for a .circuit file."""
    lines = [f"circuits: {len(cf.circuits)}  emitters: {len(cf.emitters)}  "
             f"lumens: {sum(e.lumens for e in cf.emitters):.6g}"]
    for c in cf.circuits:
        mine = cf.emitters_of(c.id)
        kinds = Counter(e.type for e in mine)
        lines.append(f"  {c.id:4d} {c.name}: level {c.level:g}, {len(mine)} emitters (" +
                     ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) +
                     f"), {sum(e.lumens for e in mine):.6g} lm" +
                     (f"  {c.label}" if c.label else ""))
    return lines
