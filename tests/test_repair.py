"""The repair filters: retess, openings, dedupe, and walklib/repair/__init__.py.

Small hand-made models with known answers: a wall with a door and a window,
an L of floors meeting a third at a T, duplicates, back-to-back twins and
slivers; seeded guillotine floors that must come out conforming; each
filter run twice, moved by 1e6 units and turned by 90 degrees; the
EnergyPlus building's windows cut from its walls.
"""
from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pytest
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.ops import unary_union

from formats import poly
from stages import dedupe, dxf2poly, openings, retess
import dxfmake
from walklib import repair
from walklib.repair import dedupe as overlaps, openings as cut, retess as conform
from walklib.geom.polygon import polygon_area, unit_normal

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EPLUS = os.path.join(ROOT, "..", "shared", "models", "doe-medium-office",
                     "doe-medium-office.dxf")


# ---------------------------------------------------------------- helpers

def make(faces, units="m") -> poly.PolyFile:
    """A PolyFile of (surface, vertices) faces, ids 0..n-1."""
    polygons = []
    for i, (surface, v) in enumerate(faces):
        v = np.asarray(v, dtype=float)
        polygons.append(poly.Polygon(i, surface, v, unit_normal(v),
                                     {"handle": f"{i + 16:X}", "type": "3DFACE",
                                      "layer": surface.split(":")[0]}))
    return poly.PolyFile(units, polygons, [])


def rect_xz(x0, x1, z0, z1, y=0.0):
    """A rectangle in the plane y = const facing -y."""
    return [[x0, y, z1], [x0, y, z0], [x1, y, z0], [x1, y, z1]]


def rect_xy(x0, x1, y0, y1, z=0.0):
    """A rectangle in the plane z = const facing +z."""
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]


def region(polygons, drop_axis=1):
    """The union of polygons projected along one axis, as shapely geometry."""
    keep = [a for a in range(3) if a != drop_axis]
    return unary_union([ShapelyPolygon(p.vertices[:, keep]) for p in polygons])


def geometry(pf: poly.PolyFile):
    """What a repair must preserve, ids and provenance aside."""
    return [(p.surface, np.round(p.vertices, 9).tolist(), p.normal.tolist())
            for p in pf.polygons]


def wall_with_door_and_window():
    return make([("A-WALL", rect_xz(0, 4, 0, 3)),
                 ("A-DOOR", rect_xz(0.5, 1.5, 0, 2.1)),
                 ("A-WALL", rect_xz(4, 8, 0, 3)),
                 ("A-GLAZ", rect_xz(5, 7, 1, 2)),
                 ("A-FLOR", rect_xy(0, 8, -5, 0))])


# ---------------------------------------------------------------- openings

def test_door_becomes_a_hole_whose_outline_is_the_door():
    pf = wall_with_door_and_window()
    out = cut.cut_openings(pf).polyfile
    assert [p.surface for p in out.polygons].count("A-DOOR") == 0
    # Glazing stays as its own surface in the cut wall by default
    glass = [p for p in out.polygons if p.surface == "A-GLAZ"]
    assert len(glass) == 1 and np.array_equal(glass[0].vertices, pf.polygons[3].vertices)
    out = cut.cut_openings(pf, glass="hole").polyfile
    assert [p.surface for p in out.polygons].count("A-GLAZ") == 0
    door_wall = [p for p in out.polygons if p.parents == [0]]
    # The door reaches the floor: one concave piece, the wall less the door
    assert len(door_wall) == 1
    expected = ShapelyPolygon([(0, 0), (4, 0), (4, 3), (0, 3)]).difference(
        ShapelyPolygon([(0.5, 0), (1.5, 0), (1.5, 2.1), (0.5, 2.1)]))
    got = region(door_wall)
    assert got.symmetric_difference(expected).area < 1e-12
    # The door's three free edges are edges of the wall now
    corners = {tuple(v) for v in door_wall[0].vertices.tolist()}
    assert {(0.5, 0.0, 0.0), (0.5, 0.0, 2.1), (1.5, 0.0, 2.1), (1.5, 0.0, 0.0)} <= corners


def test_window_becomes_a_hole_cut_into_four_simple_pieces():
    pf = wall_with_door_and_window()
    out = cut.cut_openings(pf, glass="hole").polyfile
    pieces = [p for p in out.polygons if p.parents == [2]]
    assert len(pieces) == 4
    for p in pieces:
        assert ShapelyPolygon(p.vertices[:, [0, 2]]).is_valid
        assert np.allclose(p.normal, [0, -1, 0])
        assert np.allclose(unit_normal(p.vertices), p.normal)
        assert p.surface == "A-WALL" and p.source["handle"] == "12"
    union = region(pieces)
    assert len(union.interiors) == 1
    hole = ShapelyPolygon(union.interiors[0])
    assert hole.symmetric_difference(ShapelyPolygon([(5, 1), (7, 1), (7, 2), (5, 2)])).area < 1e-12
    assert union.area == pytest.approx(12 - 2)


def test_keep_leaves_the_opening_as_its_own_surface():
    pf = wall_with_door_and_window()
    result = cut.cut_openings(pf, keep=True)
    out = result.polyfile
    assert Counter(p.surface for p in out.polygons)["A-DOOR"] == 1
    door = next(p for p in out.polygons if p.surface == "A-DOOR")
    assert door.parents == [1] and np.array_equal(door.vertices, pf.polygons[1].vertices)
    assert result.counts() == {"wall cut": 2}
    # Wall pieces and kept openings tile the walls exactly
    walls = [p for p in out.polygons if p.surface != "A-FLOR"]
    assert sum(polygon_area(p.vertices) for p in walls) == pytest.approx(24)


def test_openings_by_colour_and_surface_and_without_defaults():
    pf = make([("ZONE_1:aci43", rect_xz(0, 4, 0, 3)), ("ZONE_1:aci143", rect_xz(1, 3, 1, 2)),
               ("WALL", rect_xz(4, 8, 0, 3)), ("PANEL", rect_xz(5, 6, 1, 2))])
    out = cut.cut_openings(pf, surfaces=["panel"], glass="hole").polyfile
    assert {p.surface for p in out.polygons} == {"ZONE_1:aci43", "WALL"}
    out = cut.cut_openings(pf, surfaces=["panel"]).polyfile
    assert {p.surface for p in out.polygons} == {"ZONE_1:aci43", "ZONE_1:aci143", "WALL"}
    out = cut.cut_openings(pf, defaults=False).polyfile
    assert len(out.polygons) == 4 and all(p.parents == [p.id] for p in out.polygons)


def espr_walls():
    """Two zones' walls in the plane y = 0 drawn the ESP-r way: a partition drawn by
    both zones, a door of colour 34 on it drawn by both, a window of colour 5 in
    an outside wall, and a colour 3 panel that is also a whole wall elsewhere."""
    return make([("living", rect_xz(0, 5, 0, 2.4)),
                 ("hall", rect_xz(0, 5, 0, 2.4)[::-1]),
                 ("living:aci34", rect_xz(2, 2.8, 0, 2.0)),
                 ("hall:aci34", rect_xz(2, 2.8, 0, 2.0)[::-1]),
                 ("living", rect_xz(6, 10, 0, 2.4)),
                 ("living:aci5", rect_xz(7, 8.5, 0.9, 2.0)),
                 ("living:aci3", rect_xz(9, 9.5, 0.5, 1.0)),
                 ("living:aci3", rect_xz(0, 4, 0, 2.4, y=-3)),
                 ("living", rect_xy(0, 10, -3, 0))])


def test_openings_found_by_how_they_lie_doors_become_holes_windows_stay():
    pf = espr_walls()
    result = cut.cut_openings(pf)
    out = result.polyfile
    surfaces = Counter(p.surface for p in out.polygons)
    # The doors (reaching the wall's bottom) are holes through both faces
    assert "living:aci34" not in surfaces and "hall:aci34" not in surfaces
    # The window stays as a pane in its cut wall
    assert surfaces["living:aci5"] == 1
    # A colour that also draws a whole wall is not an opening
    assert surfaces["living:aci3"] == 2
    for host in (0, 1):
        pieces = [p for p in out.polygons if p.parents == [host]]
        assert sum(polygon_area(p.vertices) for p in pieces) == pytest.approx(5 * 2.4 - 0.8 * 2.0)
    window_wall = [p for p in out.polygons if p.parents == [4]]
    assert sum(polygon_area(p.vertices) for p in window_wall) == pytest.approx(4 * 2.4 - 1.5 * 1.1)
    assert any("hall:aci34 (door)" in n and "living:aci5 (window)" in n for n in result.notes)
    # --no-insets: nothing is an opening by its colour
    out = cut.cut_openings(pf, insets=False).polyfile
    assert len(out.polygons) == len(pf.polygons)


def test_an_opening_on_no_wall_is_kept_and_listed():
    pf = make([("A-WALL", rect_xz(0, 4, 0, 3)), ("A-GLAZ", rect_xz(1, 2, 1, 2, y=-0.5))])
    result = cut.cut_openings(pf)
    assert len(result.polyfile.polygons) == 2
    assert [c.line() for c in result.changes] == ["opening on no wall (kept): polygon 1: A-GLAZ"]


def test_a_door_drawn_in_a_dxf_is_cut_end_to_end(tmp_path, capsys):
    doc, msp = dxfmake.new(6)
    msp.add_3dface(rect_xz(0, 4, 0, 3), dxfattribs={"layer": "A-WALL"})
    msp.add_3dface(rect_xz(0.5, 1.5, 0, 2.1), dxfattribs={"layer": "A-DOOR-LEAF"})
    dxf = dxfmake.save(doc, tmp_path)
    assert dxf2poly.main([dxf, "-o", str(tmp_path / "m.poly"), "-q"]) == 0
    assert openings.main([str(tmp_path / "m.poly")]) == 0
    captured = capsys.readouterr()
    out = poly.read(captured.out.encode())
    assert [p.surface for p in out.polygons] == ["A-WALL"]
    assert out.polygons[0].parents == [0] and len(out.polygons[0].vertices) == 8
    assert [step["program"] for step in out.provenance] == ["dxf2poly", "openings"]
    assert captured.err.splitlines() == [
        "openings: wall cut: polygon 0: by opening 1: 1 pieces",
        "openings: opening removed: polygon 1: A-DOOR-LEAF",
        "openings: openings found 1: on their wall 1, set back and projected 0, unhosted 0; "
        "reveal faces added 0",
        "openings: 2 polygons in, 1 out; opening removed 1, wall cut 1"]


@pytest.mark.models
@pytest.mark.skipif(not os.path.exists(EPLUS), reason=f"no EnergyPlus model at {EPLUS}")
def test_energyplus_walls_get_their_window_holes(tmp_path):
    assert dxf2poly.main(["--units", "m", EPLUS, "-o", str(tmp_path / "e.poly"), "-q"]) == 0
    pf = poly.read(str(tmp_path / "e.poly"))
    windows = [p for p in pf.polygons if p.surface.endswith(":aci143")]
    assert len(windows) == 12
    result = cut.cut_openings(pf, glass="hole")
    out = result.polyfile
    assert not any(p.surface.endswith(":aci143") for p in out.polygons)
    assert result.counts() == {"opening removed": 12, "wall cut": 12}
    by_parent: dict[int, list] = {}
    for p in out.polygons:
        by_parent.setdefault(p.parents[0], []).append(p)
    for change in result.changes:
        if change.kind != "wall cut":
            continue
        wall = pf.polygons[change.ids[0]]
        window = pf.polygons[int(change.detail.split(":")[0].split()[-1])]
        cut_area = sum(polygon_area(p.vertices) for p in by_parent[wall.id])
        assert cut_area == pytest.approx(polygon_area(wall.vertices) -
                                         polygon_area(window.vertices), rel=1e-9)
    # The cut walls reach everything else (back-to-back twins, floors) untouched
    untouched = [p for p in out.polygons if len(by_parent[p.parents[0]]) == 1
                 and len(p.vertices) == 4]
    assert all(np.array_equal(p.vertices, pf.polygons[p.parents[0]].vertices)
               for p in untouched)


# ---------------------------------------------------------------- retess

def test_l_of_two_floors_meeting_a_third_at_a_t_gets_the_missing_vertex():
    pf = make([("A-FLOR", rect_xy(0, 2, 0, 1)), ("A-FLOR", rect_xy(0, 1, 1, 2)),
               ("A-FLOR:aci8", rect_xy(1, 2, 1, 2))])
    result = conform.retessellate(pf)
    out = result.polyfile
    assert out.polygons[0].vertices.tolist() == [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0],
                                                 [0, 1, 0]]
    assert [len(p.vertices) for p in out.polygons] == [5, 4, 4]
    assert [c.line() for c in result.changes] == [
        "T-junctions inserted: polygon 0: 1 vertices, 5 in all"]
    assert [p.parents for p in out.polygons] == [[0], [1], [2]]


def test_welding_merges_vertices_within_the_tolerance_and_drops_degenerates():
    eps = 1e-9
    pf = make([("F", rect_xy(0, 1, 0, 1)), ("F", rect_xy(1 + eps, 2, 0, 1 - eps)),
               ("F", [[5, 5, 0], [6, 5, 0], [6, 5 + 1e-12, 0]])])
    result = conform.retessellate(pf)
    out = result.polyfile
    assert len(out.polygons) == 2
    assert out.polygons[1].vertices[0].tolist() == [1, 0, 0]
    assert out.polygons[1].vertices[3].tolist() == [1, 1, 0]
    assert result.counts() == {"degenerate polygon dropped": 1, "vertices welded": 1}


def _guillotine(rng, box, depth):
    """Rectangles from splitting box (x0, x1, y0, y1) at random, depth times."""
    x0, x1, y0, y1 = box
    if depth == 0 or rng.random() < 0.2:
        return [box]
    if rng.random() < 0.5:
        s = float(rng.uniform(x0 + 0.2 * (x1 - x0), x1 - 0.2 * (x1 - x0)))
        halves = [(x0, s, y0, y1), (s, x1, y0, y1)]
    else:
        s = float(rng.uniform(y0 + 0.2 * (y1 - y0), y1 - 0.2 * (y1 - y0)))
        halves = [(x0, x1, y0, s), (x0, x1, s, y1)]
    return [r for h in halves for r in _guillotine(rng, h, depth - 1)]


def _edge_uses(pf):
    uses = Counter()
    for p in pf.polygons:
        v = [tuple(x) for x in np.round(p.vertices, 9).tolist()]
        for a, b in zip(v, v[1:] + v[:1]):
            uses[frozenset((a, b))] += 1
    return uses


@pytest.mark.parametrize("seed", range(8))
def test_guillotine_floors_become_a_conforming_subdivision(seed):
    rng = np.random.default_rng(seed)
    rects = _guillotine(rng, (0.0, 10.0, 0.0, 8.0), 5)
    pf = make([("A-FLOR", rect_xy(*r)) for r in rects])
    out = conform.retessellate(pf).polyfile
    for edge, n in _edge_uses(out).items():
        a, b = (list(e) for e in edge)
        on_boundary = (a[0] == b[0] and a[0] in (0, 10)) or (a[1] == b[1] and a[1] in (0, 8))
        assert n == (1 if on_boundary else 2), (edge, n)
    assert sum(polygon_area(p.vertices) for p in out.polygons) == pytest.approx(80)


# ---------------------------------------------------------------- dedupe

def test_dedupe_duplicates_twins_slivers_and_overlaps():
    wall = rect_xz(0, 4, 0, 3)
    pf = make([("A-WALL", wall), ("A-WALL-2", wall),                # 0, 1: same side
               ("Z2", wall[::-1]),                                  # 2: back-to-back
               ("A-FLOR", rect_xy(0, 4, -3, 0)),                    # 3
               ("RUG", rect_xy(3, 5, -1, 1)),                       # 4: overlaps 3
               ("TRIM", rect_xy(0, 4, 5, 5 + 5e-5))])               # 5: sliver
    result = overlaps.dedupe(pf)
    lines = [c.line() for c in result.changes]
    assert lines == ["duplicate removed: polygon 1: A-WALL-2 is 0 (A-WALL)",
                     "back-to-back twin removed: polygon 2: Z2 is the back of 0 (A-WALL)",
                     "overlap cut: polygon 3: by polygon 4: 1 pieces",
                     "sliver dropped: polygon 5: width 5e-05 m"]
    out = result.polyfile
    assert [p.parents for p in out.polygons] == [[0], [3], [4]]
    floor = out.polygons[1]
    assert polygon_area(floor.vertices) == pytest.approx(12 - 1)
    assert region([floor], drop_axis=2).symmetric_difference(
        ShapelyPolygon([(0, -3), (4, -3), (4, -1), (3, -1), (3, 0), (0, 0)])).area < 1e-12


def test_dedupe_prefer_and_both_sides():
    wall = rect_xz(0, 4, 0, 3)
    pf = make([("A-WALL", wall), ("A-WALL-2", wall), ("Z2", wall[::-1])])
    result = overlaps.dedupe(pf, prefer=["a-wall-2"], back_to_back="both")
    assert [p.surface for p in result.polyfile.polygons] == ["A-WALL-2", "Z2"]
    assert [c.kind for c in result.changes] == ["duplicate removed"]


def test_a_column_standing_on_a_floor_is_not_an_overlap():
    floor = rect_xy(0, 4, 0, 4)
    foot = rect_xy(1, 2, 1, 2)[::-1]     # the column's bottom cap faces down
    result = overlaps.dedupe(make([("A-FLOR", floor), ("A-COLS", foot)]))
    assert result.changes == [] and len(result.polyfile.polygons) == 2


# ---------------------------------------------------------------- invariants

def _model():
    """A bit of everything: T-junctions, openings, a duplicate, a twin."""
    pf = wall_with_door_and_window()
    faces = [(p.surface, p.vertices) for p in pf.polygons]
    faces += [("A-FLOR", rect_xy(0, 3, 0, 2)), ("A-FLOR", rect_xy(3, 5, 0, 1)),
              ("A-FLOR", rect_xy(3, 5, 1, 2)), ("A-WALL", rect_xz(0, 4, 0, 3)[::-1]),
              ("A-CLNG", rect_xy(0, 8, -5, 0, z=3)), ("A-CLNG", rect_xy(0, 8, -5, 0, z=3))]
    return make(faces)


FILTERS = {"retess": conform.retessellate, "openings": cut.cut_openings,
           "dedupe": overlaps.dedupe, "openings-keep": lambda pf: cut.cut_openings(pf, True)}


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_repairing_twice_changes_nothing(name):
    once = FILTERS[name](_model())
    assert once.changes
    twice = FILTERS[name](once.polyfile)
    assert twice.changes == []
    assert geometry(twice.polyfile) == geometry(once.polyfile)
    assert [p.parents for p in twice.polyfile.polygons] == [[i] for i in
                                                            range(len(once.polyfile.polygons))]


def _moved(pf: poly.PolyFile, world_from_model) -> poly.PolyFile:
    rotation, offset = world_from_model
    polygons = [poly.Polygon(p.id, p.surface, p.vertices @ rotation.T + offset,
                             rotation @ p.normal, p.source, p.parents) for p in pf.polygons]
    return poly.PolyFile(pf.units, polygons, pf.provenance)


TURN_Z = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
TURN_X = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
MOVES = {"translate-1e6": (np.eye(3), np.array([1e6, -2e6, 1e6])),
         "rotate-z-90": (TURN_Z, np.zeros(3)),
         "rotate-x-90-far": (TURN_X, np.array([3e6, 1e6, 0.0]))}


@pytest.mark.stability
@pytest.mark.parametrize("move", sorted(MOVES))
@pytest.mark.parametrize("name", sorted(FILTERS))
def test_repair_commutes_with_moving_the_model(name, move):
    pf = _model()
    repaired_then_moved = _moved(FILTERS[name](pf).polyfile, MOVES[move])
    moved_then_repaired = FILTERS[name](_moved(pf, MOVES[move])).polyfile
    a, b = repaired_then_moved.polygons, moved_then_repaired.polygons
    assert [(p.surface, p.parents, len(p.vertices)) for p in a] == \
        [(p.surface, p.parents, len(p.vertices)) for p in b]
    for p, q in zip(a, b):
        assert np.allclose(p.vertices, q.vertices, rtol=0, atol=1e-6)
        assert np.allclose(p.normal, q.normal, atol=1e-12)


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_output_is_deterministic_and_valid(name):
    first = poly.dumps(FILTERS[name](_model()).polyfile)
    assert first == poly.dumps(FILTERS[name](_model()).polyfile)
    back = poly.read(first)
    assert [p.id for p in back.polygons] == list(range(len(back.polygons)))
    for p in back.polygons:
        assert np.dot(unit_normal(p.vertices), p.normal) > 0.999999
        assert p.source["type"] == "3DFACE"


def test_tolerance_scales_with_units_and_extent():
    small = make([("F", rect_xy(0, 0.1, 0, 0.1))], units="m")
    assert repair.model_tolerance(small, 1e-6) == pytest.approx(1e-6)   # the micrometre floor
    big = make([("F", rect_xy(0, 3000, 0, 4000))], units="mm")
    assert repair.model_tolerance(big, 1e-6) == pytest.approx(5e-3)
    inches = make([("F", rect_xy(0, 1, 0, 1))], units="in")
    assert repair.model_tolerance(inches, 1e-6) == pytest.approx(1e-6 / 0.0254)
    far = make([("F", rect_xy(1e6, 1e6 + 3000, 0, 4000))], units="mm")
    assert repair.model_tolerance(far, 1e-6) == pytest.approx(5e-3)


# ---------------------------------------------------------------- the stages

@pytest.mark.parametrize("stage", [retess, openings, dedupe])
def test_stage_writes_data_to_stdout_and_changes_to_stderr(stage, tmp_path, capsys):
    path = tmp_path / "m.poly"
    path.write_bytes(poly.dumps(_model()))
    assert stage.main([str(path)]) == 0
    captured = capsys.readouterr()
    assert poly.read(captured.out.encode()).polygons
    lines = captured.err.splitlines()
    assert lines and all(line.startswith(f"{stage.PROG}: ") for line in lines)
    assert "polygons in" in lines[-1]
    assert stage.main([str(path), "-q", "-o", str(tmp_path / "out.poly")]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert poly.read(str(tmp_path / "out.poly")).provenance[-1]["program"] == stage.PROG


@pytest.mark.parametrize("stage", [retess, openings, dedupe])
def test_stage_rejects_a_bad_file_in_one_line(stage, tmp_path, capsys):
    path = tmp_path / "bad.poly"
    data = poly.dumps(_model()).replace(b'"normal":[0.0,-1.0,0.0]', b'"normal":[0.0,-2.0,0.0]', 1)
    path.write_bytes(data)
    assert stage.main([str(path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip() == f"{stage.PROG}: {path}:2: field 'normal': " \
                                   "not a unit vector (length 2)"


def test_openings_refuses_hole_and_keep_together(tmp_path, capsys):
    path = tmp_path / "m.poly"
    path.write_bytes(poly.dumps(_model()))
    assert openings.main([str(path), "--hole", "--keep"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "exclude" in captured.err
