"""Cracks between cells (the leak report and its leak file) and occluders inside
cells (the conservative PVS).

Cracks: a wall that stops 1 cm short of the ceiling and one that stops 2 mm
short of the wall it meets are each reported once, between the two cells
the wall separates, with the crack's width and a point in it; a doorway is
not a crack. The leak file is a viewer path that stops before each opening.

Occluders: a screen standing inside a room hides from the next room what
lies wholly behind it as seen through the doorway between them; what shows
past its edge stays in the PVS; the panels of a cubicle together hide its
desk, which no one panel hides; no pixel of the views from the first room
shows a polygon its PVS lacks, and the result is the same in every
quarter-turned frame.
"""
from __future__ import annotations

import numpy as np
import pytest

from formats import partition, path, poly
from stages import cells as cells_stage
from walklib import cli
from walklib.geom.polygon import unit_normal
from walklib.visibility import cells, truth
from test_stability import (IDENTITY, PROV, TURNS, Building, Frame, find, hand_partition,
                            pvs_by_box, rect)

pytestmark = pytest.mark.stability


def polyfile(rects: list[np.ndarray], frame: Frame = IDENTITY) -> poly.PolyFile:
    out = []
    for k, v in enumerate(rects):
        w = frame.point(v)
        out.append(poly.Polygon(k, "WALL", w, unit_normal(w)))
    return poly.PolyFile("m", out, PROV)


def two_rooms(wall: list[np.ndarray]) -> list[np.ndarray]:
    """Two rooms x 0..2 and 2..4, y 0..3, z 0..2.5, closed, with `wall` between them."""
    out = [rect(2, 0.0, (0, 0), (4, 3)), rect(2, 2.5, (0, 0), (4, 3)),
           rect(0, 0.0, (0, 0), (3, 2.5)), rect(0, 4.0, (0, 0), (3, 2.5)),
           rect(1, 0.0, (0, 0), (4, 2.5)), rect(1, 3.0, (0, 0), (4, 2.5))]
    return out + wall


def leaks(rects: list[np.ndarray]) -> list[cells.Leak]:
    pf = polyfile(rects)
    part = hand_partition((0, 2.0, None, None), np.zeros(3), np.array([4.0, 3.0, 2.5]),
                          IDENTITY)
    found: list = []
    cells.compute(part, pf, np.ones(len(pf.polygons), bool), "conservative", 0, 1, None,
                  cli.Messages("cells", quiet=True), PROV, leaks_out=found)
    return found


def test_a_wall_short_of_the_ceiling_is_a_crack():
    """Bound: one crack, between cells 0 and 1 in face +x of cell 0, 1 cm wide (to 1e-6),
    at x = 2 within the gap z 2.49..2.5."""
    found = leaks(two_rooms([rect(0, 2.0, (0, 0), (3, 2.49))]))
    assert len(found) == 1
    crack = found[0]
    assert (crack.cell, crack.neighbor, crack.face) == (0, 1, "+x")
    assert crack.width == pytest.approx(0.01, abs=1e-6)
    assert crack.at[0] == pytest.approx(2.0) and 2.49 <= crack.at[2] <= 2.5
    assert crack.area == pytest.approx(0.03, rel=1e-9)


def test_a_gap_where_walls_meet_is_a_crack_and_a_door_is_not():
    """Bound: a 2 mm gap at the wall's end is one crack 2 mm wide near y = 3; a
    doorway 0.8 m wide in the same wall is none."""
    found = leaks(two_rooms([rect(0, 2.0, (0, 0), (2.998, 2.5))]))
    assert len(found) == 1 and found[0].width == pytest.approx(0.002, abs=1e-6)
    assert 2.998 <= found[0].at[1] <= 3.0
    door = [rect(0, 2.0, (0, 0), (1.0, 2.5)), rect(0, 2.0, (1.8, 0), (3, 2.5)),
            rect(0, 2.0, (1.0, 2.0), (1.8, 2.5))]
    assert leaks(two_rooms(door)) == []


def test_the_leak_file_stops_before_each_opening(tmp_path, capsys):
    """cells --leaks: a walkthrough.path with one key per opening, the eye inside the
    opening's cell looking at the point in the opening, and a stop there; the
    crack is named on stderr."""
    pf = polyfile(two_rooms([rect(0, 2.0, (0, 0), (3, 2.49))]))
    part = hand_partition((0, 2.0, None, None), np.zeros(3), np.array([4.0, 3.0, 2.5]),
                          IDENTITY)
    (tmp_path / "m.poly").write_bytes(poly.dumps(pf))
    (tmp_path / "m.partition").write_bytes(partition.dumps(part))
    status = cells_stage.main(["--trust-inputs", str(tmp_path / "m.partition"),
                               str(tmp_path / "m.poly"), "--leaks", str(tmp_path / "m.leaks.path"),
                               "-o", str(tmp_path / "m.cell")])
    assert status == 0
    assert "crack between cells 0 and 1 (face +x of cell 0): 0.01 m wide" in \
        capsys.readouterr().err
    walk = path.read(str(tmp_path / "m.leaks.path"))
    keys, stops = walk.of(path.Key), walk.of(path.Stop)
    assert walk.name == "leaks" and len(keys) == 1 and len(stops) == 1
    assert keys[0].eye[0] < 2.0 and keys[0].look_at[0] == pytest.approx(2.0)
    assert 2.49 <= keys[0].look_at[2] <= 2.5


def screened(frame: Frame = IDENTITY) -> tuple[poly.PolyFile, object]:
    """Room A (x 0..3) and room B (x 3..9), y 0..4, z 0..2.5, a doorway y 1.5..2.5,
    z 0..2 between them; in B a screen 0.1 mm thick at x = 4 over y 0.5..3.5, z 0..2,
    a tile behind its middle (polygon 14) and one above that, seen over the screen
    (polygon 15)."""
    rects = [rect(2, 0.0, (0, 0), (9, 4)), rect(2, 2.5, (0, 0), (9, 4)),
             rect(0, 0.0, (0, 0), (4, 2.5)), rect(0, 9.0, (0, 0), (4, 2.5)),
             rect(1, 0.0, (0, 0), (9, 2.5)), rect(1, 4.0, (0, 0), (9, 2.5)),
             rect(0, 3.0, (0, 0), (1.5, 2.5)), rect(0, 3.0, (2.5, 0), (4, 2.5)),
             rect(0, 3.0, (1.5, 2.0), (2.5, 2.5)),
             rect(0, 4.0, (0.5, 0), (3.5, 2.0)), rect(0, 4.0001, (0.5, 0), (3.5, 2.0)),
             rect(1, 0.5, (4.0, 0), (4.0001, 2.0)), rect(1, 3.5, (4.0, 0), (4.0001, 2.0)),
             rect(2, 2.0, (4.0, 0.5), (4.0001, 3.5)),
             rect(0, 6.0, (1.9, 0.9), (2.1, 1.1)), rect(0, 6.0, (1.9, 2.2), (2.1, 2.4))]
    part = hand_partition((0, 3.0, None, None), np.zeros(3), np.array([9.0, 4.0, 2.5]), frame)
    return polyfile(rects, frame), part


def test_a_screen_hides_what_is_behind_it():
    """Bound: the tile behind the screen is out of room A's PVS, the one seen over it
    in it; zero false-invisible pixels from either room (16 viewpoints each, 6 x 16 x 16
    pixels); the same PVS in every quarter-turned frame."""
    pf, part = screened()
    cf = find(part, pf)
    assert 14 not in cf.cells[0].pvs and 15 in cf.cells[0].pvs
    assert set(range(14)) <= set(cf.cells[0].pvs)
    report = truth.check(cf, pf, np.ones(len(pf.polygons), bool), None, 8, 16,
                         cli.Messages("pvscheck", quiet=True))
    assert report.false_max == 0.0
    home = pvs_by_box(cf, IDENTITY)
    for frame in TURNS:
        pf_t, part_t = screened(frame)
        assert pvs_by_box(find(part_t, pf_t), frame) == home


def test_occluders_never_drop_a_visible_polygon_in_random_buildings():
    """The sampled PVS stays a subset of the conservative one with occluders: in a
    room whose middle holds a freestanding wall, what sampling sees from the next
    room is kept."""
    b = Building([0.0, 3.0, 9.0], [0.0, 4.0], 2.5, {("x", 1, 0): (0.3, 0.6)})
    pf = b.polyfile()
    for v in (rect(0, 5.0, (1.0, 0.0), (3.0, 2.0)), rect(0, 7.0, (1.5, 0.5), (2.5, 1.5)),
              rect(1, 2.0, (6.0, 0.2), (6.5, 1.0))):
        pf.polygons.append(poly.Polygon(len(pf.polygons), "WALL", v, unit_normal(v)))
    part = b.partition()
    conservative = find(part, pf)
    sampled = find(part, pf, "sampling", samples=20000)
    for s, c in zip(sampled.cells, conservative.cells):
        assert set(s.pvs) <= set(c.pvs)



def cubicle(frame: Frame = IDENTITY, panel: float = 1.2, lid: bool = False):
    """Room A (x 0..3) opens into room B (x 3..9) over the whole wall below 2 m;
    in B a cubicle of four panels `panel` high (x 5..7, y 1..3) holds a desk
    top at 0.5 m (polygon 12) and a lamp at 2.2 m above the panels (polygon
    13); polygon 11 is a lid on the panels, or a tile on the floor of B."""
    rects = [rect(2, 0.0, (0, 0), (9, 4)), rect(2, 2.5, (0, 0), (9, 4)),
             rect(0, 0.0, (0, 0), (4, 2.5)), rect(0, 9.0, (0, 0), (4, 2.5)),
             rect(1, 0.0, (0, 0), (9, 2.5)), rect(1, 4.0, (0, 0), (9, 2.5)),
             rect(0, 3.0, (0, 2.0), (4, 2.5)),
             rect(0, 5.0, (1, 0), (3, panel)), rect(0, 7.0, (1, 0), (3, panel)),
             rect(1, 1.0, (5, 0), (7, panel)), rect(1, 3.0, (5, 0), (7, panel)),
             rect(2, panel, (5, 1), (7, 3)) if lid else rect(2, 0.1, (8.0, 0.2), (8.5, 0.7)),
             rect(2, 0.5, (5.5, 1.5), (6.5, 2.5)), rect(2, 2.2, (5.5, 1.5), (6.5, 2.5))]
    part = hand_partition((0, 3.0, None, None), np.zeros(3), np.array([9.0, 4.0, 2.5]), frame)
    return polyfile(rects, frame), part


def test_panels_together_hide_a_cubicle_desk():
    """Bound: the desk inside the cubicle is out of room A's PVS though no single
    panel hides it (lines from the wide opening enter the cubicle through its
    front and its side panels); the lamp above the panels stays; zero
    false-invisible pixels from either room; the same PVS in every quarter turn."""
    from walklib.visibility import portals, pvs
    pf, part = cubicle()
    cf = find(part, pf)
    assert 12 not in cf.cells[0].pvs and 13 in cf.cells[0].pvs
    assert set(range(12)) <= set(cf.cells[0].pvs)
    # No one plane hides the desk from the opening
    boxes = np.array([n.box for n in part.leaves()])
    vis = pvs.Visibility.build(portals.Geometry.build(boxes, pf.polygons,
                                                      np.ones(len(pf.polygons), bool)))
    source = vis.portals[0][0]
    grids = vis.occluders(1)
    desk = vis.geo.vertices[12]
    assert not any(pvs._plane_hides(desk, 0, len(desk), source.hull, q, *grids[:8],
                                    4 * vis.noise) for q in range(len(grids[0])))
    report = truth.check(cf, pf, np.ones(len(pf.polygons), bool), None, 16, 24,
                         cli.Messages("pvscheck", quiet=True))
    assert report.false_max == 0.0
    home = pvs_by_box(cf, IDENTITY)
    for frame in TURNS:
        pf_t, part_t = cubicle(frame)
        assert pvs_by_box(find(part_t, pf_t), frame) == home


def test_a_cubicle_seen_over_its_panels_is_visible():
    """The enclosure is open above: with panels of 0.8 m, lines from the top of
    the opening fall on the desk over the front panel and it is kept (and no
    pixel shows a polygon the PVS lacks); with a lid on the panels it is hidden."""
    pf, part = cubicle(panel=0.8)
    cf = find(part, pf)
    assert 12 in cf.cells[0].pvs
    report = truth.check(cf, pf, np.ones(len(pf.polygons), bool), None, 16, 24,
                         cli.Messages("pvscheck", quiet=True))
    assert report.false_max == 0.0
    pf, part = cubicle(panel=0.8, lid=True)
    assert 12 not in find(part, pf).cells[0].pvs


def test_hull_and_rectangle_clip_of_crossings():
    """The 2-d helpers of occluder fusion: the hull holds every point and is
    convex, counter-clockwise; its clip to a rectangle lies in the rectangle
    and keeps the hull's points that were in it."""
    from walklib.visibility import pvs
    rng = np.random.default_rng(5)
    for _ in range(50):
        pts = rng.uniform(-1, 1, (int(rng.integers(3, 20)), 2))
        hull = pvs._hull_2d(pts)
        edges = np.roll(hull, -1, axis=0) - hull
        for p in pts:
            cross = edges[:, 0] * (p[1] - hull[:, 1]) - edges[:, 1] * (p[0] - hull[:, 0])
            assert np.all(cross >= -1e-12)
        box = (-0.5, 0.4, -0.3, 0.6)
        clipped = pvs._clip_rect(hull, *box)
        if len(clipped):
            for axis, (lo, hi) in enumerate(((box[0], box[1]), (box[2], box[3]))):
                assert np.all(clipped[:, axis] >= lo - 1e-12)
                assert np.all(clipped[:, axis] <= hi + 1e-12)
        inside = hull[(hull[:, 0] >= box[0]) & (hull[:, 0] <= box[1]) &
                      (hull[:, 1] >= box[2]) & (hull[:, 1] <= box[3])]
        for p in inside:
            assert np.min(np.linalg.norm(clipped - p, axis=1)) < 1e-12
    assert len(pvs._hull_2d(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))) == 2


def sliver_screened(seam: bool = False) -> tuple[poly.PolyFile, object, int, int]:
    """The scene of `screened` with each face of the screen drawn as an exporter
    triangulates it: a strip 5 mm high across the middle (z 1.0..1.005, where the
    tile behind it is) in two sliver triangles, one vertex of each 0.9 of the
    model's tolerance off the face's plane (the normal turned by 1.6e-4), above
    and below it a rectangle; with `seam` the front face (x = 4) has no strip, a
    seam 5 mm high through which the back face's strip is seen, as a panel's
    frame strip is between its fabric tiles. Returns (polygons, partition, the
    tile behind, the tile seen over the screen)."""
    pf, part = screened()
    rects = [p.vertices for p in pf.polygons]
    off = 0.9 * 1e-7 * 9.0
    faces = []
    # With a seam the back face's strip is narrower than the face, closed on
    # either side by rectangles, so that its cover goes on around the strip
    a, b = (1.0, 3.0) if seam else (0.5, 3.5)
    for x in (4.0, 4.0001):
        faces += [rect(0, x, (0.5, 0.0), (3.5, 1.0)), rect(0, x, (0.5, 1.005), (3.5, 2.0))]
        if seam and x > 4.0:
            faces += [rect(0, x, (0.5, 1.0), (a, 1.005)), rect(0, x, (b, 1.0), (3.5, 1.005))]
        if x > 4.0 or not seam:
            faces += [np.array([[x, a, 1.0], [x, b, 1.0], [x + off, b, 1.005]]),
                      np.array([[x, a, 1.0], [x + off, b, 1.005], [x, a, 1.005]])]
    out = rects[:9] + faces + rects[11:]
    tile = len(out) - 2
    return polyfile(out), part, tile, tile + 1


def test_sliver_triangles_of_a_screen_occlude():
    """Bound: a face drawn with sliver triangles whose normal is turned by
    rounding (one vertex within the tolerance off the plane) lies in its plane
    and closes the screen: the tile behind it is out of room A's PVS, the one
    above it in; zero false-invisible pixels from either room."""
    pf, part, behind, above = sliver_screened()
    normal = unit_normal(pf.polygons[11].vertices)
    assert 1 - abs(normal[0]) > 1e-8
    cf = find(part, pf)
    assert behind not in cf.cells[0].pvs and above in cf.cells[0].pvs
    report = truth.check(cf, pf, np.ones(len(pf.polygons), bool), None, 8, 16,
                         cli.Messages("pvscheck", quiet=True))
    assert report.false_max == 0.0


def test_a_strip_seen_through_a_seam_is_kept():
    """The back face's strip, within the tolerance of its plane, lies in it: it
    is seen through the seam of the front face and stays in room A's PVS (the
    plane it lies in neither hides nor encloses it), while the tile behind the
    closed back face is out of it."""
    pf, part, behind, above = sliver_screened(seam=True)
    strips = [i for i, p in enumerate(pf.polygons)
              if len(p.vertices) == 3 and p.vertices[:, 0].min() > 4.00005]
    assert len(strips) == 2
    cf = find(part, pf)
    assert set(strips) <= set(cf.cells[0].pvs)
    assert behind not in cf.cells[0].pvs and above in cf.cells[0].pvs
