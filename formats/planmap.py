"""The .planmap format: what each layer of a 2D floor plan draws, first match wins.

Written by hand. Consumer: plan2dxf (--rules); the built-in defaults
walklib/dxf/plan_defaults.planmap (NCS/AIA layer names, then name
heuristics) are one such file and follow the user's rules. Page:
schemas/planmap.md. Schema: schemas/planmap.schema.json.

A rule matches a curve by its effective layer, innermost block and
effective colour as a .scmap rule does (formats/scmap.py: fnmatch globs,
case-insensitive), except that a layer glob also matches the layer's name
with its external-reference prefix taken off: a bound xref layer
`HOUSE$0$A-WALL` and an xref-dependent `HOUSE|A-WALL` both match "A-WALL*".
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from formats import jsonl
from formats.scmap import rule_matches
from formats.surfaces import Colour

FORMAT = "walkthrough.planmap"
VERSION = "1.0"
MAJOR = 1

# What a layer's curves can be, in the order plan2dxf reports them
ROLES = ("wall", "door", "opening", "glazing", "column", "floor", "pool", "stair", "ceiling",
         "ignore")
MATCH_KEYS = ("layer", "block", "color")
RECORD_KEYS = ("name",) + MATCH_KEYS + ("role",)


def bare_layer(name: str) -> str:
    """A layer name without its external-reference prefix (`XREF$0$`, `XREF|`)."""
    cut = max(name.rfind("$0$") + 3 if "$0$" in name else 0, name.rfind("|") + 1)
    return name[cut:]


@dataclass
class Rule:
    """One rule: what it matches and the role it gives.

    label : how plan2dxf's messages cite it: its "name", else FILE:LINE
    """

    fields: dict
    label: str

    @property
    def role(self) -> str:
        return self.fields["role"]

    def matches(self, layer: str, block: str | None, colour: Colour | None) -> bool:
        return any(rule_matches(self.fields, name, block, colour)
                   for name in dict.fromkeys((layer, bare_layer(layer))))


@dataclass
class PlanMap:
    rules: list[Rule]
    provenance: list = field(default_factory=list)
    description: str | None = None

    def rule_for(self, layer: str, block: str | None, colour: Colour | None) -> Rule | None:
        """The first rule that matches, or None."""
        for rule in self.rules:
            if rule.matches(layer, block, colour):
                return rule
        return None

    def then(self, other: "PlanMap") -> "PlanMap":
        """These rules followed by another file's (the user's before the defaults)."""
        return PlanMap(self.rules + other.rules, self.provenance, self.description)


def dumps(pm: PlanMap) -> bytes:
    header = jsonl.make_header(FORMAT, VERSION, None, pm.provenance)
    if pm.description is not None:
        header["description"] = pm.description
    records = ({k: r.fields[k] for k in RECORD_KEYS if k in r.fields} for r in pm.rules)
    return jsonl.dumps(header, records)


def read(source, name: str | None = None) -> PlanMap:
    """Read and check a .planmap file (path, '-', bytes or binary stream)."""
    data, path = jsonl.read_bytes(source, name)
    header, lines = jsonl.read_lines(data, path, FORMAT, MAJOR, "planmap")
    base = os.path.basename(path)
    rules = [Rule(ln.record, ln.record.get("name") or f"{base}:{ln.number}")
             for ln in lines]
    return PlanMap(rules, header["provenance"], header.get("description"))


def summary(pm: PlanMap) -> list[str]:
    """walkinfo's lines for a .planmap file."""
    by_role = {role: sum(1 for r in pm.rules if r.role == role) for role in ROLES}
    lines = [f"rules: {len(pm.rules)}  (" +
             ", ".join(f"{role} {n}" for role, n in by_role.items() if n) + ")"]
    for r in pm.rules[:20]:
        match = ", ".join(f"{k}={r.fields[k]}" for k in MATCH_KEYS if k in r.fields)
        lines.append(f"  {r.label}: {match or '(all)'} -> {r.role}")
    if len(pm.rules) > 20:
        lines.append(f"  ... and {len(pm.rules) - 20} more rules")
    return lines
