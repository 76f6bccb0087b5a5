"""A building information model read for the chain: ifc2dxf's work.

One or several IFC files of one building (architectural, electrical,
structural: a federated model) are read with IfcOpenShell, checked to
share their length unit and their placement, and turned into a `Model`:

- elements: every IfcElement with a body (walls, slabs, roofs, doors,
  windows, plates, columns, stairs, furniture, equipment), its geometry
  evaluated by the geometry kernel in world coordinates and the file's
  length unit, with the openings (IfcOpeningElement, IfcRelVoidsElement)
  already subtracted; the kernel's triangles of one element, one layer and
  one plane are joined again (shapely's union in the plane) into polygons,
  and a polygon with holes is cut into simple pieces along its holes'
  sides, since a DXF face has none;
- layers: NCS/AIA name, class and material, e.g. A-WALL-IfcWall-Brick
  (`ncs_role`, `face_layer`); faces styled transparent (transparency 0.5 and
  over) or named glass go on A-GLAZ, so dxf2sc's defaults make them glass;
- fixtures: IfcLightFixture instances (IFC2X3: IfcFlowTerminal typed by
  IfcLightFixtureType), with their type's name, photometry
  (IfcLightSourceGoniometric, IfcLightSourceSpot, ...) and circuit
  (IfcDistributionCircuit, IfcElectricalCircuit or another system they
  are assigned to, else the IfcSpace they are in);
- rooms: IfcSpace names, outlines and the elements that bound them;
- the site: IfcSite's latitude and longitude, the context's true north.
"""
from __future__ import annotations

import io
import math
import re
import time
import zipfile
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon, box as shapely_box
from shapely.geometry.polygon import orient

from formats import jsonl
from walklib import cli

# Length units IFC files use -> (unit name of formats/jsonl.UNITS_M, $INSUNITS code)
UNITS = {1.0: ("m", 6), 0.001: ("mm", 4), 0.01: ("cm", 5), 0.1: ("dm", 14),
         0.3048: ("ft", 2), 0.0254: ("in", 1)}
# Faces this transparent, or styled or made of a material with such a name, are glazing
GLAZING_TRANSPARENCY = 0.5
GLAZING_NAME = re.compile(r"glas|glaz|vitr|pane", re.IGNORECASE)
# Triangles are one plane within these (the plane's offset in metres)
PLANE_ANGLE = 1e-5
PLANE_OFFSET_M = 1e-5
# A face of an element belongs to a room when it lies this close to the room's box (m)
ROOM_TOUCH_M = 0.05
# Elements that are not building elements: no faces of their own
NOT_ELEMENTS = ("IfcFeatureElement", "IfcVirtualElement", "IfcSpatialElement",
                "IfcSpatialStructureElement", "IfcAnnotation", "IfcGrid")
SYSTEMS_NOT_CIRCUITS = ("IfcZone", "IfcStructuralAnalysisModel", "IfcBuildingSystem")


@dataclass
class Element:
    """One element's faces: layer -> list of (n, 3) polygons, world coordinates."""

    gid: str
    ifc_class: str
    name: str
    key: tuple                      # (file index, step id): the order written
    faces: dict[str, list[np.ndarray]] = field(default_factory=dict)
    triangles: int = 0


@dataclass
class Fixture:
    """One light fixture: where it is, what type, which circuit; its faces about `origin`."""

    gid: str
    name: str
    type_name: str
    circuit: str
    circuit_from: str               # "circuit", "system", "space", "storey", "none"
    space: str
    origin: np.ndarray
    key: tuple
    faces: dict[str, list[np.ndarray]] = field(default_factory=dict)
    triangles: int = 0


@dataclass
class FixtureType:
    """A fixture type's photometry as the model carries it."""

    name: str
    lumens: float | None = None
    color: list[float] | None = None
    distribution: dict = field(default_factory=lambda: {"kind": "diffuse"})
    source: str = ""
    table: dict | None = None       # IES type, vertical and horizontal angles (deg), cd


@dataclass
class Room:
    """One IfcSpace: its label, outline in plan (x, y), floor and top, and members."""

    gid: str
    label: str
    outline: np.ndarray             # (n, 2), counter-clockwise
    floor_z: float
    top_z: float
    members: set[str] = field(default_factory=set)   # element and fixture GlobalIds


@dataclass
class Model:
    units: str
    insunits: int
    schemas: list[str]
    elements: list[Element]
    fixtures: list[Fixture]
    types: dict[str, FixtureType]
    rooms: list[Room]
    site: tuple[float, float] | None
    north: float                    # degrees from +Y to true north, counter-clockwise
    failures: list[tuple[str, str, str]]
    by_class: Counter
    seconds: float = 0.0

    @property
    def polygons(self) -> int:
        return (sum(len(v) for e in self.elements for v in e.faces.values()) +
                sum(len(v) for f in self.fixtures for v in f.faces.values()))


# ------------------------------------------------------------------ reading

def _ifcopenshell():
    import ifcopenshell
    import ifcopenshell.geom  # noqa: F401  (the geometry kernel, loaded once)
    return ifcopenshell


def open_ifc(inp: cli.Input):
    """An IFC file from its bytes (STEP physical file, or an .ifczip holding one).

    Not IFC (an empty file, a DXF, ifcXML, a ZIP without an .ifc), a schema
    IfcOpenShell does not know, or a file it cannot parse: StageError
    (EXIT_DATA) naming the file.
    """
    ifcopenshell = _ifcopenshell()
    data = inp.data
    if data[:2] == b"PK":
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as z:
                names = sorted(n for n in z.namelist() if n.lower().endswith(".ifc"))
                if not names:
                    raise cli.StageError(f"{inp.name}: a ZIP archive with no .ifc file in it")
                data = z.read(names[0])
        except zipfile.BadZipFile as exc:
            raise cli.StageError(f"{inp.name}: not an IFC file (a broken ZIP archive: {exc})")
    head = data[:4096].lstrip(b"\xef\xbb\xbf \t\r\n")
    if head[:5] == b"<?xml" or head[:1] == b"<":
        raise cli.StageError(f"{inp.name}: an XML file (ifcXML is not read): save the model "
                             "as IFC (STEP, .ifc)")
    if not head.startswith(b"ISO-10303-21"):
        raise cli.StageError(f"{inp.name}: not an IFC file (an IFC file starts with "
                             "'ISO-10303-21;')")
    if not data.rstrip().endswith(b"END-ISO-10303-21;"):
        raise cli.StageError(f"{inp.name}: truncated: an IFC file ends with "
                             "'END-ISO-10303-21;'")
    text = data.decode("utf-8", errors="replace")
    found = re.search(r"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", text[:65536], re.IGNORECASE)
    if not found:
        raise cli.StageError(f"{inp.name}: no FILE_SCHEMA in its header: not an IFC file")
    schema = found.group(1).upper()
    known = [s for s in ifcopenshell.ifcopenshell_wrapper.schema_names() if s.startswith("IFC")]
    base = re.sub(r"_?(ADD\d|TC\d|RC\d)+$", "", schema)
    if not any(k == schema or re.sub(r"_?(ADD\d|TC\d|RC\d)+$", "", k) == base for k in known):
        raise cli.StageError(f"{inp.name}: schema {schema!r} is not one this program reads "
                             f"({', '.join(known)})")
    try:
        f = ifcopenshell.file.from_string(text)
    except Exception as exc:   # IfcOpenShell raises several kinds for a broken file
        line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise cli.StageError(f"{inp.name}: not a readable IFC file ({line})") from None
    return f


def length_unit(f, name: str) -> tuple[str, int, float]:
    """(unit name, $INSUNITS code, metres per unit) of a file's unit assignment."""
    import ifcopenshell.util.unit
    try:
        scale = float(ifcopenshell.util.unit.calculate_unit_scale(f))
    except Exception:
        scale = 1.0
    for known, (unit, code) in UNITS.items():
        if abs(scale - known) <= 1e-9 * known:
            return unit, code, known
    raise cli.StageError(f"{name}: length unit of {scale:g} m is none of m, dm, cm, mm, ft, in")


def placement(f) -> dict:
    """What places a file's model in the world: its site's placement (4 x 4, file units),
    the context's true north, the site's latitude and longitude."""
    import ifcopenshell.util.placement
    sites = f.by_type("IfcSite")
    matrix = np.eye(4)
    lat = lon = None
    if sites:
        site = sites[0]
        if site.ObjectPlacement is not None:
            matrix = np.asarray(ifcopenshell.util.placement.get_local_placement(
                site.ObjectPlacement), dtype=np.float64)
        lat, lon = _angle(site.RefLatitude), _angle(site.RefLongitude)
    north = 0.0
    for ctx in f.by_type("IfcGeometricRepresentationContext"):
        if ctx.is_a("IfcGeometricRepresentationSubContext") or ctx.ContextType != "Model":
            continue
        if ctx.TrueNorth is not None:
            x, y = ctx.TrueNorth.DirectionRatios[:2]
            north = math.degrees(math.atan2(-x, y))
        break
    return {"matrix": matrix, "north": north, "site": (lat, lon) if lat is not None
            and lon is not None else None}


def _angle(compound) -> float | None:
    """An IfcCompoundPlaneAngleMeasure (degrees, minutes, seconds, millionths) in degrees."""
    if not compound:
        return None
    parts = list(compound) + [0, 0, 0]
    return parts[0] + parts[1] / 60.0 + parts[2] / 3600.0 + parts[3] / 3.6e9


def check_together(files: list, names: list[str]) -> tuple[str, int, float, dict]:
    """The units and placement that all files share; StageError naming two that differ."""
    units = [length_unit(f, n) for f, n in zip(files, names)]
    places = [placement(f) for f in files]
    for i in range(1, len(files)):
        a, b = names[0], names[i]
        if units[i][0] != units[0][0]:
            raise cli.StageError(f"{a} and {b} have different length units ({units[0][0]} and "
                                 f"{units[i][0]}): federated files must share one unit")
        pa, pb = places[0], places[i]
        size = 1.0 / units[0][2]      # a metre in file units: tolerances scale with it
        if np.abs(pa["matrix"] - pb["matrix"])[:3, 3].max() > 1e-6 * size or \
                np.abs(pa["matrix"] - pb["matrix"])[:3, :3].max() > 1e-6:
            oa, ob = pa["matrix"][:3, 3], pb["matrix"][:3, 3]
            raise cli.StageError(
                f"{a} and {b} place their sites differently (origins "
                f"({', '.join(f'{c:g}' for c in oa)}) and ({', '.join(f'{c:g}' for c in ob)}) "
                f"{units[0][0]}, or turned): federated files must share one placement")
        if abs(pa["north"] - pb["north"]) > 1e-6:
            raise cli.StageError(f"{a} and {b} have different true north ({pa['north']:g} and "
                                 f"{pb['north']:g} degrees): federated files must share one "
                                 "placement")
        if pa["site"] and pb["site"] and max(abs(x - y) for x, y in
                                             zip(pa["site"], pb["site"])) > 1e-6:
            raise cli.StageError(f"{a} and {b} are at different sites ({pa['site'][0]:.6f}, "
                                 f"{pa['site'][1]:.6f} and {pb['site'][0]:.6f}, "
                                 f"{pb['site'][1]:.6f}): federated files must share one "
                                 "placement")
    site = next((p["site"] for p in places if p["site"]), None)
    return units[0][0], units[0][1], units[0][2], {"north": places[0]["north"], "site": site}


# ------------------------------------------------------------------ layers

def _is_a(element, *classes) -> bool:
    return any(element.is_a(c) for c in classes)


def is_light_fixture(element) -> bool:
    if element.is_a("IfcLightFixture"):
        return True
    if element.is_a("IfcFlowTerminal"):
        t = _type_of(element)
        return t is not None and t.is_a("IfcLightFixtureType")
    return False


def _type_of(element):
    for rel in getattr(element, "IsTypedBy", None) or ():
        return rel.RelatingType
    for rel in getattr(element, "IsDefinedBy", None) or ():   # IFC2X3
        if rel.is_a("IfcRelDefinesByType"):
            return rel.RelatingType
    return None


def _predefined(element) -> str:
    value = getattr(element, "PredefinedType", None)
    if value in (None, "NOTDEFINED", "USERDEFINED"):
        t = _type_of(element)
        value = getattr(t, "PredefinedType", None) if t is not None else value
    return str(value or "")


def ncs_role(element) -> str:
    """The NCS/AIA layer prefix of an element's faces (slabs and roofs by face, see
    `face_layer`)."""
    if is_light_fixture(element):
        return "E-LITE"
    if _is_a(element, "IfcWall", "IfcCurtainWall", "IfcWindow", "IfcPlate", "IfcChimney"):
        return "A-WALL"
    if element.is_a("IfcSlab"):
        return "ROOF" if _predefined(element) == "ROOF" else "FLOOR"
    if element.is_a("IfcRoof"):
        return "ROOF"
    if element.is_a("IfcCovering"):
        return {"CEILING": "A-CLNG", "FLOORING": "A-FLOR", "ROOFING": "ROOF"}.get(
            _predefined(element), "A-WALL")
    if element.is_a("IfcDoor"):
        return "A-DOOR"
    if _is_a(element, "IfcColumn", "IfcBeam", "IfcMember", "IfcFooting", "IfcPile"):
        return "A-COLS"
    if _is_a(element, "IfcStair", "IfcStairFlight", "IfcRamp", "IfcRampFlight", "IfcRailing"):
        return "A-STRS"
    if _is_a(element, "IfcFurnishingElement"):
        return "A-FURN"
    if _is_a(element, "IfcDistributionElement"):
        return "M-EQPM"
    return "A-GENM"


def face_layer(role: str, nz: float, glazing: bool) -> str:
    """The NCS prefix of one face: glazing on A-GLAZ; a slab's or roof's faces by their
    side (facing down: the ceiling below it; up: its floor or roof; edges with the top)."""
    if glazing:
        return "A-GLAZ"
    if role in ("FLOOR", "ROOF"):
        if nz < -0.5:
            return "A-CLNG"
        return "A-FLOR" if role == "FLOOR" else "A-ROOF"
    return role


_NOT_NAME = re.compile(r"[^A-Za-z0-9_\-]+")


def layer_part(text: str) -> str:
    """A piece of a layer name: the characters DXF allows everywhere, at most 60."""
    return _NOT_NAME.sub("_", text.strip()).strip("_")[:60]


def material_name(element) -> str:
    """The name of an element's (main) material, or "" where it has none."""
    import ifcopenshell.util.element
    try:
        m = ifcopenshell.util.element.get_material(element, should_skip_usage=True)
    except Exception:
        return ""
    if m is None:
        return ""
    if m.is_a("IfcMaterial"):
        return m.Name or ""
    if m.is_a("IfcMaterialLayerSet"):
        layers = [x for x in m.MaterialLayers if x.Material is not None]
        return max(layers, key=lambda x: x.LayerThickness or 0).Material.Name if layers else ""
    for attr in ("Materials", "MaterialConstituents", "MaterialProfiles"):
        items = getattr(m, attr, None)
        if items:
            first = items[0]
            mat = first if first.is_a("IfcMaterial") else getattr(first, "Material", None)
            return (mat.Name or "") if mat is not None else ""
    return getattr(m, "Name", "") or ""


class StyleNames:
    """The names and transparency of the kernel's materials (surface styles)."""

    def __init__(self, f):
        self.f = f
        self.cache: dict[str, str] = {}

    def name(self, material) -> str:
        raw = material.name
        if raw not in self.cache:
            self.cache[raw] = self._resolve(raw)
        return self.cache[raw]

    def _resolve(self, raw: str) -> str:
        found = re.match(r"^(Ifc\w+)-(\d+)$", raw)
        if not found:
            return raw
        try:
            entity = self.f.by_id(int(found.group(2)))
        except RuntimeError:
            return ""
        if entity.is_a("IfcSurfaceStyle") or entity.is_a("IfcMaterial"):
            return entity.Name or ""
        for user in self.f.get_inverse(entity):
            if user.is_a("IfcSurfaceStyle"):
                return user.Name or ""
        return ""


# ------------------------------------------------------------------ faces

def merge_coplanar(triangles: np.ndarray, unit_m: float) -> list[np.ndarray]:
    """Triangles (m, 3, 3) of one element and layer joined into planar simple polygons.

    The triangles of one plane (normal within PLANE_ANGLE, offset within
    PLANE_OFFSET_M) are united in the plane; each region's outline is one
    polygon, wound counter-clockwise about the triangles' normal, and a
    region with holes (a wall's face round its door and window) is cut
    along its holes' sides into pieces that have none.
    """
    if len(triangles) == 0:
        return []
    e1 = triangles[:, 1] - triangles[:, 0]
    e2 = triangles[:, 2] - triangles[:, 0]
    cross = np.cross(e1, e2)
    norm = np.linalg.norm(cross, axis=1)
    tol = PLANE_OFFSET_M / unit_m
    keep = norm > (tol * tol)
    triangles, cross, norm = triangles[keep], cross[keep], norm[keep]
    if len(triangles) == 0:
        return []
    n = cross / norm[:, None]
    d = np.einsum("ij,ij->i", n, triangles[:, 0])
    keys = np.concatenate([np.round(n / PLANE_ANGLE), np.round(d / tol)[:, None]], axis=1)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.ravel()
    out = []
    for g in range(group.max() + 1):
        members = np.flatnonzero(group == g)
        normal = n[members].sum(axis=0)
        normal /= np.linalg.norm(normal)
        offset = float(np.mean(d[members]))
        if abs(normal[2]) < 0.9:
            u = np.cross([0.0, 0.0, 1.0], normal)
        else:
            u = np.cross(normal, [0.0, 1.0, 0.0])
            u = -u if u[0] < 0 else u
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        pts = triangles[members]
        flat = np.stack([pts @ u, pts @ v], axis=-1)            # (k, 3, 2)
        grid = tol
        shapes = shapely.set_precision(shapely.polygons(flat), grid)
        region = shapely.union_all(shapes)
        for piece in _simple_pieces(region, tol):
            ring = np.asarray(piece.exterior.coords)[:-1]
            out.append(ring[:, :1] * u + ring[:, 1:2] * v + offset * normal)
    return out


def _polygons_of(geom) -> list[Polygon]:
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    if hasattr(geom, "geoms"):
        return [p for g in geom.geoms for p in _polygons_of(g)]
    return []


def _simple_pieces(region, tol: float) -> list[Polygon]:
    """The region's polygons, each cut along its holes' sides where it has holes,
    collinear vertices dropped, counter-clockwise; slivers under tol wide dropped."""
    out = []
    for poly in _polygons_of(region):
        poly = poly.simplify(tol * 0.5)
        if poly.is_empty or poly.area <= tol * poly.length:
            continue
        holes = [h for h in poly.interiors if Polygon(h).area > tol * Polygon(h).length]
        if not holes:
            out.append(orient(Polygon(poly.exterior), 1.0))
            continue
        x0, y0, x1, y1 = poly.bounds
        cuts = sorted({x for h in holes for x in (min(h.xy[0]), max(h.xy[0]))} | {x0, x1})
        solid = Polygon(poly.exterior, holes)
        for a, b in zip(cuts, cuts[1:]):
            if b - a <= tol:
                continue
            strip = solid.intersection(shapely_box(a, y0 - 1.0, b, y1 + 1.0))
            for part in _polygons_of(strip):
                part = part.simplify(tol * 0.5)
                if not part.is_empty and part.area > tol * part.length:
                    out.append(orient(Polygon(part.exterior), 1.0))
    return out


# ------------------------------------------------------------------ the model

def _elements(f) -> list:
    """The file's elements that have a body of their own, in file order."""
    out = []
    for e in f.by_type("IfcElement"):
        if e.Representation is None or any(e.is_a(c) for c in NOT_ELEMENTS):
            continue
        out.append(e)
    return sorted(out, key=lambda e: e.id())


def _settings():
    import ifcopenshell.geom
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    s.set("convert-back-units", True)
    s.set("apply-default-materials", False)
    s.set("weld-vertices", True)
    return s


def _shapes(f, elements: list, jobs: int) -> tuple[dict[int, object], dict[int, str]]:
    """Step id -> the kernel's triangulated shape, and step id -> why one failed."""
    import ifcopenshell.geom
    settings = _settings()
    shapes: dict[int, object] = {}
    if elements:
        it = ifcopenshell.geom.iterator(settings, f, max(1, jobs), include=elements)
        if it.initialize():
            while True:
                shape = it.get()
                shapes[shape.id] = shape.geometry
                if not it.next():
                    break
    failed = {}
    for e in elements:
        if e.id() in shapes:
            continue
        try:       # once more alone, for the kernel's reason
            shapes[e.id()] = ifcopenshell.geom.create_shape(settings, e).geometry
        except Exception as exc:
            text = str(exc).strip().splitlines()
            text = re.sub(r"[\s.]*Product:.*", "", text[0]) if text else ""
            failed[e.id()] = text[:160] or type(exc).__name__
    return shapes, failed


def _triangles(geometry) -> tuple[np.ndarray, np.ndarray]:
    verts = np.asarray(geometry.verts, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
    ids = np.asarray(geometry.material_ids, dtype=np.int64)
    if len(ids) != len(faces):
        ids = np.full(len(faces), -1, dtype=np.int64)
    return verts[faces], ids


def _element_faces(element, geometry, styles: StyleNames, unit_m: float,
                   lens: bool = False) -> tuple[dict[str, list[np.ndarray]], int]:
    """Layer -> polygons of one element's shape."""
    tris, ids = _triangles(geometry)
    role = ncs_role(element)
    cls = layer_part(element.is_a())
    own = layer_part(material_name(element))
    mats = list(geometry.materials)
    names = [styles.name(m) for m in mats]
    transparent = [(m.transparency == m.transparency and m.transparency >= GLAZING_TRANSPARENCY)
                   for m in mats]
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    nz = np.cross(e1, e2)
    nz = nz[:, 2] / np.maximum(np.linalg.norm(nz, axis=1), 1e-300)
    unstyled_glass = element.is_a("IfcWindow") and not mats
    by_layer: dict[str, list[int]] = {}
    for i in range(len(tris)):
        m = int(ids[i])
        name = names[m] if 0 <= m < len(names) else ""
        glazing = (0 <= m < len(mats) and (transparent[m] or bool(GLAZING_NAME.search(name)))) \
            or (not name and bool(GLAZING_NAME.search(own))) or unstyled_glass
        if role == "E-LITE":
            prefix = "E-LITE-EMIT" if lens and nz[i] < -0.9 else "E-LITE"
        else:
            prefix = face_layer(role, float(nz[i]), glazing)
        material = layer_part(name) if (glazing or not own) and name else own
        layer = "-".join(x for x in (prefix, cls if prefix != "E-LITE-EMIT" else "",
                                     material) if x)
        by_layer.setdefault(layer, []).append(i)
    out = {}
    for layer in sorted(by_layer):
        polys = merge_coplanar(tris[by_layer[layer]], unit_m)
        if polys:
            out[layer] = polys
    return out, len(tris)


def _name(entity) -> str:
    return (getattr(entity, "Name", None) or "").strip()


def _fixture_circuit(element, space_of: dict[int, object]) -> tuple[str, str]:
    """(circuit name, where it came from) of one fixture."""
    systems = []
    for rel in getattr(element, "HasAssignments", None) or ():
        if rel.is_a("IfcRelAssignsToGroup") and rel.RelatingGroup is not None and \
                rel.RelatingGroup.is_a("IfcSystem") and \
                not any(rel.RelatingGroup.is_a(c) for c in SYSTEMS_NOT_CIRCUITS):
            systems.append(rel.RelatingGroup)
    circuits = [s for s in systems if s.is_a("IfcElectricalCircuit") or
                s.is_a("IfcDistributionCircuit")]
    for found, kind in ((circuits, "circuit"), (systems, "system")):
        if found:
            s = sorted(found, key=lambda s: s.id())[0]
            return _name(s) or s.GlobalId, kind
    space = space_of.get(element.id())
    if space is not None:
        return _space_label(space), "space"
    storey = _container(element)
    if storey is not None:
        return _name(storey) or storey.GlobalId, "storey"
    return "LIGHTS", "none"


def _container(element):
    for rel in getattr(element, "ContainedInStructure", None) or ():
        return rel.RelatingStructure
    return None


def _space_label(space) -> str:
    name, long_name = _name(space), (getattr(space, "LongName", None) or "").strip()
    if name and long_name and long_name != name:
        return f"{name} {long_name}"
    return name or long_name or space.GlobalId


def degrees_per_angle_unit(f) -> float:
    """Degrees per plane angle unit of a file (radians unless it assigns degrees)."""
    import ifcopenshell.util.unit
    try:
        unit = ifcopenshell.util.unit.get_project_unit(f, "PLANEANGLEUNIT")
    except Exception:
        unit = None
    if unit is not None and unit.is_a("IfcConversionBasedUnit") and \
            "DEG" in (unit.Name or "").upper():
        return 1.0
    return 180.0 / math.pi


def _intensity_table(source, flux: float, deg: float) -> dict | None:
    """An IfcLightIntensityDistribution as an LM-63 table (candela for `flux` lumens), or
    None where its planes are not a set that LM-63 stores."""
    dist = source.LightDistributionDataSource
    if dist is None or not dist.is_a("IfcLightIntensityDistribution"):
        return None
    kind = {"TYPE_A": "A", "TYPE_B": "B", "TYPE_C": "C"}.get(dist.LightDistributionCurve)
    planes = sorted(dist.DistributionData, key=lambda d: float(d.MainPlaneAngle))
    if kind is None or not planes:
        return None
    vertical = [float(a) * deg for a in planes[0].SecondaryPlaneAngle]
    if len(vertical) < 2 or any(b <= a for a, b in zip(vertical, vertical[1:])):
        return None
    rows = []
    for d in planes:
        if len(d.SecondaryPlaneAngle) != len(vertical) or \
                max(abs(float(a) * deg - v) for a, v in zip(d.SecondaryPlaneAngle, vertical)) > 1e-6 \
                or len(d.LuminousIntensity) != len(vertical):
            return None
        rows.append([max(float(x), 0.0) * flux for x in d.LuminousIntensity])
    horizontal = [float(d.MainPlaneAngle) * deg for d in planes]
    if kind == "C" and not (len(horizontal) == 1 or (horizontal[0], horizontal[-1]) in
                            ((0.0, 90.0), (0.0, 180.0), (0.0, 360.0), (90.0, 270.0))):
        return None
    if len(horizontal) == 1:
        horizontal = [0.0]
    return {"kind": kind, "vertical": vertical, "horizontal": horizontal, "candela": rows}


def _light_types(element, deg: float = 180.0 / math.pi) -> FixtureType:
    """A fixture's type name and the photometry of its light sources."""
    t = _type_of(element)
    name = _name(t) if t is not None else ""
    name = name or (getattr(element, "ObjectType", None) or "").strip() or element.is_a()
    ft = FixtureType(name)
    sources = []
    reps = []
    if element.Representation is not None:
        reps += list(element.Representation.Representations)
    if t is not None:
        reps += [m.MappedRepresentation for m in (t.RepresentationMaps or ())]
    seen = set()
    while reps:
        rep = reps.pop(0)
        if rep.id() in seen:
            continue
        seen.add(rep.id())
        for item in rep.Items:
            if item.is_a("IfcLightSource"):
                sources.append(item)
            elif item.is_a("IfcMappedItem"):
                reps.append(item.MappingSource.MappedRepresentation)
    sources.sort(key=lambda s: s.id())
    for s in sources:
        colour = s.LightColour
        if colour is not None:
            rgb = [float(colour.Red), float(colour.Green), float(colour.Blue)]
            top = max(rgb) or 1.0
            ft.color = [c / top for c in rgb]
        if s.is_a("IfcLightSourceGoniometric"):
            ft.lumens = float(s.LuminousFlux)
            ft.source = "IfcLightSourceGoniometric"
            ft.table = _intensity_table(s, ft.lumens, deg)
            break
        if s.is_a("IfcLightSourceSpot"):
            ft.distribution = {"kind": "spot",
                               "hotspot": min(2.0 * float(s.BeamWidthAngle) * deg, 180.0),
                               "falloff": min(2.0 * float(s.SpreadAngle) * deg, 180.0)}
            ft.source = "IfcLightSourceSpot"
    return ft


def _spaces(f, jobs: int, unit_m: float) -> tuple[list, dict[int, object]]:
    """(IfcSpace, outline (n, 2), floor z, top z) of each space with a body."""
    spaces = sorted((s for s in f.by_type("IfcSpace") if s.Representation is not None),
                    key=lambda s: s.id())
    shapes, _ = _shapes(f, spaces, jobs)
    out = []
    for s in spaces:
        g = shapes.get(s.id())
        if g is None:
            continue
        tris, _ = _triangles(g)
        if len(tris) == 0:
            continue
        plan = shapely.union_all(shapely.set_precision(
            shapely.polygons(tris[:, :, :2]), PLANE_OFFSET_M / unit_m))
        parts = _polygons_of(plan)
        if not parts:
            continue
        outline = orient(Polygon(max(parts, key=lambda p: p.area).exterior), 1.0)
        out.append((s, np.asarray(outline.exterior.coords)[:-1],
                    float(tris[:, :, 2].min()), float(tris[:, :, 2].max())))
    return out, shapes


def read_model(files: list, names: list[str], msgs: cli.Messages, jobs: int = 1) -> Model:
    """The federated model of these IFC files (opened by open_ifc)."""
    t0 = time.monotonic()
    units, insunits, unit_m, place = check_together(files, names)
    elements: list[Element] = []
    fixtures: list[Fixture] = []
    types: dict[str, FixtureType] = {}
    rooms: list[Room] = []
    failures: list[tuple[str, str, str]] = []
    by_class: Counter = Counter()
    touch = ROOM_TOUCH_M / unit_m
    seen: set[str] = set()
    duplicates = 0
    for index, (f, name) in enumerate(zip(files, names)):
        styles = StyleNames(f)
        deg = degrees_per_angle_unit(f)
        todo = _elements(f)
        spaces, _ = _spaces(f, jobs, unit_m)
        # Which space each element is in: by containment, else by where it is
        space_of: dict[int, object] = {}
        for s, *_ in spaces:
            for rel in getattr(s, "ContainsElements", None) or ():
                for e in rel.RelatedElements:
                    space_of[e.id()] = s
        shapes, failed = _shapes(f, todo, jobs)
        for e in todo:
            if e.GlobalId in seen:      # the same element in two federated files
                duplicates += 1
                continue
            seen.add(e.GlobalId)
            if e.id() in failed:
                failures.append((e.GlobalId, e.is_a(), failed[e.id()]))
                continue
            key = (index, e.id())
            if is_light_fixture(e):
                import ifcopenshell.util.placement
                origin = np.asarray(ifcopenshell.util.placement.get_local_placement(
                    e.ObjectPlacement), dtype=np.float64)[:3, 3] if e.ObjectPlacement \
                    else np.zeros(3)
                faces, count = _element_faces(e, shapes[e.id()], styles, unit_m, lens=True)
                if e.id() not in space_of:
                    for s, outline, z0, z1 in spaces:
                        if z0 - touch <= origin[2] <= z1 + touch and \
                                Polygon(outline).buffer(touch).contains(shapely.Point(origin[:2])):
                            space_of[e.id()] = s
                            break
                ft = _light_types(e, deg)
                if ft.name in types and types[ft.name].lumens is None:
                    types[ft.name] = ft
                types.setdefault(ft.name, ft)
                circuit, source = _fixture_circuit(e, space_of)
                space = space_of.get(e.id())
                fixtures.append(Fixture(e.GlobalId, _name(e), ft.name, circuit, source,
                                        _space_label(space) if space is not None else "",
                                        origin, key, {k: [p - origin for p in v]
                                                      for k, v in faces.items()}, count))
                by_class[e.is_a() if e.is_a() != "IfcFlowTerminal" else "IfcFlowTerminal (light)"] += 1
                continue
            faces, count = _element_faces(e, shapes[e.id()], styles, unit_m)
            if not faces:
                continue
            elements.append(Element(e.GlobalId, e.is_a(), _name(e), key, faces, count))
            by_class[e.is_a()] += 1
        # Rooms: their bounding elements (IfcRelSpaceBoundary), contents, and faces on them
        gid_faces = {el.gid: el for el in elements if el.key[0] == index}
        for s, outline, z0, z1 in spaces:
            room = Room(s.GlobalId, _space_label(s), outline, z0, z1)
            twin = next((r for r in rooms if r.gid == room.gid or _same_room(r, room, touch)),
                        None)
            if twin is not None:      # a federated file's copy of a room already read
                twin.members |= {fx.gid for fx in fixtures if fx.space == room.label}
                continue
            for rel in getattr(s, "BoundedBy", None) or ():
                host = rel.RelatedBuildingElement
                if host is not None:      # the element, and the doors and windows in it
                    room.members.add(host.GlobalId)
                    for void in getattr(host, "HasOpenings", None) or ():
                        for fill in getattr(void.RelatedOpeningElement, "HasFillings",
                                            None) or ():
                            room.members.add(fill.RelatedBuildingElement.GlobalId)
            room.members |= {fx.gid for fx in fixtures if fx.space == room.label}
            if not any(rel.RelatedBuildingElement is not None
                       for rel in getattr(s, "BoundedBy", None) or ()):
                region = Polygon(outline).buffer(touch)
                for el in gid_faces.values():
                    if any(_touches(p, region, z0 - touch, z1 + touch)
                           for polys in el.faces.values() for p in polys):
                        room.members.add(el.gid)
            rooms.append(room)
    if not elements and not fixtures:
        total = sum(len(_elements(f)) for f in files)
        why = (f"all {total} elements with a body failed to evaluate" if total
               else "no building elements with a body (walls, slabs, ...)")
        raise cli.StageError(f"{', '.join(names)}: {why}: nothing to draw", cli.EXIT_NO_3D)
    if duplicates:
        msgs.info(f"{duplicates} elements found again in a later file (by GlobalId): "
                  "drawn once")
    elements.sort(key=lambda e: e.key)
    fixtures.sort(key=lambda x: x.key)
    rooms.sort(key=lambda r: (r.floor_z, r.label, r.gid))
    return Model(units, insunits, [f.schema for f in files], elements, fixtures, types, rooms,
                 place["site"], place["north"], failures, by_class, time.monotonic() - t0)


def _same_room(a: Room, b: Room, tol: float) -> bool:
    """Whether two spaces (of two federated files) are one room: one label, one floor, one
    outline within tol."""
    if a.label != b.label or abs(a.floor_z - b.floor_z) > tol:
        return False
    pa, pb = Polygon(a.outline), Polygon(b.outline)
    return pa.symmetric_difference(pb).area <= tol * max(pa.length, pb.length)


def _touches(p: np.ndarray, region, z0: float, z1: float) -> bool:
    if p[:, 2].min() < z0 or p[:, 2].max() > z1:
        return False
    return bool(region.contains(shapely.Point(p[:, :2].mean(axis=0))))


def describe(model: Model) -> list[str]:
    """ifc2dxf's summary lines."""
    mpu = jsonl.UNITS_M.get(model.units, 1.0)
    lines = [f"{'+'.join(sorted(set(model.schemas)))}, units {model.units}; "
             f"{sum(model.by_class.values())} elements: " +
             ", ".join(f"{k} {v}" for k, v in sorted(model.by_class.items())),
             f"{model.polygons} polygons on "
             f"{len({k for e in model.elements + model.fixtures for k in e.faces})} layers, "
             f"from {sum(e.triangles for e in model.elements + model.fixtures)} triangles"]
    circuits = Counter(f.circuit for f in model.fixtures)
    sources = Counter(f.circuit_from for f in model.fixtures)
    if model.fixtures:
        named = [f"{k} {v}" for k, v in sorted(circuits.items())]
        if len(named) > 8:
            named = named[:8] + [f"... {len(named) - 8} more"]
        lines.append(f"{len(model.fixtures)} light fixtures of {len(model.types)} types on "
                     f"{len(circuits)} circuits ({', '.join(named)}); circuits from " +
                     ", ".join(f"{k} {v}" for k, v in sorted(sources.items())))
    for t in sorted(model.types.values(), key=lambda t: t.name):
        if t.lumens is not None:
            table = t.table
            lines.append(f"fixture type {t.name}: {t.lumens:g} lm ({t.source}" + (
                f", intensity table of type {table['kind']}, {len(table['horizontal'])} x "
                f"{len(table['vertical'])} angles" if table else ", no intensity table") + ")")
    if model.rooms:
        area = sum(Polygon(r.outline).area for r in model.rooms) * mpu * mpu
        lines.append(f"{len(model.rooms)} rooms (IfcSpace), {area:.1f} m^2")
    if model.site:
        lines.append(f"site {model.site[0]:.6f} N {model.site[1]:.6f} E, true north "
                     f"{model.north:g} degrees from +Y")
    lines.append(f"{len(model.failures)} elements whose geometry failed; "
                 f"{model.seconds:.2f} s")
    return lines


__all__ = ["Model", "Element", "Fixture", "FixtureType", "Room", "open_ifc", "read_model",
           "check_together", "merge_coplanar", "ncs_role", "face_layer", "describe", "UNITS"]
