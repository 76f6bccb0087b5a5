"""Two .circuit files: circuits added, removed or changed, and their emitters.

Circuits are matched by name. The emitters of a circuit are matched by
fixture and type (the first emitter of a fixture with the first, ...), so
that renumbered emitters are not reported; each matched emitter's fields
(lumens, colour, distribution, polygons, position, direction, side) are
compared exactly.
"""
from __future__ import annotations

from collections import defaultdict

from formats.circuit import CircuitFile, Emitter
from walklib.diff.report import Section, Tolerances, change, num, value, vec

POSITIONAL = ("kind", "id", "circuit")    # an emitter's place in the file, not its meaning


def _fields(e: Emitter) -> dict:
    return {k: v for k, v in e.record().items() if k not in POSITIONAL}


def _keyed(cf: CircuitFile, circuit_id: int) -> dict[tuple, Emitter]:
    """A circuit's emitters by (fixture, type, occurrence)."""
    seen: dict[tuple, int] = defaultdict(int)
    out = {}
    for e in cf.emitters_of(circuit_id):
        key = (e.fixture, e.type)
        out[key + (seen[key],)] = e
        seen[key] += 1
    return out


def compare(a: CircuitFile, b: CircuitFile, tol: Tolerances) -> list[Section]:
    s = Section("circuits")
    ca = {c.name: c for c in a.circuits}
    cb = {c.name: c for c in b.circuits}
    lumens = (sum(e.lumens for e in a.emitters), sum(e.lumens for e in b.emitters))
    s.add(f"{len(ca)} -> {len(cb)} circuits, {len(a.emitters)} -> {len(b.emitters)} "
          f"emitters, {num(lumens[0])} -> {num(lumens[1])} lm", False)
    rows: dict = {}
    for name in sorted(set(ca) - set(cb)):
        s.add(f"- {name} (level {num(ca[name].level)}, {len(a.emitters_of(ca[name].id))} "
              "emitters): only in A")
        rows[name] = {"only_in": "A"}
    for name in sorted(set(cb) - set(ca)):
        s.add(f"+ {name} (level {num(cb[name].level)}, {len(b.emitters_of(cb[name].id))} "
              "emitters): only in B")
        rows[name] = {"only_in": "B"}
    shown = 0
    for name in sorted(set(ca) & set(cb)):
        row = _circuit(a, b, ca[name], cb[name])
        if not row:
            continue
        rows[name] = row
        if shown < tol.top:
            s.add(f"{name}: " + "; ".join(row["text"]))
        shown += 1
    if shown > tol.top:
        s.add(f"... and {shown - tol.top} more circuits changed")
    s.data = {"count": [len(ca), len(cb)], "emitters": [len(a.emitters), len(b.emitters)],
              "lumens": list(lumens),
              "circuits": {k: {x: y for x, y in v.items() if x != "text"}
                           for k, v in rows.items()}}
    s.stat = (f"{len(rows)} circuits changed, emitters {len(a.emitters)} -> "
              f"{len(b.emitters)}")
    return [s]


def _circuit(a: CircuitFile, b: CircuitFile, x, y) -> dict:
    """What differs in one circuit both files have: level, label, emitters."""
    text, row = [], {}
    for key in ("level", "label"):
        if getattr(x, key) != getattr(y, key):
            text.append(f"{key} {change(getattr(x, key), getattr(y, key))}")
            row[key] = [getattr(x, key), getattr(y, key)]
    ea, eb = _keyed(a, x.id), _keyed(b, y.id)
    gone = [k for k in ea if k not in eb]
    new = [k for k in eb if k not in ea]
    if gone or new:
        text.append(f"emitters {len(ea)} -> {len(eb)}"
                    + (f", removed {', '.join(f'{k[1]} {k[0]}' for k in gone[:5])}"
                       if gone else "")
                    + (f", added {', '.join(f'{k[1]} {k[0]}' for k in new[:5])}"
                       if new else ""))
    changed = {}
    for k in ea:
        if k in eb:
            fa, fb = _fields(ea[k]), _fields(eb[k])
            diffs = {f: [fa.get(f), fb.get(f)] for f in list(fa) + [f for f in fb if f not in fa]
                     if fa.get(f) != fb.get(f)}
            if diffs:
                changed[f"{k[1]} {k[0]}"] = diffs
    for label, diffs in list(changed.items())[:5]:
        text.append(f"emitter {label}: " + ", ".join(
            f"{f} {change(u, v)}" for f, (u, v) in diffs.items()))
    if len(changed) > 5:
        text.append(f"... and {len(changed) - 5} more emitters changed")
    if not text:
        return {}
    lm = (sum(e.lumens for e in ea.values()), sum(e.lumens for e in eb.values()))
    if lm[0] != lm[1] and (gone or new or len(ea) > 1):
        text.append(f"lumens {num(lm[0])} -> {num(lm[1])}")
    row.update({"emitters": [len(ea), len(eb)], "removed": [list(k[:2]) for k in gone],
                "added": [list(k[:2]) for k in new], "changed": changed, "lumens": list(lm),
                "text": text})
    return row


def render(cf: CircuitFile, tol: Tolerances) -> list[str]:
    """One line per circuit, then one per emitter under it."""
    d = tol.digits
    lines = []
    for c in cf.circuits:
        lines.append(f"circuit {c.name}: level {num(c.level, d)}, label {c.label!r}")
        for e in cf.emitters_of(c.id):
            where = (f"polygons {e.polygons}" if e.polygons is not None else
                     f"at {vec(e.position, d)}" if e.position is not None else "")
            aim = f" direction {vec(e.direction, d)}" if e.direction is not None else ""
            if e.length_axis is not None:
                aim += f" length axis {vec(e.length_axis, d)}"
            lines.append(f"  emitter {e.type} {e.fixture} ({e.fixture_type}): "
                         f"{num(e.lumens, d)} lm, colour {vec(e.color, d)}, "
                         f"{value(e.distribution, 60)} {where}{aim}"
                         + (f" side {e.side}" if e.side != "front" else ""))
    return lines
