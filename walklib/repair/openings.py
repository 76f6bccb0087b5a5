"""Openings cut from their host walls: the repair step of the `openings`
filter.

An opening is a polygon marked by layer, colour or surface name
(`is_opening`). Its wall is found one of two ways:

- on its wall: the polygons of its own plane (facing either way) that it
  overlaps; each gets the opening's outline as a hole, and the opening
  face is removed (or kept);
- set back: an opening that overlaps nothing in its plane, parallel to
  the nearest plane within the setback on either side whose polygons
  together cover its projection (windows set into their wall, as
  EnergyPlus exports draw them). The opening's outline is projected onto
  that plane and cut there, and reveal faces, one quadrilateral per edge
  from the hole's edge to the opening's, close the gap between the wall
  and the opening so that no light and no view passes round it; each
  faces as the wall it continues (the hole's edge and the reveal's run
  opposite ways), so that wall and reveals are one consistently oriented
  surface. A wall
  drawn as two faces with the opening between them has such a plane on
  both sides: both are cut, and reveals run from each to the opening. The
  opening face stays where it is (glass set back in its reveal). An
  opening coincident with one already set back (drawn once from each
  side) shares its hole and reveals.

Openings that find no wall either way are kept as they are and counted.

Exporters that mark openings by a colour of their own (ESP-r's 5 and 34,
which are common colours of other things too) are recognised by how the
faces lie rather than by name (`inset_surfaces`): a surface all of whose
faces are insets, each lying inside a wall face of another surface in the
wall's plane, is an opening surface. A wall colour that also draws whole
walls, a floor pattern, a ceiling tile are not insets: only vertical
faces count, and one face of the surface that is not an inset (or is
larger than its wall) disqualifies it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from formats import poly
from formats.surfaces import parse_surface_name
from walklib import repair
from walklib.geom.polygon import PlaneFrame, unit_normal

DEFAULT_LAYERS = ["A-DOOR*", "A-GLAZ*", "A-OPENING*", "A-WIND*"]
DEFAULT_ACI = [143, 45]
# Name heuristics: a layer or surface name containing one of these words ...
DEFAULT_NAMES = ["*door*", "*window*", "*glass*", "*glaz*", "*opening*"]
# ... is an opening unless it also names a part round one, or a place
# Glazing among the openings: kept as its own surface unless glass="hole"
GLAZING_LAYERS = ["A-GLAZ*", "A-WIND*"]
GLAZING_ACI = [143]
GLAZING_NAMES = ["*window*", "*glass*", "*glaz*"]
NOT_OPENING_NAMES = ["*frame*", "*sill*", "*jamb*", "*lintel*", "*mullion*", "*trim*",
                     "*outdoor*", "*indoor*"]
DEFAULT_SETBACK_M = 0.3
# A face is vertical (a wall, a door, a window) when its normal's z is below this
VERTICAL_Z = 0.1
# An inset covers at most this share of the wall face(s) round it
INSET_MAX_SHARE = 0.9
HOLE_CUT = "wall cut"
OPENING_REMOVED = "opening removed"
NO_HOST = "opening on no wall (kept)"
SET_BACK = "opening set back, reveals added"


def is_opening(p: poly.Polygon, layers: list[str], acis: list[int],
               surfaces: list[str], names: list[str] | None = None) -> bool:
    """Whether a polygon is marked as an opening by layer, colour or surface name.

    layers : layer globs, matched against the source layer and the layer
             part of the surface name
    acis : colour indices, matched against the surface name's :aciN suffix
    surfaces : surface name globs
    names : name heuristics, globs that the source layer or the surface
            name may match, unless it also matches one of NOT_OPENING_NAMES
            (a window frame is not a window)
    """
    return _marked(p, layers, acis, surfaces, names or [], NOT_OPENING_NAMES)


def _marked(p: poly.Polygon, layers: list[str], acis: list[int], surfaces: list[str],
            names: list[str], not_names: list[str]) -> bool:
    """Whether a polygon's layer (the source layer or the surface name's), colour
    index or surface name matches, or its layer or surface name matches one of
    the name heuristics and none of not_names."""
    name_layer, colour = parse_surface_name(p.surface)
    layer = p.source.get("layer", name_layer)
    if (repair.matches(layer, layers) or repair.matches(name_layer, layers)
            or (colour is not None and colour.aci in acis)
            or repair.matches(p.surface, surfaces)):
        return True
    return any(repair.matches(name, names) and not repair.matches(name, not_names)
               for name in (layer, p.surface))


@dataclass
class WallFace:
    """A wall face that a set-back opening is projected onto.

    hosts : indices of the polygons of one plane that the projection
            overlaps (they cover it together), ascending
    outline : (k, 3) the opening's vertices projected onto that plane
    distance : from the opening's plane to the wall's, model units
    """

    hosts: list[int]
    outline: np.ndarray
    distance: float


def inset_surfaces(polygons: list[poly.Polygon], opening: list[bool],
                   groups: list[list[int]], tol: float) -> dict[str, bool]:
    """The surfaces whose faces are all insets in walls of other surfaces.

    A face is an inset when it is vertical and lies inside (to tol x its
    perimeter) the union of the faces of its plane (facing either way) that
    have another surface and are not openings, and covers at most
    INSET_MAX_SHARE of the largest of those it overlaps (a wall drawn twice,
    once by each zone, is no inset in its twin). A surface is an inset
    surface when it has at least one face and every face of it is an inset
    (a colour that also draws a wall of its own is not). Faces already
    marked as openings are left out.

    Returns {surface: is a window}: a window when none of its faces
    reaches down to the bottom of the wall faces round it (a door does).
    """
    status: dict[str, bool] = {}
    reaches: dict[str, bool] = {}
    for group in groups:
        members = [i for i in group if not opening[i]]
        surfaces = {polygons[i].surface for i in members}
        if abs(float(polygons[group[0]].normal[2])) >= VERTICAL_Z or len(surfaces) < 2:
            for i in members:
                status[polygons[i].surface] = False
            continue
        frame = PlaneFrame.along_longest_edge(polygons[members[0]].vertices,
                                              polygons[members[0]].normal, tol)
        regions = [repair.region_2d(polygons[i].vertices, frame) for i in members]
        tree = shapely.STRtree(regions)
        for k, i in enumerate(members):
            surface = polygons[i].surface
            if status.get(surface) is False:
                continue
            region = regions[k]
            hosts = [int(j) for j in tree.query(region)
                     if polygons[members[int(j)]].surface != surface]
            inset = False
            if hosts and region.area > 0:
                cover = shapely.union_all([regions[j] for j in hosts])
                outside = region.difference(cover).area
                shared = [j for j in hosts if regions[j].intersection(region).area
                          > tol * region.length]
                host_area = max((regions[j].area for j in shared), default=0.0)
                inset = (outside <= tol * region.length
                         and region.area <= INSET_MAX_SHARE * host_area)
                if inset:
                    bottom = min(float(polygons[members[j]].vertices[:, 2].min())
                                 for j in shared)
                    low = float(polygons[i].vertices[:, 2].min()) <= bottom + tol
                    reaches[surface] = reaches.get(surface, False) or low
            status[surface] = inset and status.get(surface, True)
    return {s: not reaches.get(s, False) for s, inset in status.items() if inset}


def is_glazing(p: poly.Polygon) -> bool:
    """Whether an opening is glazing by name or colour (GLAZING_LAYERS,
    GLAZING_ACI, GLAZING_NAMES), not a door or an empty opening."""
    return _marked(p, GLAZING_LAYERS, GLAZING_ACI, [], GLAZING_NAMES, ["*door*"])


def projected(v: np.ndarray, plane: poly.Polygon) -> np.ndarray:
    """(k, 3) points v projected along the plane's normal onto the plane of
    a polygon (through its first vertex)."""
    n = plane.normal
    return v - np.outer((v - plane.vertices[0]) @ n, n)


def walls_behind(o: int, polygons: list[poly.Polygon], candidates: np.ndarray,
                 groups: list[list[int]], group_of: np.ndarray, reach: float,
                 tol: float) -> list[WallFace]:
    """The wall faces opening o is set back from: at most one on each side.

    candidates : indices of the non-opening polygons parallel to o whose
                 boxes come within reach of its box
    On each side of o's plane (its normal's side first) the planes between
    tol and reach away are tried nearest first; the first whose polygons
    together cover o's projection (to tol x its perimeter) is its wall on
    that side.
    """
    v, n = polygons[o].vertices, polygons[o].normal
    frame = PlaneFrame.along_longest_edge(v, n, tol)
    window = repair.region_2d(v, frame)
    offset = np.array([(polygons[h].vertices[0] - v[0]) @ n for h in candidates])
    faces = []
    for sign in (1.0, -1.0):
        ahead = (sign * offset > tol) & (sign * offset <= reach)
        distance: dict[int, float] = {}
        for h, d in zip(candidates[ahead], sign * offset[ahead]):
            g = int(group_of[h])
            distance[g] = min(distance.get(g, d), d)
        for g in sorted(distance, key=lambda g: (distance[g], g)):
            hosts = [int(h) for h in candidates[ahead] if group_of[h] == g and
                     repair.overlap(v, polygons[h].vertices, frame, tol)]
            if not hosts:
                continue
            cover = shapely.union_all([repair.region_2d(polygons[h].vertices, frame)
                                       for h in hosts])
            if window.difference(cover).area <= tol * window.length:
                faces.append(WallFace(hosts, projected(v, polygons[groups[g][0]]),
                                      float(distance[g])))
                break
    return faces


def reveal_faces(opening: np.ndarray, outline: np.ndarray,
                 tol: float) -> list[tuple[int, np.ndarray]]:
    """The reveal between an opening (k, 3) and its outline on a wall (k, 3).

    One quadrilateral per edge i -> i + 1 of the opening longer than tol,
    joining it to the same edge of the outline: (opening i, opening i + 1,
    outline i + 1, outline i), whose edge on the wall runs against the
    opening's order, as the hole's edge runs in a wall that faces the
    other way than the opening (the hole of a wall runs against the wall's
    outline). Reversed, it fits a wall that faces the opening's way.
    Returns (edge index, (4, 3) vertices) pairs.
    """
    faces = []
    k = len(opening)
    for i in range(k):
        j = (i + 1) % k
        if np.linalg.norm(opening[j] - opening[i]) > tol:
            faces.append((i, np.array([opening[i], opening[j], outline[j], outline[i]])))
    return faces


def _reveal_wall(face: WallFace, midpoint: np.ndarray, opening: poly.Polygon,
                 polygons: list[poly.Polygon], frame: PlaneFrame, tol: float) -> int:
    """The host that a reveal edge at midpoint (on the wall) continues: the
    nearest host, and among those that hold it (two coincide where a
    partition is drawn from both sides) the first with the opening behind
    it, then the first by index. A wall face with the opening behind it
    sees into the opening, and so does its reveal."""
    point = shapely.Point(frame.to_2d(midpoint[None])[0])
    near = [(repair.region_2d(polygons[h].vertices, frame).distance(point), h)
            for h in face.hosts]
    best = min(d for d, _ in near)
    holding = [h for d, h in near if d <= max(best, tol)]
    centre = opening.vertices.mean(axis=0)
    behind = [h for h in holding
              if (centre - polygons[h].vertices[0]) @ polygons[h].normal < 0]
    return (behind or holding)[0]


def cut_openings(pf: poly.PolyFile, keep: bool = False, layers: list[str] | None = None,
                 acis: list[int] | None = None, surfaces: list[str] | None = None,
                 defaults: bool = True, tolerance: float = 1e-6,
                 provenance: list | None = None,
                 setback: float = DEFAULT_SETBACK_M, insets: bool = True,
                 glass: str = "keep") -> repair.Repair:
    """The polygons of pf with every opening cut out of its walls.

    keep : keep the faces of openings on their wall (set-back openings are
           always kept)
    layers, acis, surfaces : patterns of openings, added to DEFAULT_LAYERS,
           DEFAULT_ACI and the name heuristics DEFAULT_NAMES unless
           defaults is False
    setback : how far, in metres, an opening may lie from its wall
    insets : also take the surfaces whose faces are all insets in walls of
           other surfaces (`inset_surfaces`) as openings (a default: not
           without defaults)
    glass : "keep" (glazing openings, `is_glazing` or inset windows, stay
           as their own surface when their wall is cut, as with keep) or
           "hole" (they are removed like doors unless keep)
    The result's notes give the openings found, on their wall, set back,
    unhosted, and the reveal faces added.
    """
    layers = (DEFAULT_LAYERS if defaults else []) + list(layers or [])
    acis = (DEFAULT_ACI if defaults else []) + list(acis or [])
    surfaces = list(surfaces or [])
    names = DEFAULT_NAMES if defaults else []
    tol = repair.model_tolerance(pf, tolerance)
    polygons = pf.polygons
    # Whether a polygon is an opening, and glazing, depends on its surface name and
    # layer only
    verdicts: dict[tuple[str, str | None], tuple[bool, bool]] = {}
    opening, named_glass = [], []
    for p in polygons:
        key = (p.surface, p.source.get("layer"))
        if key not in verdicts:
            is_open = is_opening(p, layers, acis, surfaces, names)
            verdicts[key] = (is_open, is_open and is_glazing(p))
        opening.append(verdicts[key][0])
        named_glass.append(verdicts[key][1])
    groups = repair.plane_groups([p.vertices for p in polygons],
                                 [p.normal for p in polygons], tol)
    insetted = inset_surfaces(polygons, opening, groups, tol) if insets and defaults else {}
    by_inset = sorted(insetted)
    glazing = [glass == "keep" and (g or insetted.get(p.surface, False))
               for g, p in zip(named_glass, polygons)]
    if by_inset:
        opening = [o or p.surface in insetted for o, p in zip(opening, polygons)]
    # Find the hosts of each opening among the polygons of its plane: the
    # cutters of each host are (opening, outline) pairs
    cutters: dict[int, list[tuple[int, np.ndarray]]] = {}
    hosted: set[int] = set()
    in_hole: set[int] = set()   # glazing already standing in a hole of its wall
    for group in groups:
        inside = [i for i in group if opening[i]]
        others = np.array([i for i in group if not opening[i]], dtype=np.intp)
        if not inside or not len(others):
            continue
        plane = _Plane([polygons[i].vertices for i in group], polygons[group[0]].normal)
        frames = [PlaneFrame.along_longest_edge(polygons[o].vertices, polygons[o].normal, tol)
                  for o in inside]
        for o, frame, near in zip(inside, frames,
                                  plane.near(polygons, inside, frames, others)):
            for h in near.tolist():
                if repair.overlap(polygons[o].vertices, polygons[h].vertices, frame, tol):
                    cutters.setdefault(h, []).append((o, polygons[o].vertices))
                    hosted.add(o)
            if glazing[o] and o not in hosted and len(near):
                pane = repair.region_2d(polygons[o].vertices, frame)
                if any(pane.distance(repair.region_2d(polygons[h].vertices, frame)) <= tol
                       for h in near.tolist()):
                    in_hole.add(o)
    # Then the walls of the others, set back from them
    set_back, reveals, twins = _set_back(pf, opening, hosted | in_hole, groups, setback, tol)
    for o, faces in set_back.items():
        if o not in twins:
            for face in faces:
                for h in face.hosts:
                    cutters.setdefault(h, []).append((o, face.outline))
    # Cut each host, then keep or drop the openings
    pieces, changes = [], []
    for i, p in enumerate(polygons):
        if i in cutters:
            parts = repair.cut(p.vertices, p.normal, [c for _, c in cutters[i]], tol)
            pieces.extend(repair.Piece(v, [p.id]) for v in parts)
            changes.append(repair.Change(HOLE_CUT, [p.id], "by opening " + ", ".join(
                str(polygons[o].id) + ("" if o in hosted else " set back")
                for o, _ in cutters[i]) + f": {len(parts)} pieces"))
        elif i in set_back:
            pieces.append(repair.unchanged(p))
            pieces.extend(reveals.get(i, []))
            changes.append(repair.Change(SET_BACK, [p.id], _set_back_detail(
                pf, set_back[i], len(reveals.get(i, [])), twins.get(i))))
        elif opening[i] and i in hosted and not keep and not glazing[i]:
            changes.append(repair.Change(OPENING_REMOVED, [p.id], p.surface))
        else:
            if opening[i] and i not in hosted and not keep and i not in in_hole:
                changes.append(repair.Change(NO_HOST, [p.id], p.surface))
            pieces.append(repair.unchanged(p))
    result = repair.finish(pf, pieces, changes, provenance or pf.provenance)
    found = sum(opening)
    result.notes.append(
        f"openings found {found}: on their wall {len(hosted)}, set back and projected "
        f"{len(set_back)}, unhosted {found - len(hosted) - len(set_back)}; reveal faces "
        f"added {sum(len(r) for r in reveals.values())}")
    kept_glass = sum(1 for i in hosted if glazing[i])
    if kept_glass:
        result.notes.append(f"glazing kept as its own surface in its cut wall: {kept_glass} "
                            "faces (--glass hole removes them)")
    if by_inset:
        result.notes.append(
            "openings by how they lie (every face an inset in a wall of another surface; "
            f"--no-insets to refuse): {len(by_inset)} surfaces: " + ", ".join(
                f"{s} ({'window' if insetted[s] else 'door'})" for s in by_inset))
    return result


def _set_back(pf: poly.PolyFile, opening: list[bool], hosted: set[int],
              groups: list[list[int]], setback: float, tol: float
              ) -> tuple[dict[int, list[WallFace]], dict[int, list[repair.Piece]], dict[int, int]]:
    """The wall faces of each opening not on its wall, their reveal pieces,
    and the openings that are coincident twins of one set back before
    them (twin -> first), which share its hole and reveals."""
    polygons = pf.polygons
    reach = repair.meters_to_units(pf, setback)
    unhosted = [o for o, is_o in enumerate(opening) if is_o and o not in hosted]
    if not unhosted or reach <= tol:
        return {}, {}, {}
    group_of = np.empty(len(polygons), dtype=np.int64)
    for g, group in enumerate(groups):
        group_of[group] = g
    set_back: dict[int, list[WallFace]] = {}
    reveals: dict[int, list[repair.Piece]] = {}
    twins: dict[int, int] = {}
    # The set-back openings of each plane group in the order set back, and
    # the groups that hold some
    placed: dict[int, list[int]] = {}
    planes: dict[int, _Plane] = {}
    for o, candidates in zip(unhosted, _parallel_walls(polygons, unhosted,
                                                       ~np.array(opening), reach)):
        v, n = polygons[o].vertices, polygons[o].normal
        faces = walls_behind(o, polygons, candidates, groups, group_of, reach, tol)
        if not faces:
            continue
        set_back[o] = faces
        frame = PlaneFrame.along_longest_edge(v, n, tol)
        g = int(group_of[o])
        if g not in planes:
            planes[g] = _Plane([polygons[i].vertices for i in groups[g]],
                               polygons[groups[g][0]].normal)
        same_plane = placed.setdefault(g, [])
        same_plane.append(o)
        twin = next((t for t in same_plane if t != o and t not in twins
                     and planes[g].may_coincide(polygons, o, t, frame, tol)
                     and _coincide(v, polygons[t].vertices, frame, tol)), None)
        if twin is not None:
            twins[o] = twin
            continue
        pieces = []
        for face in faces:
            for i, quad in reveal_faces(v, face.outline, tol):
                midpoint = 0.5 * (face.outline[i] + face.outline[(i + 1) % len(v)])
                host = _reveal_wall(face, midpoint, polygons[o], polygons, frame, tol)
                if polygons[host].normal @ n > 0:
                    quad = quad[::-1]
                pieces.append(repair.Piece(quad, [polygons[host].id, polygons[o].id],
                                           unit_normal(quad)))
        reveals[o] = pieces
    return set_back, reveals, twins


class _Plane:
    """The polygons of one plane group, to tell which of them cannot meet.

    Every vertex of the group lies within `spread` of the plane of its
    first polygon (normal `normal`, unit). Two points that one polygon's
    frame maps to the same plane point differ along the frame's normal
    (u x w) only, and both lie within spread of that plane, so they are at
    most 2 spread / |cos| apart, the cosine being the one between the
    frame's normal and the plane's: two polygons of the group whose boxes
    lie farther apart than that `reach` along an axis have disjoint regions
    in the frame, which share no area and are not the same region.
    """

    def __init__(self, vertices: list[np.ndarray], normal: np.ndarray):
        every = np.concatenate(vertices)
        self.normal = normal / np.linalg.norm(normal)
        self.spread = float(np.abs((every - vertices[0][0]) @ self.normal).max())
        self.size = float(np.linalg.norm(every.max(axis=0) - every.min(axis=0)))
        self._regions: dict[int, tuple[float, float]] = {}

    def reach(self, frame: PlaneFrame) -> float:
        """How far apart (along an axis) two polygons of the group may lie and
        still meet in the frame, with room for rounding."""
        axis = np.cross(frame.u, frame.w)
        cosine = abs(float(axis @ self.normal)) / float(np.linalg.norm(axis))
        if cosine == 0.0:
            return math.inf
        return 2.0 * self.spread / cosine * (1.0 + 1e-6) + 1e-9 * self.size

    def near(self, polygons: list[poly.Polygon], members: list[int], frames: list[PlaneFrame],
             others: np.ndarray) -> list[np.ndarray]:
        """For each member (with its frame), the polygons of others (ascending
        indices of polygons, of the group) that may share area with it in its
        frame, ascending."""
        reach = np.array([self.reach(f) for f in frames])[:, None]
        if not np.all(np.isfinite(reach)):
            return [others] * len(members)
        lows = np.array([polygons[i].vertices.min(axis=0) for i in others])
        highs = np.array([polygons[i].vertices.max(axis=0) for i in others])
        query_lo = np.array([polygons[i].vertices.min(axis=0) for i in members]) - reach
        query_hi = np.array([polygons[i].vertices.max(axis=0) for i in members]) + reach
        return [others[k] for k in repair.meeting_boxes(lows, highs, query_lo, query_hi)]

    def may_coincide(self, polygons: list[poly.Polygon], o: int, t: int, frame: PlaneFrame,
                     tol: float) -> bool:
        """False where polygons o and t of the group surely are not one region
        in o's frame: both of area over 4 tol x perimeter (in their own frames;
        in o's, which differs by a turn of a few milliradians, still over tol x
        perimeter) and their boxes beyond reach, so that the two disjoint
        regions' symmetric difference is their whole area."""
        reach = self.reach(frame)
        a, b = polygons[o].vertices, polygons[t].vertices
        if not (np.all(a.min(axis=0) - reach <= b.max(axis=0))
                and np.all(b.min(axis=0) <= a.max(axis=0) + reach)):
            return not (self._large(polygons, o, tol) and self._large(polygons, t, tol))
        return True

    def _large(self, polygons: list[poly.Polygon], i: int, tol: float) -> bool:
        """Whether polygon i's region in its own frame has over 4 tol x perimeter of area."""
        if i not in self._regions:
            p = polygons[i]
            region = repair.region_2d(p.vertices,
                                      PlaneFrame.along_longest_edge(p.vertices, p.normal, tol))
            self._regions[i] = (float(region.area), float(region.length))
        area, length = self._regions[i]
        return area > 4.0 * tol * length


def _parallel_walls(polygons: list[poly.Polygon], unhosted: list[int], walls: np.ndarray,
                    reach: float) -> list[np.ndarray]:
    """For each unhosted opening, the walls (walls: (n,) bool) parallel to it
    (normals within COS_COPLANAR) whose boxes come within reach of its box,
    ascending: those near by box first (`meeting_boxes`), then parallel."""
    normals = np.array([p.normal for p in polygons])
    lows = np.array([p.vertices.min(axis=0) for p in polygons])
    highs = np.array([p.vertices.max(axis=0) for p in polygons])
    near_boxes = repair.meeting_boxes(
        lows, highs, np.array([polygons[o].vertices.min(axis=0) for o in unhosted]) - reach,
        np.array([polygons[o].vertices.max(axis=0) for o in unhosted]) + reach)
    out = []
    for o, near in zip(unhosted, near_boxes):
        n = polygons[o].normal
        near = near[walls[near]]
        cosines = np.abs(normals[near] @ n)
        if np.any(np.abs(cosines - repair.COS_COPLANAR) <= 1e-12):
            # Close to the bound, decide on the rows of the product over all
            # polygons: a row's last bit may depend on the rows computed with it
            cosines = np.abs(normals @ n)[near]
        out.append(near[cosines >= repair.COS_COPLANAR])
    return out


def _coincide(a: np.ndarray, b: np.ndarray, frame: PlaneFrame, tol: float) -> bool:
    """Whether two coplanar polygons cover the same region (to tol x perimeter)."""
    ra, rb = repair.region_2d(a, frame), repair.region_2d(b, frame)
    return ra.symmetric_difference(rb).area <= tol * (ra.length + rb.length)


def _set_back_detail(pf: poly.PolyFile, faces: list[WallFace], n_reveals: int,
                     twin: int | None) -> str:
    """What a set-back opening's change line says: its walls, how far, its reveals."""
    walls = " and ".join(
        "polygon" + ("s " if len(f.hosts) > 1 else " ")
        + ", ".join(str(pf.polygons[h].id) for h in f.hosts)
        + f" ({f.distance:.6g} {pf.units} away)" for f in faces)
    if twin is not None:
        return f"projected onto {walls}: shares the hole and reveals of opening " \
            f"{pf.polygons[twin].id}"
    return f"projected onto {walls}: {n_reveals} reveal faces"
