"""The drawing's lights grouped into circuits: dxf2circuit's work.

Fixtures are INSERTs marked by their attributes or by the schedule's
assign rules; inside each, emitter polygons form one area emitter (a
point emitter at them where the type names a photometric file) and
LIGHT entities point or spot emitters. The schedule's photometric files
(IES LM-63, EULUMDAT) are read here and checked against their own
declared flux (read_ies_types). Loose LIGHTs, emitter polygons
outside fixtures and the schedule's surface rules add emitters of their
own; where nothing lights the model, luminaires are generated
(walklib.lighting.luminaires); area emitters that face out of the
building are turned to emit from their back (walklib.lighting.orient).
Circuits and emitters are then numbered in their documented order.
"""
from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from formats import circuit, ies, jsonl, ldt, lum, poly, sc, scmap
from walklib import cli
from walklib.dxf import dxfscene
from walklib.lighting import luminaires, orient, photometry
from walklib.lighting.emitters import LUMINANCE_RGB
from walklib.geom.polygon import polygon_area


DEFAULT_TYPE = {"lumens": 1000.0, "color": [1.0, 1.0, 1.0], "distribution": {"kind": "diffuse"}}

DEFAULT_EXPONENT = 1.0

# A photometric fixture's point emitter sits this far out of its lens along
# its aim, so that its rays leave the lens rather than strike it
LENS_CLEARANCE_M = 0.001

LIGHT_KINDS = {1: "distant", 2: "point", 3: "spot"}

@dataclass
class Draft:
    """An emitter before circuits are numbered; `order` is its place in the walk."""

    circuit: str
    type: str
    fixture: str
    fixture_type: str
    lumens: float
    color: list[float]
    distribution: dict
    order: int
    polygons: list[int] | None = None
    position: list[float] | None = None
    direction: list[float] | None = None
    side: str = "front"
    length_axis: list[float] | None = None
    in_fixture: bool = False
    generated: bool = False

@dataclass
class Lighting:
    """What dxf2circuit does beyond the drawing's lights (its options)."""

    generate: str = "auto"
    illuminance: float = luminaires.TARGET_LX
    work_plane: float = luminaires.WORK_PLANE_M
    maintenance: float = luminaires.MAINTENANCE_FACTOR
    orient: str = "auto"

class Geometry:
    """The model's ray scene and rooms, built on first use (many models need neither)."""

    def __init__(self, pf: poly.PolyFile, scf: sc.ScFile):
        self.pf, self.scf = pf, scf

    @cached_property
    def scene(self):
        return luminaires.model_scene(self.pf)

    @cached_property
    def rooms(self) -> list[luminaires.Room]:
        return luminaires.find_rooms(self.pf, self.scf, self.scene)

def _world(p, world_from_block: np.ndarray | None) -> np.ndarray:
    """A point (3,) from block to world coordinates (row vectors)."""
    q = np.array([p[0], p[1], p[2], 1.0])
    return (q @ world_from_block)[:3] if world_from_block is not None else q[:3]

def _unit(v: np.ndarray) -> list[float] | None:
    length = float(np.linalg.norm(v))
    return (v / length).tolist() if length > 0.0 else None

def _centroid(polygons: list[poly.Polygon]) -> list[float]:
    """The area-weighted mean of the polygons' vertex means (a lens's middle)."""
    weights = np.array([polygon_area(p.vertices) for p in polygons])
    middles = np.array([np.mean(p.vertices, axis=0) for p in polygons])
    if weights.sum() <= 0.0:
        return middles.mean(axis=0).tolist()
    return (weights @ middles / weights.sum()).tolist()

def _assign_for(schedule: lum.LumFile | None, layer: str, block: str | None) -> dict | None:
    """The first fixture assign rule whose layer and block globs all match."""
    for rule in schedule.fixture_rules() if schedule else ():
        if "layer" in rule and not scmap.glob_matches(rule["layer"], layer):
            continue
        if "block" in rule and not scmap.glob_matches(rule["block"], block):
            continue
        return rule
    return None

def _type_of(schedule, name: str, distributions: dict, msgs) -> dict:
    """A schedule type (lumens, color, distribution), or the counted defaults.

    A photometric type whose record gives no lumens sends the file's own flux
    (walklib/lighting/photometry.py's file_lumens: its candela as they stand,
    times its ballast factors)."""
    if schedule is not None and name in schedule.types:
        t = schedule.types[name]
        distribution = distributions.get(name, t["distribution"])
        if "lumens" in t:
            lumens = float(t["lumens"])
        elif "candela" in distribution:
            lumens = photometry.file_lumens(distribution["candela"])[0]
        else:
            raise cli.StageError(f"type {name!r} gives no lumens and its photometric file "
                                 "was not read")
        return {"lumens": lumens, "color": list(t["color"]), "distribution": distribution}
    msgs.count("fixture types not in the schedule (1000 lm, white, diffuse)")
    return DEFAULT_TYPE

def _length_axis(aim, world_from_block: np.ndarray | None) -> list[float] | None:
    """A photometric emitter's length_axis: the insert's X (else its Y) in the world,
    square to the aim (the world's X and Y outside inserts)."""
    m = world_from_block if world_from_block is not None else np.eye(4)
    return photometry.length_axis_across(aim, [m[0, :3], m[1, :3]])

def _light_emitter(light, ctx, circuit_name, type_name, kind_of_type: dict,
                   fixture: str, order: int) -> Draft:
    """A LIGHT entity as a point, spot or distant emitter in world coordinates."""
    m = ctx.world_from_block if ctx is not None else None
    kind = LIGHT_KINDS.get(light.dxf.get("type", 2), "point")
    p_light = _world(light.dxf.get("location", (0, 0, 0)), m)
    p_target = _world(light.dxf.get("target", (0, 0, -1)), m)
    distribution = kind_of_type["distribution"]
    if kind == "spot" and distribution["kind"] != "ies":
        distribution = {"kind": "spot", "hotspot": float(light.dxf.get("hotspot_angle", 45.0)),
                        "falloff": float(light.dxf.get("falloff_angle", 50.0)),
                        "exponent": float(distribution.get("exponent", DEFAULT_EXPONENT))}
    d = Draft(circuit_name, kind, fixture, type_name, kind_of_type["lumens"],
              kind_of_type["color"], distribution, order)
    if kind != "distant":
        d.position = p_light.tolist()
    if kind != "point":
        d.direction = _unit(p_target - p_light) or [0.0, 0.0, -1.0]
    if kind != "distant" and distribution["kind"] == "ies":
        d.length_axis = _length_axis(d.direction or [0.0, 0.0, -1.0], m)
    return d

def find_circuits(doc, pf: poly.PolyFile, scf: sc.ScFile, schedule: lum.LumFile | None,
                  distributions: dict, msgs: cli.Messages, provenance: list,
                  lighting: Lighting | None = None) -> circuit.CircuitFile:
    """Fixtures, LIGHT entities, emitting polygons and generated luminaires in circuits.

    distributions : type name -> the .circuit "ies" distribution of that type
    """
    lighting = lighting or Lighting()
    geometry = Geometry(pf, scf)
    # Check that every polygon's surface has attributes; find the emitters
    attrs = scf.by_name()
    for p in pf.polygons:
        if p.surface not in attrs:
            raise cli.StageError(f"polygon {p.id}: surface {p.surface!r} has no record "
                                 "in the .sc file")
    emitting = [p for p in pf.polygons if attrs[p.surface].emitter]
    drafts: list[Draft] = []
    fixtures: dict[str, tuple] = {}   # insert path -> (circuit, type name, type)

    # Find the fixtures: marked INSERTs, else the schedule's assign rules
    for ctx in dxfscene.walk_inserts(doc, msgs):
        if any(a.path in fixtures for a in _ancestors(ctx)):
            continue
        if "CIRCUIT" in ctx.attribs:
            circuit_name = ctx.attribs["CIRCUIT"] or ctx.layer
            type_name = ctx.attribs.get("TYPE", "")
        elif (rule := _assign_for(schedule, ctx.layer, ctx.block)) is not None:
            circuit_name, type_name = rule["circuit"], rule["type"]
        else:
            continue
        fixtures[ctx.path] = (ctx, circuit_name, type_name,
                              _type_of(schedule, type_name, distributions, msgs))

    # Collect each fixture's lens polygons as one area emitter (a photometric
    # type's table describes the whole luminaire: a point emitter at the lens)
    claimed: set[int] = set()
    for path, (ctx, circuit_name, type_name, t) in fixtures.items():
        lens = [p for p in emitting if _under(p.source.get("path"), path)]
        if not lens:
            continue
        claimed.update(p.id for p in lens)
        if t["distribution"]["kind"] == "ies":
            aim = _unit(-ctx.world_from_block[2, :3]) or [0.0, 0.0, -1.0]
            out = LENS_CLEARANCE_M / jsonl.UNITS_M.get(pf.units, 1.0)
            drafts.append(Draft(circuit_name, "point", path, type_name, t["lumens"],
                                t["color"], t["distribution"], len(drafts),
                                position=(np.asarray(_centroid(lens)) +
                                          out * np.asarray(aim)).tolist(),
                                direction=aim,
                                length_axis=_length_axis(aim, ctx.world_from_block)))
            continue
        drafts.append(Draft(circuit_name, "area", path, type_name, t["lumens"],
                            t["color"], t["distribution"], len(drafts),
                            polygons=[p.id for p in lens], in_fixture=True))

    # Place LIGHT entities: in fixtures, in plain blocks and in model space
    styles = dxfscene.Styles(doc)
    for light, ctx in dxfscene.walk_entities(doc, {"LIGHT"}, msgs):
        owner = next((a.path for a in _ancestors(ctx) if a.path in fixtures), None)
        if owner is not None:
            _, circuit_name, type_name, t = fixtures[owner]
            drafts.append(_light_emitter(light, ctx, circuit_name, type_name, t, owner,
                                         len(drafts)))
            continue
        layer = styles.layer(light, ctx)
        rule = _assign_for(schedule, layer, ctx.block if ctx else None)
        circuit_name = rule["circuit"] if rule else layer
        type_name = rule["type"] if rule else ""
        t = _type_of(schedule, type_name, distributions, msgs) if rule else DEFAULT_TYPE
        if not rule:
            msgs.count("LIGHT entities outside fixtures with no assign rule (1000 lm)")
        fixture = (ctx.path + "/" if ctx else "") + light.dxf.handle
        drafts.append(_light_emitter(light, ctx, circuit_name, type_name, t, fixture,
                                     len(drafts)))

    # Give fixtures with neither lens nor LIGHT a point emitter at their origin
    lit = {d.fixture for d in drafts}
    for path, (ctx, circuit_name, type_name, t) in fixtures.items():
        if path not in lit:
            m = ctx.world_from_block
            aim = _unit(-m[2, :3]) or [0.0, 0.0, -1.0]
            photometric = t["distribution"]["kind"] == "ies"
            drafts.append(Draft(circuit_name, "point", path, type_name, t["lumens"],
                                t["color"], t["distribution"], len(drafts),
                                position=m[3, :3].tolist(), direction=aim,
                                length_axis=_length_axis(aim, m) if photometric else None))

    # Share each fixture's lumens among its emitters
    per_fixture = Counter(d.fixture for d in drafts if d.fixture in fixtures)
    for d in drafts:
        if d.fixture in fixtures:
            d.lumens = d.lumens / per_fixture[d.fixture]

    # Polygons the schedule's surface rules name, as area emitters
    drafts += _surface_emitters(doc, pf, schedule, claimed, geometry, distributions, msgs,
                                len(drafts))
    for d in drafts:
        if d.type == "area" and d.distribution.get("kind") == "ies":
            msgs.count("area emitters of a photometric type (surface rules): they emit "
                       "diffusely, not by the table")
    drawn = len(drafts)

    # Emitting polygons outside fixtures: one area emitter each, on their layer's circuit
    m2_per_unit2 = jsonl.UNITS_M.get(pf.units, 1.0) ** 2
    for p in emitting:
        if p.id in claimed:
            continue
        msgs.count("emitter polygons outside any fixture (own circuit by layer)")
        emission = attrs[p.surface].emission
        exitance = float(np.dot(LUMINANCE_RGB, emission))
        lumens = exitance * polygon_area(p.vertices) * m2_per_unit2
        color = [c / max(emission) for c in emission] if exitance > 0 else [1.0, 1.0, 1.0]
        if exitance <= 0:
            msgs.count("emitter polygons with no emission in the .sc (1000 lm)")
            lumens = DEFAULT_TYPE["lumens"]
        path = p.source.get("path")
        handle = p.source.get("handle", str(p.id))
        drafts.append(Draft(p.source.get("layer", p.surface), "area",
                            f"{path}/{handle}" if path else handle, "", lumens, color,
                            {"kind": "diffuse"}, len(drafts), polygons=[p.id]))

    # Decide what light the model gets: its own, generated luminaires, or both
    plan = luminaires.lighting_plan(lighting.generate, {"fixtures": drawn,
                                                        "emitter surfaces": len(drafts) - drawn})
    for line in plan.reasons:
        msgs.info(line)
    if plan.generate:
        drafts += _generated(pf, scf, geometry, lighting, msgs, len(drafts))

    # Turn the area emitters to face the rooms they light; apply TILT factors
    if lighting.orient == "auto":
        _orient(drafts, pf, geometry, msgs)
    _apply_tilt(drafts, msgs)
    return _number(drafts, schedule, pf.units, msgs, provenance)

def _entity_colours(doc) -> dict:
    """(insert path or None, handle) -> the effective colour of every face entity."""
    styles = dxfscene.Styles(doc)
    return {(ctx.path if ctx else None, entity.dxf.handle):
            styles.colour(entity, ctx, styles.layer(entity, ctx))
            for entity, ctx in dxfscene.walk_entities(doc, dxfscene.FACE_TYPES)}

def _surface_matches(rule: dict, layer: str, surface: str, colour, room, role) -> bool:
    """Whether a polygon is one a surface rule names (every field it has must match)."""
    return (("layer" not in rule or scmap.glob_matches(rule["layer"], layer))
            and ("surface" not in rule or scmap.glob_matches(rule["surface"], surface))
            and ("color" not in rule or (colour is not None and colour.aci == rule["color"]))
            and ("zone" not in rule or (room is not None
                                        and scmap.glob_matches(rule["zone"], room.name)))
            and ("part" not in rule or role == rule["part"]))

def _surface_emitters(doc, pf: poly.PolyFile, schedule, claimed: set[int], geometry: Geometry,
                      distributions: dict, msgs, order: int) -> list[Draft]:
    """The area emitters of the schedule's surface rules, one per rule and layer (or room).

    Polygons a fixture claims are left alone; the first rule that names a
    polygon takes it. The polygons claimed here are added to `claimed`.
    """
    rules = schedule.surface_rules() if schedule else []
    if not rules:
        return []
    colour_of = _entity_colours(doc) if any("color" in r for r in rules) else {}
    by_room = any("zone" in r or "part" in r for r in rules)
    role_of = luminaires.roles(geometry.rooms) if by_room else {}
    groups: dict[tuple[int, str], list[int]] = {}
    for i, p in enumerate(pf.polygons):
        if p.id in claimed:
            continue
        source = p.source or {}
        layer = source.get("layer", p.surface)
        colour = colour_of.get((source.get("path"), source.get("handle")))
        room, role = role_of.get(i, (None, None))
        for k, rule in enumerate(rules):
            if _surface_matches(rule, layer, p.surface, colour, room, role):
                key = room.name if "zone" in rule or "part" in rule else layer
                groups.setdefault((k, key), []).append(p.id)
                break
    drafts = []
    for (k, key), ids in sorted(groups.items()):
        rule = rules[k]
        t = _type_of(schedule, rule["type"], distributions, msgs)
        claimed.update(ids)
        drafts.append(Draft(rule["circuit"], "area", key, rule["type"], t["lumens"], t["color"],
                            t["distribution"], order + len(drafts), polygons=ids))
    for k, rule in enumerate(rules):
        if not any(g[0] == k for g in groups):
            msgs.count("surface rules of the schedule that name no polygon")
    return drafts

def _generated(pf: poly.PolyFile, scf: sc.ScFile, geometry: Geometry, lighting: Lighting,
               msgs, order: int) -> list[Draft]:
    """Generated luminaires in every room, one circuit per room, and their summary."""
    rooms = geometry.rooms
    if not rooms:
        msgs.info("generated luminaires: no rooms found (no zone layers, no ceilings with "
                  "a floor below)")
        return []
    layouts, skipped = luminaires.lay_luminaires(rooms, pf, scf, geometry.scene,
                                                 lighting.illuminance, lighting.work_plane,
                                                 lighting.maintenance)
    drafts = []
    for lay in layouts:
        for (row, col), p_lum in zip(lay.cells, lay.positions):
            drafts.append(Draft(lay.room.name, "spot", f"{lay.room.name}[{row},{col}]",
                                luminaires.FIXTURE_TYPE, lay.lumens, list(luminaires.COLOR),
                                dict(luminaires.DOWNLIGHT), order + len(drafts),
                                position=p_lum.tolist(), direction=[0.0, 0.0, -1.0],
                                generated=True))
    # Report rooms, luminaires and lumens
    maintained = sum(lay.lumens * len(lay.positions) for lay in layouts)
    initial = sum(lay.installed_lumens for lay in layouts)
    kinds = Counter(lay.room.found_by for lay in layouts)
    found = ", ".join(f"{n} from {kind}s" for kind, n in sorted(kinds.items()))
    msgs.info(f"generated luminaires: {len(layouts)} rooms ({found}), "
              f"{len(drafts)} luminaires, {maintained:.6g} lm maintained "
              f"({initial:.6g} lm initial, maintenance factor {lighting.maintenance:g}) "
              f"for {lighting.illuminance:g} lx on a work plane {lighting.work_plane:g} m "
              "above the floor")
    for lay in layouts:
        rho = {part: lay.luminance_reflectance(part) for part in ("ceiling", "walls", "floor")}
        msgs.info(f"  {lay.room.name}: {lay.area_m2:.4g} m^2, {len(lay.positions)} x "
                  f"{lay.lumens:.4g} lm, spacing {lay.spacing_m:.3g} m at "
                  f"{lay.mounting_m:.3g} m over the work plane, room index "
                  f"{lay.room_index:.3g}, UF {lay.uf:.3f} (reflectances: ceiling "
                  f"{rho['ceiling']:.2f}, walls {rho['walls']:.2f}, floor {rho['floor']:.2f})")
    for why in skipped:
        msgs.info(f"  no luminaires in {why}")
    return drafts

def _orient(drafts: list[Draft], pf: poly.PolyFile, geometry: Geometry, msgs) -> None:
    """Set the side each area emitter shines from, and say how many were turned."""
    areas = [d for d in drafts if d.type == "area"]
    if not areas:
        return
    index_of = {p.id: i for i, p in enumerate(pf.polygons)}
    rooms = geometry.rooms if any(not d.in_fixture for d in areas) else []
    sides = orient.emitting_sides(pf, geometry.scene, rooms,
                                  [([index_of[i] for i in d.polygons], not d.in_fixture)
                                   for d in areas])
    turned = Counter()
    for d, (side, rule) in zip(areas, sides):
        d.side = side
        if side == "back":
            turned[rule] += 1
    why = {"room": "faced out of the room they bound",
           "escape": "faced out of the building"}
    if turned:
        msgs.info(f"turned {sum(turned.values())} of {len(areas)} area emitters to shine from "
                  "their back: their front " +
                  "; ".join(f"{why[r]} ({n})" for r, n in sorted(turned.items())))

def _ancestors(ctx):
    while ctx is not None:
        yield ctx
        ctx = ctx.parent

def _under(path: str | None, fixture_path: str) -> bool:
    return path is not None and (path == fixture_path or path.startswith(fixture_path + "/"))

def _number(drafts: list[Draft], schedule, units: str, msgs,
            provenance: list) -> circuit.CircuitFile:
    """Circuits sorted by name, emitters by (circuit, fixture, kind), ids in order."""
    declared = schedule.circuits if schedule else {}
    names = sorted(set(declared) | {d.circuit for d in drafts})
    drawn = {d.circuit for d in drafts if not d.generated}
    circuits = []
    for i, name in enumerate(names):
        rec = declared.get(name)
        if rec is None and name in drawn:
            msgs.count("circuits not in the schedule (level 1)")
        circuits.append(circuit.Circuit(i, name, rec.get("label", "") if rec else "",
                                        float(rec["level"]) if rec else 1.0))
    ids = {c.name: c.id for c in circuits}
    ordered = sorted(drafts, key=lambda d: (ids[d.circuit], d.fixture, d.type, d.order))
    emitters = [circuit.Emitter(i, ids[d.circuit], d.type, d.fixture, d.fixture_type,
                                d.lumens, list(d.color), d.distribution, d.polygons,
                                d.position, d.direction, d.side, d.length_axis)
                for i, d in enumerate(ordered)]
    # Report circuits, emitters per circuit and lumens
    cf = circuit.CircuitFile(units, circuits, emitters, provenance)
    if not circuits:
        msgs.info("no lights in the model and none generated: writing a .circuit with no "
                  "circuits")
    for c in circuits:
        if not cf.emitters_of(c.id):
            msgs.warn(f"circuit {c.name!r} has no emitters (later stages skip it)")
    msgs.info(f"{len(circuits)} circuits, {len(emitters)} emitters, "
              f"{sum(e.lumens for e in emitters):.6g} lm")
    for c in circuits:
        mine = cf.emitters_of(c.id)
        msgs.info(f"  {c.name}: {len(mine)} emitters, {sum(e.lumens for e in mine):.6g} lm")
    cf.counts = dict(msgs.warnings)
    return cf

# Photometric files by extension: their reader and what they are called
PHOTOMETRIC_READERS = {".ies": (ies, "IES file"), ".ldt": (ldt, "EULUMDAT file")}

FLUX_TOLERANCE = 0.05


def read_ies_types(schedule: lum.LumFile, inputs: list, msgs: cli.Messages | None = None,
                   roots=(), tolerance: float = FLUX_TOLERANCE) -> dict:
    """The "ies" distribution of each schedule type that names a photometric file.

    The file (.ies: IES LM-63, .ldt: EULUMDAT) is resolved in the schedule's
    folder and must lie inside it or one of `roots` (formats/named.py), as
    must a TILT file it names; each file read is added to `inputs`. Each
    table's flux is checked against the file's own numbers
    (walklib/lighting/photometry.py's flux_check) and reported on `msgs`;
    beyond `tolerance` the type is refused.
    """
    out = {}
    folder = schedule.photometric_files(roots)
    for name, t in sorted(schedule.types.items()):
        if t["distribution"]["kind"] != "ies":
            continue
        file = t["distribution"]["file"]
        where = (schedule.path, schedule.type_lines.get(name), "distribution.file")
        reader = PHOTOMETRIC_READERS.get(os.path.splitext(file)[1].lower())
        if reader is None:
            raise jsonl.FormatError(*where, f"{file!r} is neither .ies (IES LM-63) nor .ldt "
                                    "(EULUMDAT)")
        module, what = reader
        path = folder.resolve(file, *where)
        ies_in = cli.read_input(path)
        named_before = len(folder.read_files)
        options = {"folder": folder.beside(path)} if module is ies else {}
        table = cli.read_format(module, ies_in, f"{what} of type {name!r}", **options)
        inputs.append(ies_in)
        inputs += [cli.Input(p, data) for p, data in folder.read_files[named_before:]]
        record = table.record()
        _check_flux(name, file, record, tolerance, msgs, t.get("lumens"))
        out[name] = {"kind": "ies", "file": file, "sha256": ies_in.sha256, "candela": record}
    return out


def _check_flux(name: str, file: str, record: dict, tolerance: float, msgs,
                scheduled: float | None = None) -> None:
    """Say how a type's table agrees with its file's declared flux, and what its
    emitters send (the schedule's lumens, else the file's); refuse beyond `tolerance`."""
    got, want, what, agrees = photometry.flux_check(record, tolerance)
    shape, _, length, width = photometry.opening(record)
    details = "" if shape == "point" else f", opening {shape} {length:.3g} x {width:.3g} m"
    if not photometry.is_eulumdat(record) and ies.ballast(record) != 1.0:
        details += f", ballast factor {ies.ballast(record):g}"
    if want is None:
        line = f"{got:.6g} lm from the table ({what})"
    else:
        line = (f"{got:.6g} lm from the table, {want:.6g} lm declared ({what}), "
                f"{100.0 * (got - want) / want:+.2f} %")
    if msgs is not None:
        if scheduled is None:
            sends, how = photometry.file_lumens(record)
            sent = f"; sends {sends:.6g} lm, the file's ({how})"
        else:
            sent = f"; sends {scheduled:.6g} lm, the schedule's"
        msgs.info(f"photometry: type {name!r} ({file}, {photometry.describe(record)}{details}): "
                  + line + sent)
    if not agrees:
        why = ("the table and the declared flux differ" if photometry.is_eulumdat(record)
               else "the table gives more than its lamps")
        raise cli.StageError(f"{file} (type {name!r}): {line}: {why} by over "
                             f"{100.0 * tolerance:g} % (--flux-tolerance)")


def _apply_tilt(drafts: list[Draft], msgs) -> None:
    """Scale photometric emitters with TILT data by the factor at their aim."""
    factors = []
    for d in drafts:
        table = d.distribution.get("candela") if d.distribution.get("kind") == "ies" else None
        if table and table.get("tilt"):
            factor = photometry.tilt_factor(table, d.direction, d.length_axis)
            d.lumens *= factor
            factors.append(factor)
    if factors:
        msgs.info(f"photometry: {len(factors)} emitters scaled by their TILT factors "
                  f"({min(factors):.4g} .. {max(factors):.4g})")
