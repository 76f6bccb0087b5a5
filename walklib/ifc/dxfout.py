"""The model as a 3D DXF drawing, the same bytes for the same model.

What goes where (ifc2dxf --help says the same):

- each element's polygons: one MESH entity per element and layer (a face
  per polygon, vertices shared), with XDATA "IFC" = its GlobalId and class;
- each light fixture: an INSERT on layer E-LITE of a block of its own
  (LIGHT-<type>-<GlobalId>) holding its body, the faces that face down on
  E-LITE-EMIT-<material> (its lens, an area emitter for dxf2circuit), the rest on
  E-LITE-<class>-<material>; ATTRIBs CIRCUIT and TYPE (which dxf2circuit
  reads) and NAME, GUID, SPACE;
- each room (IfcSpace): its outline, a closed LWPOLYLINE at its floor on
  layer A-AREA-BNDY (flat: dxf2poly draws no face of it), its label as a
  TEXT on A-AREA-IDEN, a named VIEW from its middle at eye height along its
  longer side (dxf2template's viewpoint) and a GROUP of the entities of the
  elements that bound it, its fixtures, outline and label (dxf2template's
  group);
- the header: $INSUNITS and $MEASUREMENT from the unit assignment, the
  site as $LATITUDE, $LONGITUDE and $NORTHDIRECTION (radians, from +Y to
  true north counter-clockwise), which dxf2circuit's daylight reads.

ezdxf writes fresh GUIDs, dates and a metadata record into every file;
here they are fixed and the CLASSES section sorted, as walklib/dxf/drawing.py
does for the DXF front end's own drawings.
"""
from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Polygon

from formats import jsonl
from walklib.dxf.drawing import drawing_bytes, new_drawing
from walklib.ifc.model import Model, layer_part

EYE_HEIGHT_M = 1.6
LENS_MM = 24.0
IMPERIAL = {"in", "ft"}
# Layer colours (ACI) by NCS prefix; others white
COLOURS = {"A-WALL": 7, "A-GLAZ": 4, "A-DOOR": 30, "A-FLOR": 8, "A-CLNG": 9, "A-ROOF": 1,
           "A-COLS": 7, "A-STRS": 6, "A-FURN": 3, "E-LITE": 2, "E-LITE-EMIT": 2, "A-AREA": 5,
           "M-EQPM": 5, "A-GENM": 7}


def _colour(layer: str) -> int:
    for n in (3, 2):
        key = "-".join(layer.split("-")[:n])
        if key in COLOURS:
            return COLOURS[key]
    return 7


def _mesh(space, polygons: list[np.ndarray], layer: str):
    index: dict[tuple, int] = {}
    vertices: list[tuple] = []
    faces = []
    for p in polygons:
        face = []
        for v in p:
            key = tuple(float(c) + 0.0 for c in v)
            if key not in index:
                index[key] = len(vertices)
                vertices.append(key)
            face.append(index[key])
        faces.append(tuple(face))
    mesh = space.add_mesh(dxfattribs={"layer": layer})
    with mesh.edit_data() as data:
        data.vertices = vertices
        data.faces = faces
    return mesh


def _unique(name: str, used: set[str]) -> str:
    base = layer_part(name) or "ROOM"
    out, n = base, 1
    while out.upper() in used:
        n += 1
        out = f"{base}_{n}"
    used.add(out.upper())
    return out


def model_dxf(model: Model) -> bytes:
    """The drawing's bytes (R2013 ASCII DXF)."""
    doc = new_drawing("R2013")
    unit_m = jsonl.UNITS_M.get(model.units, 1.0)
    doc.header["$INSUNITS"] = model.insunits
    doc.header["$MEASUREMENT"] = 0 if model.units in IMPERIAL else 1
    if model.site is not None:
        doc.header["$LATITUDE"] = float(model.site[0])
        doc.header["$LONGITUDE"] = float(model.site[1])
        doc.header["$NORTHDIRECTION"] = math.radians(model.north)
    doc.appids.add("IFC")
    layers = {k for e in model.elements for k in e.faces}
    layers |= {k for f in model.fixtures for k in f.faces} | {"E-LITE"}
    if model.rooms:
        layers |= {"A-AREA-BNDY", "A-AREA-IDEN"}
    for layer in sorted(layers):
        doc.layers.add(layer, color=_colour(layer))
    msp = doc.modelspace()
    handles: dict[str, list] = {}
    for e in model.elements:
        for layer, polys in e.faces.items():
            mesh = _mesh(msp, polys, layer)
            mesh.set_xdata("IFC", [(1000, e.gid), (1000, e.ifc_class)])
            handles.setdefault(e.gid, []).append(mesh)
    tags = ("CIRCUIT", "TYPE", "NAME", "GUID", "SPACE")
    for fx in model.fixtures:
        name = f"LIGHT-{layer_part(fx.type_name)}-{layer_part(fx.gid)}"
        block = doc.blocks.new(name=name)
        for layer, polys in fx.faces.items():
            _mesh(block, polys, layer)
        for tag in tags:
            block.add_attdef(tag, (0.0, 0.0), dxfattribs={"layer": "E-LITE", "height": 0.1 / unit_m,
                                                         "flags": 1})
        at = tuple(float(c) + 0.0 for c in fx.origin)
        insert = msp.add_blockref(name, at, dxfattribs={"layer": "E-LITE"})
        for tag, value in zip(tags, (fx.circuit, fx.type_name, fx.name, fx.gid, fx.space)):
            insert.add_attrib(tag, value, at, dxfattribs={"layer": "E-LITE",
                                                          "height": 0.1 / unit_m, "flags": 1})
        insert.set_xdata("IFC", [(1000, fx.gid), (1000, "light fixture")])
        handles.setdefault(fx.gid, []).append(insert)
    views: set[str] = set()
    groups: set[str] = set()
    for room in model.rooms:
        outline = msp.add_lwpolyline([tuple(float(c) for c in p) for p in room.outline],
                                     close=True, dxfattribs={"layer": "A-AREA-BNDY",
                                                             "elevation": float(room.floor_z)})
        region = Polygon(room.outline)
        middle = region.centroid if region.contains(region.centroid) else \
            region.representative_point()
        label = msp.add_text(room.label, dxfattribs={"layer": "A-AREA-IDEN",
                                                     "height": 0.25 / unit_m})
        label.set_placement((middle.x, middle.y, room.floor_z))
        eye = np.array([middle.x, middle.y, room.floor_z + min(
            EYE_HEIGHT_M / unit_m, 0.6 * (room.top_z - room.floor_z))])
        x0, y0, x1, y1 = region.bounds
        along = np.array([1.0, 0.0, 0.0]) if x1 - x0 >= y1 - y0 else np.array([0.0, 1.0, 0.0])
        reach = 0.5 * max(x1 - x0, y1 - y0)
        target = eye + reach * along
        doc.views.new(_unique(room.label, views), dxfattribs={
            "target": tuple(float(c) for c in target),
            "direction": tuple(float(c) for c in eye - target),
            "focal_length": LENS_MM})
        group = doc.groups.new(_unique(room.label, groups), description=room.gid)
        members = [h for gid in sorted(room.members) for h in handles.get(gid, [])]
        group.extend(members + [outline, label])
    return drawing_bytes(doc)


def ies_text(name: str, table: dict) -> bytes:
    """An IES LM-63-2002 file of a fixture type's intensity table (absolute photometry:
    candela as the model gives them for its flux, TILT=NONE, no luminous opening)."""
    def numbers(xs) -> str:
        return " ".join(f"{float(x):.6g}" for x in xs)
    code = {"C": 1, "B": 2, "A": 3}[table["kind"]]
    lines = ["IESNA:LM-63-2002", f"[LUMCAT] {name}", "[MANUFAC] from the IFC model's "
             "IfcLightSourceGoniometric", "TILT=NONE",
             f"1 -1 1 {len(table['vertical'])} {len(table['horizontal'])} {code} 2 0 0 0",
             "1 1 0", numbers(table["vertical"]), numbers(table["horizontal"])]
    lines += [numbers(row) for row in table["candela"]]
    return ("\n".join(lines) + "\n").encode()


__all__ = ["model_dxf", "ies_text"]
