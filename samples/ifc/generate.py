"""Building information models written with IfcOpenShell's authoring API.

    python samples/ifc/generate.py [OUTDIR]
    python samples/ifc/generate.py OUTDIR --name NAME --schema IFC4 --storeys 3 --rooms 6x2

The first form writes OUTDIR/ifc2x3.ifc and OUTDIR/ifc4.ifc (OUTDIR
defaults to this folder): one room of 5 x 4 m on a storey 3 m floor to
floor, in IFC2X3 and IFC4. What each has, as BIM tools export it:

- four walls 0.2 m thick, each with a door (0.9 x 2.1 m, its leaf standing
  open at right angles to the wall, into the room) and a window (1.2 x
  1.2 m from a sill at 0.9 m: a frame and a glass pane styled transparent),
  each in an IfcOpeningElement voiding its wall (IfcRelVoidsElement) and
  filled by it (IfcRelFillsElement);
- a floor slab (IfcSlab FLOOR) under the storey and a roof slab (IfcSlab
  ROOF) over it, 0.2 m thick, so the room is 2.8 m high;
- materials (Concrete, Brick, Timber, Glass, Aluminium) by IfcRelAssociatesMaterial,
  surface styles on the representation items;
- an IfcSpace (name "101", long name "Office") filling the room, with
  IfcRelSpaceBoundary records to its walls and slabs;
- four light fixtures (IfcLightFixture in IFC4; IfcFlowTerminal typed by
  IfcLightFixtureType in IFC2X3) of one type "Panel-600" whose
  representation map carries an IfcLightSourceGoniometric (3,000 lm,
  4,000 K, a cosine intensity distribution of type C), two on each of the circuits "C1" and "C2"
  (IfcDistributionCircuit in IFC4, IfcElectricalCircuit in IFC2X3);
- the site at 52.52 N 13.40 E with true north 30 degrees counter-clockwise
  from the model's +Y; units metres.

The second form writes one model of any size: --storeys storeys of a grid
of --rooms (columns x rows) rooms, exterior walls with a window each (and
one door on the ground floor), interior walls with a door each, slabs
between the storeys and a roof, one space and two fixtures a room; the
fixtures of each room on that room's space and no circuit (--circuits
none), or on two circuits per storey (--circuits storey). --part arch
leaves the fixtures out and --part elec writes only the fixtures with
their spaces and circuits: the two files of a federated model.

The output is byte-identical from run to run: GlobalIds are derived from
each product's class and name (so the two files of a federated model share
their storeys and spaces) or a counter, the header's time stamp and the
owner histories' dates fixed.
"""
from __future__ import annotations

import argparse
import hashlib
import math
import os
import sys
import uuid

import ifcopenshell
import ifcopenshell.api.aggregate
import ifcopenshell.api.context
import ifcopenshell.api.feature
import ifcopenshell.api.material
import ifcopenshell.api.owner
import ifcopenshell.api.owner.settings
import ifcopenshell.api.project
import ifcopenshell.api.root
import ifcopenshell.api.style
import ifcopenshell.api.unit
import ifcopenshell.guid

ROOM_X, ROOM_Y = 5.0, 4.0          # room grid spacing (wall centre lines), m
STOREY = 3.0                       # floor to floor
SLAB = 0.2                         # slab thickness
WALL = 0.2                         # wall thickness
DOOR_W, DOOR_H = 0.9, 2.1
WIN_W, WIN_H, SILL = 1.2, 1.2, 0.9
FRAME = 0.06                       # window frame width
FIXTURE = (0.6, 0.6, 0.06)         # light fixture body, m
FIXTURE_GAP = 0.01                 # between the ceiling and the fixture's top
SITE = (52.52, 13.40)
TRUE_NORTH_DEG = 30.0
LUMENS, KELVIN = 3000.0, 4000.0


class Writer:
    """One IFC file being written: contexts, styles, materials, boxes."""

    def __init__(self, schema: str, unit: str = "m", site_at=(0.0, 0.0, 0.0)):
        self.f = ifcopenshell.api.project.create_file(version=schema)
        self.schema = schema
        f = self.f
        if schema == "IFC2X3":      # IFC2X3 requires an owner history on every rooted entity
            person = f.createIfcPerson(None, "Walkthrough", None)
            org = f.createIfcOrganization(None, "walkthrough", None)
            pao = f.createIfcPersonAndOrganization(person, org)
            app = f.createIfcApplication(org, "0.1", "samples/ifc/generate.py", "walkthrough")
            ifcopenshell.api.owner.settings.get_user = lambda _f: pao
            ifcopenshell.api.owner.settings.get_application = lambda _f: app
        else:                       # IFC4 on: none (whatever a file written before set)
            ifcopenshell.api.owner.settings.get_user = lambda _f: None
            ifcopenshell.api.owner.settings.get_application = lambda _f: None
        self.project = ifcopenshell.api.root.create_entity(f, ifc_class="IfcProject",
                                                           name="Walkthrough sample")
        length = ifcopenshell.api.unit.add_si_unit(f, unit_type="LENGTHUNIT",
                                                   prefix="MILLI" if unit == "mm" else None)
        area = ifcopenshell.api.unit.add_si_unit(f, unit_type="AREAUNIT")
        angle = ifcopenshell.api.unit.add_si_unit(f, unit_type="PLANEANGLEUNIT")
        ifcopenshell.api.unit.assign_unit(f, units=[length, area, angle])
        self.scale = 1000.0 if unit == "mm" else 1.0
        model = ifcopenshell.api.context.add_context(f, context_type="Model")
        t = math.radians(TRUE_NORTH_DEG)
        model.TrueNorth = f.createIfcDirection((-math.sin(t), math.cos(t)))
        self.model = model
        self.body = ifcopenshell.api.context.add_context(
            f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW",
            parent=model)
        self.site = ifcopenshell.api.root.create_entity(f, ifc_class="IfcSite", name="Site")
        self.site.RefLatitude = _dms(SITE[0])
        self.site.RefLongitude = _dms(SITE[1])
        self.site.ObjectPlacement = self.placement(site_at)
        ifcopenshell.api.aggregate.assign_object(f, relating_object=self.project,
                                                 products=[self.site])
        self.building = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuilding",
                                                            name="Building")
        self.building.ObjectPlacement = self.placement((0.0, 0.0, 0.0))
        ifcopenshell.api.aggregate.assign_object(f, relating_object=self.site,
                                                 products=[self.building])
        self.styles: dict[str, object] = {}
        self.materials: dict[str, object] = {}
        self.material_of: dict[str, list] = {}

    # -- resources
    def style(self, name: str, rgb, transparency: float = 0.0):
        if name not in self.styles:
            s = ifcopenshell.api.style.add_style(self.f, name=name)
            ifcopenshell.api.style.add_surface_style(
                self.f, style=s, ifc_class="IfcSurfaceStyleRendering",
                attributes={"SurfaceColour": {"Name": None, "Red": rgb[0], "Green": rgb[1],
                                              "Blue": rgb[2]},
                            "Transparency": transparency, "ReflectanceMethod": "NOTDEFINED"})
            self.styles[name] = s
        return self.styles[name]

    def material(self, products, name: str):
        if name not in self.materials:
            self.materials[name] = ifcopenshell.api.material.add_material(self.f, name=name)
            self.material_of[name] = []
        self.material_of[name] += list(products)

    def relate(self, ifc_class: str, **attributes):
        """A relationship written directly, its lists in the order given (IfcOpenShell's
        API keeps some in sets, whose order varies from run to run)."""
        history = (ifcopenshell.api.owner.create_owner_history(self.f)
                   if self.schema == "IFC2X3" else None)
        return self.f.create_entity(ifc_class, GlobalId=ifcopenshell.guid.new(),
                                    OwnerHistory=history, **attributes)

    def placement(self, origin, x_axis=(1.0, 0.0, 0.0)):
        f = self.f
        s = self.scale
        axes = f.createIfcAxis2Placement3D(
            f.createIfcCartesianPoint(tuple(float(c) * s for c in origin)),
            f.createIfcDirection((0.0, 0.0, 1.0)), f.createIfcDirection(tuple(map(float, x_axis))))
        return f.createIfcLocalPlacement(None, axes)

    def box(self, x0, y0, z0, x1, y1, z1, style=None):
        """An extruded rectangle from (x0, y0, z0) to (x1, y1, z1), local coordinates."""
        f = self.f
        s = self.scale
        profile = f.createIfcRectangleProfileDef(
            "AREA", None, f.createIfcAxis2Placement2D(
                f.createIfcCartesianPoint((0.5 * (x0 + x1) * s, 0.5 * (y0 + y1) * s)), None),
            (x1 - x0) * s, (y1 - y0) * s)
        solid = f.createIfcExtrudedAreaSolid(
            profile, f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, z0 * s)),
                                                 None, None),
            f.createIfcDirection((0.0, 0.0, 1.0)), (z1 - z0) * s)
        if style is not None:
            ifcopenshell.api.style.assign_item_style(self.f, item=solid, style=style)
        return solid

    def shape(self, items, kind: str = "SweptSolid"):
        rep = self.f.createIfcShapeRepresentation(self.body, "Body", kind, list(items))
        return self.f.createIfcProductDefinitionShape(None, None, [rep])

    def product(self, ifc_class: str, name: str, placement, items=(), predefined=None):
        p = ifcopenshell.api.root.create_entity(self.f, ifc_class=ifc_class, name=name,
                                                predefined_type=predefined)
        p.ObjectPlacement = placement
        if items:
            p.Representation = self.shape(items)
        return p

    def finish(self, salt: str = "") -> bytes:
        """The file's bytes, GlobalIds and dates fixed.

        A product's GlobalId comes from its class and name (the same storey, space
        or wall in two files of one federated model is one object); any other's
        from its place in the file and `salt` (the part written)."""
        for name, products in self.material_of.items():
            self.relate("IfcRelAssociatesMaterial", RelatedObjects=products,
                        RelatingMaterial=self.materials[name])
        seen: dict[str, int] = {}
        for i, root in enumerate(sorted(self.f.by_type("IfcRoot"), key=lambda e: e.id())):
            if root.is_a("IfcProduct") and root.Name:
                key = f"{root.is_a()}:{root.Name}"
                seen[key] = seen.get(key, 0) + 1
                key += f":{seen[key]}"
            else:
                key = f"{salt}:{i}"
            digest = hashlib.md5(f"walkthrough-sample-{key}".encode()).hexdigest()
            root.GlobalId = ifcopenshell.guid.compress(uuid.UUID(digest).hex)
        for history in self.f.by_type("IfcOwnerHistory"):
            history.CreationDate = 946684800
            history.LastModifiedDate = None
        header = self.f.header
        header.file_name.time_stamp = "2000-01-01T00:00:00"
        return self.f.to_string().encode()


def _dms(deg: float):
    """Degrees as an IfcCompoundPlaneAngleMeasure: degrees, minutes, seconds, millionths."""
    sign = -1 if deg < 0 else 1
    micro = round(abs(deg) * 3600e6)
    d, rest = divmod(micro, 3600 * 10 ** 6)
    m, rest = divmod(rest, 60 * 10 ** 6)
    s, u = divmod(rest, 10 ** 6)
    return [sign * d, sign * m, sign * s, sign * u]


def build(schema: str = "IFC4", storeys: int = 1, cols: int = 1, rows: int = 1,
          part: str = "all", circuits: str = "room-pair", unit: str = "m",
          site_at=(0.0, 0.0, 0.0)) -> bytes:
    """One model's IFC bytes (see the module docstring for what it holds).

    circuits : "room-pair" (two circuits C1, C2 over the fixtures, alternately),
               "storey" (two a storey), "none" (the fixtures on no circuit)
    site_at  : where the site's placement puts its origin (m): the elements are
               placed absolutely, so only the site moves
    """
    w = Writer(schema, unit, site_at)
    f = w.f
    small = storeys == 1 and cols == 1 and rows == 1
    concrete = w.style("Concrete", (0.6, 0.6, 0.6))
    brick = w.style("Plaster", (0.85, 0.83, 0.8))
    timber = w.style("Timber", (0.55, 0.4, 0.25))
    glass = w.style("Glass", (0.6, 0.75, 0.8), transparency=0.8)
    alu = w.style("Aluminium", (0.7, 0.7, 0.72))
    lamp = w.style("Luminaire", (0.95, 0.95, 0.95))
    width, depth = cols * ROOM_X, rows * ROOM_Y
    fixtures_by_circuit: dict[str, list] = {}
    typed: list = []
    fixture_type = None
    if part in ("all", "elec"):
        fixture_type = _fixture_type(w)
    count = 0
    for k in range(storeys):
        z = k * STOREY
        storey = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuildingStorey",
                                                     name=f"Level {k}")
        storey.Elevation = z * w.scale
        storey.ObjectPlacement = w.placement((0.0, 0.0, z))
        ifcopenshell.api.aggregate.assign_object(f, relating_object=w.building, products=[storey])
        contained, walls, slabs = [], [], []
        height = STOREY - SLAB
        if part in ("all", "arch"):
            # The floor slab under this storey
            floor = w.product("IfcSlab", f"Floor {k}", w.placement((0.0, 0.0, z - SLAB)),
                              [w.box(-0.5 * WALL, -0.5 * WALL, 0.0, width + 0.5 * WALL,
                                     depth + 0.5 * WALL, SLAB, concrete)], "FLOOR")
            w.material([floor], "Concrete")
            slabs.append(floor)
            contained.append(floor)
            if k == storeys - 1:
                roof = w.product("IfcSlab", "Roof", w.placement((0.0, 0.0, z + height)),
                                 [w.box(-0.5 * WALL, -0.5 * WALL, 0.0, width + 0.5 * WALL,
                                        depth + 0.5 * WALL, SLAB, concrete)], "ROOF")
                w.material([roof], "Concrete")
                slabs.append(roof)
                contained.append(roof)
            # Walls along x (at each row line) and along y (at each column line)
            segments = []
            for j in range(rows + 1):
                for i in range(cols):
                    x0 = i * ROOM_X - (0.5 * WALL if i == 0 else 0.0)
                    x1 = (i + 1) * ROOM_X + (0.5 * WALL if i == cols - 1 else 0.0)
                    segments.append(((x0, j * ROOM_Y), (1.0, 0.0), x1 - x0, j in (0, rows),
                                     i * ROOM_X - x0))
            for i in range(cols + 1):
                for j in range(rows):
                    y0 = j * ROOM_Y + 0.5 * WALL
                    segments.append(((i * ROOM_X, y0), (0.0, 1.0), ROOM_Y - WALL, i in (0, cols),
                                     -0.5 * WALL))
            for n, (origin, axis, length, exterior, start) in enumerate(segments):
                wall = w.product("IfcWall" if schema != "IFC2X3" else "IfcWallStandardCase",
                                 f"Wall {k}.{n}", w.placement((origin[0], origin[1], z),
                                                              (axis[0], axis[1], 0.0)),
                                 [w.box(0.0, -0.5 * WALL, 0.0, length, 0.5 * WALL, height,
                                        brick)])
                w.material([wall], "Brick")
                walls.append(wall)
                contained.append(wall)
                span = ROOM_X if axis[0] else ROOM_Y
                # Where its door and window go along it (from the wall line's start)
                door = small or not exterior or (k == 0 and n == 0)
                window = small or exterior
                if door:
                    u = start + (0.25 if window else 0.5) * span - 0.5 * DOOR_W
                    contained.append(_door(w, wall, origin, axis, z, u, k, n, timber,
                                           (width, depth)))
                if window:
                    u = start + (0.7 if door else 0.5) * span - 0.5 * WIN_W
                    contained.append(_window(w, wall, origin, axis, z, u, k, n, alu, glass))
        if contained:
            w.relate("IfcRelContainedInSpatialStructure", RelatedElements=contained,
                     RelatingStructure=storey)
        # One space a room, and its fixtures
        for i in range(cols):
            for j in range(rows):
                number = f"{k + 1}{i * rows + j + 1:02d}" if not small else "101"
                x0, y0 = i * ROOM_X + 0.5 * WALL, j * ROOM_Y + 0.5 * WALL
                x1, y1 = (i + 1) * ROOM_X - 0.5 * WALL, (j + 1) * ROOM_Y - 0.5 * WALL
                space = w.product("IfcSpace", number, w.placement((0.0, 0.0, z)),
                                  [w.box(x0, y0, 0.0, x1, y1, height)])
                space.LongName = "Office"
                ifcopenshell.api.aggregate.assign_object(f, relating_object=storey,
                                                         products=[space])
                for element in walls + slabs:
                    if _bounds(element, w, (x0, y0, x1, y1), z, height):
                        _space_boundary(w, space, element)
                if fixture_type is None:
                    continue
                here = []
                spots = ([(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] if small
                         else [(0.25, 0.5), (0.75, 0.5)])
                for a, (sx, sy) in enumerate(spots):
                    fx, fy = x0 + (x1 - x0) * sx, y0 + (y1 - y0) * sy
                    top = height - FIXTURE_GAP
                    light = w.product(
                        "IfcLightFixture" if schema != "IFC2X3" else "IfcFlowTerminal",
                        f"Light {number}.{a + 1}", w.placement((fx, fy, z + top)))
                    # Its body; its light source is its type's (the type's representation map)
                    light.Representation = w.shape([w.box(
                        -0.5 * FIXTURE[0], -0.5 * FIXTURE[1], -FIXTURE[2],
                        0.5 * FIXTURE[0], 0.5 * FIXTURE[1], 0.0, lamp)])
                    typed.append(light)
                    here.append(light)
                    count += 1
                    if circuits == "room-pair":
                        name = f"C{(count - 1) % 2 + 1}"
                    elif circuits == "storey":
                        name = f"L{k}-{'AB'[a % 2]}"
                    else:
                        continue
                    fixtures_by_circuit.setdefault(name, []).append(light)
                w.relate("IfcRelContainedInSpatialStructure", RelatedElements=here,
                         RelatingStructure=space)
    if typed:
        w.relate("IfcRelDefinesByType", RelatedObjects=typed, RelatingType=fixture_type)
    circuit_class = "IfcDistributionCircuit" if schema != "IFC2X3" else "IfcElectricalCircuit"
    for name, lights in sorted(fixtures_by_circuit.items()):
        system = ifcopenshell.api.root.create_entity(f, ifc_class=circuit_class, name=name)
        w.relate("IfcRelAssignsToGroup", RelatedObjects=lights, RelatingGroup=system)
    return w.finish(part)


def _wall_point(origin, axis, z, u, v, h):
    """A point u along a wall line, v to its left, h above z."""
    return (origin[0] + axis[0] * u - axis[1] * v, origin[1] + axis[1] * u + axis[0] * v, z + h)


def _opening(w: Writer, wall, origin, axis, z, u, bottom, width, height, name):
    opening = w.product("IfcOpeningElement", name,
                        w.placement(_wall_point(origin, axis, z, u, 0.0, bottom),
                                    (axis[0], axis[1], 0.0)),
                        [w.box(0.0, -0.5 * WALL - 0.05, 0.0, width, 0.5 * WALL + 0.05, height)])
    ifcopenshell.api.feature.add_feature(w.f, feature=opening, element=wall)
    return opening


def _door(w: Writer, wall, origin, axis, z, u, k, n, timber, footprint):
    """A door in its opening, the leaf open at right angles into the building (to the
    wall's left where that is inside)."""
    opening = _opening(w, wall, origin, axis, z, u, 0.0, DOOR_W, DOOR_H, f"Door opening {k}.{n}")
    leaf = 0.04
    x, y, _ = _wall_point(origin, axis, z, u + 0.5 * DOOR_W, 1.0, 0.0)
    side = 1.0 if 0.0 < x < footprint[0] and 0.0 < y < footprint[1] else -1.0
    v0, v1 = sorted((side * 0.5 * WALL, side * (0.5 * WALL + DOOR_W - 0.02)))
    door = w.product("IfcDoor", f"Door {k}.{n}",
                     w.placement(_wall_point(origin, axis, z, u, 0.0, 0.0),
                                 (axis[0], axis[1], 0.0)),
                     [w.box(0.0, v0, 0.0, leaf, v1, DOOR_H - 0.01, timber)])
    door.OverallHeight, door.OverallWidth = DOOR_H * w.scale, DOOR_W * w.scale
    w.material([door], "Timber")
    ifcopenshell.api.feature.add_filling(w.f, opening=opening, element=door)
    return door


def _window(w: Writer, wall, origin, axis, z, u, k, n, alu, glass):
    """A window in its opening: a frame round a glass pane, in the middle of the wall."""
    opening = _opening(w, wall, origin, axis, z, u, SILL, WIN_W, WIN_H, f"Window opening {k}.{n}")
    d = 0.04   # half the frame's depth
    items = [w.box(0.0, -d, 0.0, WIN_W, d, FRAME, alu),
             w.box(0.0, -d, WIN_H - FRAME, WIN_W, d, WIN_H, alu),
             w.box(0.0, -d, FRAME, FRAME, d, WIN_H - FRAME, alu),
             w.box(WIN_W - FRAME, -d, FRAME, WIN_W, d, WIN_H - FRAME, alu),
             w.box(FRAME, -0.006, FRAME, WIN_W - FRAME, 0.006, WIN_H - FRAME, glass)]
    window = w.product("IfcWindow", f"Window {k}.{n}",
                       w.placement(_wall_point(origin, axis, z, u, 0.0, SILL),
                                   (axis[0], axis[1], 0.0)), items)
    window.OverallHeight, window.OverallWidth = WIN_H * w.scale, WIN_W * w.scale
    w.material([window], "Aluminium")
    ifcopenshell.api.feature.add_filling(w.f, opening=opening, element=window)
    return window


def _fixture_type(w: Writer):
    """The fixture type, its photometry an IfcLightSourceGoniometric in a representation map."""
    f = w.f
    ltype = ifcopenshell.api.root.create_entity(f, ifc_class="IfcLightFixtureType",
                                                name="Panel-600", predefined_type="DIRECTIONSOURCE")
    colour = f.createIfcColourRgb(None, 1.0, 0.95, 0.9)
    # A cosine distribution, one C plane (all round): gamma every 10 degrees, in the
    # file's angle unit (radians), intensities in cd/lm
    gammas = [math.radians(10.0 * k) for k in range(10)]
    values = [round(max(math.cos(g), 0.0) / math.pi, 9) for g in gammas]
    data = f.createIfcLightDistributionData(0.0, gammas, values)
    distribution = f.createIfcLightIntensityDistribution("TYPE_C", [data])
    position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0)),
                                           f.createIfcDirection((0.0, 0.0, -1.0)),
                                           f.createIfcDirection((1.0, 0.0, 0.0)))
    source = f.createIfcLightSourceGoniometric(
        "Panel-600 LED", colour, None, None, position, colour, KELVIN, LUMENS,
        "LIGHTEMITTINGDIODE", distribution)
    rep = f.createIfcShapeRepresentation(w.model, "Light", "LightSource", [source])
    origin = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0)), None, None)
    ltype.RepresentationMaps = [f.createIfcRepresentationMap(origin, rep)]
    return ltype


def _bounds(element, w: Writer, room, z, height) -> bool:
    """Whether a wall or slab of this storey bounds the room (by its placement and box)."""
    x0, y0, x1, y1 = room
    p = element.ObjectPlacement.RelativePlacement
    ox, oy, oz = (c / w.scale for c in p.Location.Coordinates)
    if element.is_a("IfcSlab"):
        return abs(oz - (z - SLAB)) < 1e-6 or abs(oz - (z + height)) < 1e-6
    ax = p.RefDirection.DirectionRatios if p.RefDirection else (1.0, 0.0, 0.0)
    solid = element.Representation.Representations[0].Items[0]
    length = solid.SweptArea.XDim / w.scale
    if ax[0] > 0.5:    # along x at y = oy
        return (abs(oy - (y0 - 0.5 * WALL)) < 1e-6 or abs(oy - (y1 + 0.5 * WALL)) < 1e-6) and \
            ox < x1 and ox + length > x0
    return (abs(ox - (x0 - 0.5 * WALL)) < 1e-6 or abs(ox - (x1 + 0.5 * WALL)) < 1e-6) and \
        oy < y1 and oy + length > y0


def _space_boundary(w: Writer, space, element) -> None:
    f = w.f
    history = space.OwnerHistory
    f.createIfcRelSpaceBoundary(ifcopenshell.guid.new(), history, None, None, space, element,
                                None, "PHYSICAL", "INTERNAL")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir", nargs="?", default=os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--name", help="write one model OUTDIR/NAME.ifc (the second form)")
    ap.add_argument("--schema", default="IFC4", choices=("IFC2X3", "IFC4", "IFC4X3"))
    ap.add_argument("--storeys", type=int, default=1)
    ap.add_argument("--rooms", default="1x1", help="COLSxROWS rooms a storey")
    ap.add_argument("--circuits", default="room-pair", choices=("room-pair", "storey", "none"))
    ap.add_argument("--part", default="all", choices=("all", "arch", "elec"))
    ap.add_argument("--unit", default="m", choices=("m", "mm"))
    args = ap.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    if args.name:
        cols, rows = (int(x) for x in args.rooms.lower().split("x"))
        jobs = [(args.name, dict(schema=args.schema, storeys=args.storeys, cols=cols,
                                 rows=rows, part=args.part, circuits=args.circuits,
                                 unit=args.unit))]
    else:
        jobs = [("ifc2x3", dict(schema="IFC2X3")), ("ifc4", dict(schema="IFC4"))]
    for name, kw in jobs:
        data = build(**kw)
        path = os.path.join(args.outdir, name + ".ifc")
        with open(path, "wb") as out:
            out.write(data)
        f = ifcopenshell.file.from_string(data.decode())
        print(f"{path}: {kw.get('schema')}, {len(f.by_type('IfcWall'))} walls, "
              f"{len(f.by_type('IfcDoor'))} doors, {len(f.by_type('IfcWindow'))} windows, "
              f"{len(f.by_type('IfcSlab'))} slabs, {len(f.by_type('IfcSpace'))} spaces, "
              f"{len(f.by_type('IfcFlowTerminal'))} fixtures", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
