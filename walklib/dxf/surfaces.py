"""Surface attributes by precedence: dxf2sc's work.

Each surface name of the .poly gets its reflectance, transmittance,
emission and flags from the first of: the user's .scmap rules, the
drawing's true colour or colour index, the built-in NCS/AIA and
EnergyPlus rules (walklib.dxf.materials), in the order the man page of
dxf2sc gives.
"""
from __future__ import annotations

from collections import Counter

from formats import poly, sc, scmap
from walklib import cli
from walklib.dxf import materials
from formats.surfaces import Colour, parse_surface_name


def resolve(surface: str, layer: str, block: str | None, colours: dict[str, Colour],
            user_map: scmap.ScMap | None) -> tuple[dict, list[str]]:
    """The attribute fields of one surface and the levels that set them, highest first."""
    name_layer, own_colour = parse_surface_name(surface)
    layer_colour = colours.get(layer.lower(), colours.get(name_layer.lower()))
    colour = own_colour or layer_colour or Colour(aci=7)
    fields: dict = {}
    applied: list[str] = []
    # Level 4: an ACI colour is paint of reflectance 0.8 rgb / 255
    if colour.rgb is None:
        fields["reflectance"] = materials.aci_reflectance(colour.aci)
        applied.append(f"aci:{colour.aci}")
    # Level 3: the NCS/AIA layer rules, then the EnergyPlus colours
    found = materials.default_rules().attributes_for(layer, block, colour)
    if found:
        fields.update(found[0])
        applied.append(found[1])
    elif materials.is_glass_name(layer) or materials.is_glass_name(name_layer):
        fields.update(materials.GLASS)
        applied.append("name:glass")
    # Level 2: a true colour is a measured reflectance; on glass, its tint
    if colour.rgb is not None:
        source = "truecolor:entity" if own_colour else "truecolor:layer"
        if max(fields.get("transmittance", [0.0])) > 0.0:
            if max(colour.rgb) > 0:
                top = max(colour.rgb)
                fields["transmittance"] = [t * (c / top) for t, c in
                                           zip(fields["transmittance"], colour.rgb)]
            applied.append(source + ":tint")
        else:
            fields["reflectance"] = materials.true_colour_reflectance(colour.rgb)
            applied.append(source)
    # Level 1: the user's mapping rules
    if user_map is not None:
        found = user_map.attributes_for(layer, block, colour, surface)
        if found:
            fields.update(found[0])
            applied.append(f"map:{found[1]}")
    applied.reverse()
    return fields, applied

def surface_attributes(pf: poly.PolyFile, colours: dict[str, Colour],
                       user_map: scmap.ScMap | None, msgs: cli.Messages,
                       provenance: list) -> sc.ScFile:
    """One sc.Surface per surface name of the .poly, decided by precedence.

    colours : lower-case layer name -> the layer table's colour (dxfscene.Styles)
    """
    # Gather each surface's polygon contexts (layer, innermost block) in order
    contexts: dict[str, list[tuple[str, str | None]]] = {}
    for p in pf.polygons:
        layer = p.source.get("layer") or parse_surface_name(p.surface)[0]
        ctx = (layer, p.source.get("block"))
        seen = contexts.setdefault(p.surface, [])
        if ctx not in seen:
            seen.append(ctx)
    surfaces = []
    deciding: Counter = Counter()
    for name in sorted(contexts):
        # Decide by the first polygon's context; note surfaces split between rules
        decided = [resolve(name, layer, block, colours, user_map)
                   for layer, block in contexts[name]]
        fields, applied = decided[0]
        if any(a != applied for _, a in decided[1:]):
            msgs.count("surfaces whose polygons match different rules (first polygon's used)")
        front, clamped_front = materials.clamp_reflectance(fields["reflectance"])
        back, clamped_back = materials.clamp_reflectance(
            fields.get("back_reflectance", fields["reflectance"]))
        if clamped_front or clamped_back:
            msgs.count(f"surfaces with reflectance clamped to {materials.RHO_MAX}")
        transmittance = list(fields.get("transmittance", [0.0, 0.0, 0.0]))
        excess = max(max(a + t for a, t in zip(rho, transmittance)) for rho in (front, back))
        if excess > 1.0 + 1e-9:
            raise cli.StageError(f"surface {name!r}: reflectance + transmittance = {excess:g} "
                                 f"in a channel (from {'; '.join(applied)}): a surface cannot "
                                 "reflect and pass on more light than it receives")
        surfaces.append(sc.Surface(
            name, front, back,
            transmittance=transmittance,
            emission=list(fields.get("emission", [0.0, 0.0, 0.0])),
            emitter=fields.get("emitter", False),
            two_sided=fields.get("two_sided", True),
            opaque=fields.get("opaque", True),
            rule="; ".join(applied)))
        deciding[applied[0].split(":", 1)[0]] += 1
    msgs.info(f"{len(surfaces)} surfaces: " +
              ", ".join(f"{k} {v}" for k, v in sorted(deciding.items())))
    return sc.ScFile(pf.units, surfaces, provenance, dict(msgs.warnings))
