"""A model turned on its site is partitioned in its own axes (the partition's frame).

The bound: a building turned by any angle about z (or by any rotation), and
moved far from the origin, gets from `partition` a frame equal to its turn
to rounding, the same cells (boxes equal to the unturned ones, moved, to
1e-9 of the model's size), and from `cells` the same conservative PVS,
polygon for polygon, with portals in the frame's coordinates. Points are
looked up through the frame. A model on the world's axes gets no frame and
its files are version 1.0, as before.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from formats import cell, jsonl, partition, poly
from stages import partition as partition_stage
from walklib.visibility import subdivide
from test_stability import PROV, Building, find

ROOMS = Building([0.0, 2.0, 5.0, 7.0], [0.0, 3.0, 4.5], 2.5,
                 {("x", 1, 0): (0.2, 0.6), ("x", 2, 0): (0.25, 0.5), ("x", 1, 1): None,
                  ("x", 2, 1): (0.5, 0.75), ("y", 0, 1): (0.25, 0.75), ("y", 1, 1): None,
                  ("y", 2, 1): (0.3, 0.6)})
SIZE = 7.0


def moved(pf: poly.PolyFile, R: np.ndarray, offset=np.zeros(3)) -> poly.PolyFile:
    return poly.PolyFile(pf.units, [poly.Polygon(p.id, p.surface, p.vertices @ R.T + offset,
                                                 p.normal @ R.T) for p in pf.polygons],
                         pf.provenance)


def partitioned(pf: poly.PolyFile) -> partition.Partition:
    """The partition program's result: in the model's own axes where they are turned."""
    limits = subdivide.default_limits(pf.units)
    frame, _ = subdivide.frame_for([p.vertices for p in pf.polygons], limits.tolerance)
    part, _ = subdivide.partition_model(pf, np.ones(len(pf.polygons), bool), limits=limits,
                                        frame=frame)
    return partition.read(partition.dumps(part))


TURNS = [("z 30", Rotation.from_euler("z", 30, degrees=True).as_matrix(), np.zeros(3)),
         ("z -40.3, far", Rotation.from_euler("z", -40.3, degrees=True).as_matrix(),
          np.array([1e6, -2e6, 0.0])),
         ("any", Rotation.from_euler("xyz", [12.0, -7.5, 33.0], degrees=True).as_matrix(),
          np.array([3.0, 4.0, 5.0])),
         ("x 20", Rotation.from_euler("x", 20, degrees=True).as_matrix(), np.zeros(3)),
         ("y -20, far", Rotation.from_euler("y", -20, degrees=True).as_matrix(),
          np.array([-5e5, 2e5, 1e5]))]


def test_unturned_model_has_no_frame():
    """On the world's axes: no frame, version 1.0 files, locate as before."""
    pf = ROOMS.polyfile()
    part = partitioned(pf)
    assert part.frame is None
    header = json.loads(partition.dumps(part).split(b"\n")[0])
    assert header["version"] == "1.0" and "frame" not in header
    cf = find(part, pf)
    assert cf.frame is None and b'"version":"1.0"' in cell.dumps(cf).split(b"\n")[0]


@pytest.mark.parametrize("name,R,offset", TURNS, ids=[t[0] for t in TURNS])
def test_turned_building_gets_the_same_cells_and_pvs(name, R, offset):
    pf = ROOMS.polyfile()
    home = partitioned(pf)
    turned_pf = moved(pf, R, offset)
    part = partitioned(turned_pf)
    # The frame is the turn, to rounding; boxes are the unturned ones, moved
    assert part.frame is not None
    # (far from the origin the vertices themselves carry 1e-16 of the offset)
    rounding = 1e-12 + 1e-14 * np.abs(offset).max() / SIZE
    assert np.abs(part.frame @ R - np.eye(3)).max() < rounding
    shift = part.frame @ offset
    assert len(part.leaves()) == len(home.leaves())
    for a, b in zip(part.leaves(), home.leaves()):
        assert np.abs(a.box - (b.box + shift)).max() < 1e-9 * SIZE
    # A world point is looked up through the frame
    for b in home.leaves():
        centre = 0.5 * (b.box[0] + b.box[1])
        assert part.locate(centre @ R.T + offset) == b.cell
    # The same conservative PVS in every cell; portals on the frame's box faces
    want, got = find(home, pf), find(part, turned_pf)
    assert [c.pvs for c in got.cells] == [c.pvs for c in want.cells]
    assert [c.polygons for c in got.cells] == [c.polygons for c in want.cells]
    assert np.array_equal(got.frame, part.frame)
    for a, b in zip(got.cells, want.cells):
        assert [(p.face, p.neighbors) for p in a.portals] == \
            [(p.face, p.neighbors) for p in b.portals]
        for pa, pb in zip(a.portals, b.portals):
            # the same region, whose outline may gain rounding-sized pieces
            la, lb = np.concatenate(pa.loops), np.concatenate(pb.loops) + shift
            assert np.abs(la.min(axis=0) - lb.min(axis=0)).max() < 1e-9 * SIZE
            assert np.abs(la.max(axis=0) - lb.max(axis=0)).max() < 1e-9 * SIZE
    # Through the formats: read back with the frame
    again = cell.read(cell.dumps(got))
    assert np.array_equal(again.frame, got.frame)
    assert [c.pvs for c in again.cells] == [c.pvs for c in got.cells]


def test_frame_round_trip_and_checks():
    pf = moved(ROOMS.polyfile(), Rotation.from_euler("z", 30, degrees=True).as_matrix())
    part = partitioned(pf)
    data = partition.dumps(part)
    assert data.split(b"\n")[0].count(b'"version":"1.1"') == 1
    back = partition.read(data)
    assert np.array_equal(back.frame, part.frame) and partition.dumps(back) == data
    # to_local and to_world are inverse; world_box holds the turned box
    q = np.array([[1.0, 2.0, 0.5], [-3.0, 0.25, 2.0]])
    assert np.allclose(back.to_world(back.to_local(q)), q, atol=1e-12)
    corners = np.array([[x, y, z] for x in back.bounds[:, 0] for y in back.bounds[:, 1]
                        for z in back.bounds[:, 2]])
    box = back.world_box(back.bounds)
    world = back.to_world(corners)
    assert np.all(world >= box[0] - 1e-12) and np.all(world <= box[1] + 1e-12)
    assert "frame: x = (" in "\n".join(partition.summary(back))
    # A frame that is not a rotation is refused, naming the field
    for bad in ([[1, 0, 0], [0, 1, 0], [0, 0, -1]], [[1, 0, 0], [0, 2, 0], [0, 0, 1]],
                [[1, 0], [0, 1]]):
        lines = data.split(b"\n")
        head = json.loads(lines[0])
        head["frame"] = bad
        broken = json.dumps(head).encode() + b"\n" + b"\n".join(lines[1:])
        with pytest.raises(jsonl.FormatError, match="frame"):
            partition.read(broken)


def test_partition_stage_cuts_a_turned_model_in_its_own_axes(tmp_path, capsys):
    """By default the turned model is cut in its own axes (one cell per room);
    --frame world keeps the world's planes, warns, and gets storeys."""
    pf = moved(ROOMS.polyfile(), Rotation.from_euler("z", 30, degrees=True).as_matrix())
    (tmp_path / "t.poly").write_bytes(poly.dumps(pf))
    rooms = len(partitioned(ROOMS.polyfile()).leaves())
    for flag, cells_wanted in (([], rooms), (["--frame", "world"], None)):
        out = tmp_path / "t.partition"
        assert partition_stage.main(["--trust-inputs", *flag, str(tmp_path / "t.poly"),
                                     "-o", str(out)]) == 0
        err = capsys.readouterr().err
        part = partition.read(str(out))
        assert "turned 30 degrees from x, y, z" in err
        if cells_wanted is not None:
            assert part.frame is not None and len(part.leaves()) == cells_wanted
        else:
            assert part.frame is None and len(part.leaves()) < rooms


def test_tour_of_a_turned_building_is_the_tour_turned():
    """mkpath's tour: planned in the frame, turned back, the unturned tour turned."""
    from formats import path
    from walklib.visibility import tour
    name, R, offset = TURNS[1]
    pf = ROOMS.polyfile()
    home, turned_pf = partitioned(pf), moved(pf, R, offset)
    part = partitioned(turned_pf)
    opaque = np.ones(len(pf.polygons), bool)
    want = tour.plan(home, find(home, pf), pf, opaque)
    got = tour.plan(part, find(part, turned_pf), turned_pf, opaque)
    assert got.order == want.order
    keys_a = [e for e in want.events if isinstance(e, path.Key)]
    keys_b = [e for e in got.events if isinstance(e, path.Key)]
    assert len(keys_a) == len(keys_b) > 0
    rounding = 1e-9 * SIZE + 1e-15 * np.abs(offset).max()
    for a, b in zip(keys_a, keys_b):
        assert np.abs(a.eye @ R.T + offset - b.eye).max() < rounding
        assert np.abs(a.target() @ R.T + offset - b.target()).max() < rounding


def test_tour_of_a_tilted_building_stands_on_its_floors():
    """A building tilted about x or y (its floors no longer level) is toured in
    its own frame: every key's eye is at the unturned tour's height above its
    floors, and every key's up is the building's own z axis (so render's
    view stands upright on its floors); tilted or turned by any of the
    angles, the tour is the unturned one turned, key for key. A building
    turned about z only keeps keys without up (the world's z)."""
    from formats import path
    from walklib.visibility import tour
    pf = ROOMS.polyfile()
    home = partitioned(pf)
    opaque = np.ones(len(pf.polygons), bool)
    want = tour.plan(home, find(home, pf), pf, opaque)
    keys_a = [e for e in want.events if isinstance(e, path.Key)]
    heights = {round(float(k.eye[2]), 9) for k in keys_a}
    assert all(k.up is None for k in keys_a) and len(heights) == 1
    for name, R, offset in TURNS:
        turned_pf = moved(pf, R, offset)
        part = partitioned(turned_pf)
        got = tour.plan(part, find(part, turned_pf), turned_pf, opaque)
        keys_b = [e for e in got.events if isinstance(e, path.Key)]
        assert got.order == want.order and len(keys_b) > 0
        rounding = 1e-9 * SIZE + 1e-15 * np.abs(offset).max()
        tilted = not name.startswith("z")
        for b in keys_b:
            # In the building's own coordinates: at the eye height, inside it
            own = (b.eye - offset) @ R
            assert abs(float(own[2]) - next(iter(heights))) < rounding
            assert np.all(own[:2] > 0) and own[0] < 7.0 and own[1] < 4.5
            if tilted:
                assert np.abs(b.up - R[:, 2]).max() < 1e-12
            else:
                assert b.up is None
        # Every turn: the unturned tour turned (ties of door widths, corners of
        # whole 15-degree steps and samples equally near a room's centre are
        # decided by tolerances, not by the rounding of the turned coordinates)
        assert len(keys_a) == len(keys_b)
        for a, b in zip(keys_a, keys_b):
            assert np.abs(a.eye @ R.T + offset - b.eye).max() < rounding
            assert np.abs(a.target() @ R.T + offset - b.target()).max() < rounding
        # The path reads back with its up vectors, and render's pose has them
        walk = path.read(path.dumps(path.Path(pf.units, "tour", 30.0, got.events, PROV)))
        up = walk.pose_at(0.0)[2]
        assert np.abs(up - (R[:, 2] if tilted else (0.0, 0.0, 1.0))).max() < 1e-12


def test_a_model_tilted_past_45_degrees_is_named_on_its_side():
    """As partition --help says: tilted 60 degrees about x, the model's own
    axes are found (its cells are its own, as many as unturned), but named
    after the nearest of x, y, z its up is the frame's y and its y axis the
    frame's z."""
    pf = ROOMS.polyfile()
    R = Rotation.from_euler("x", 60, degrees=True).as_matrix()
    part = partitioned(moved(pf, R))
    assert len(part.leaves()) == len(partitioned(pf).leaves())
    assert np.abs(np.abs(part.frame[2] @ R[:, 1]) - 1.0) < 1e-12
    assert np.abs(np.abs(part.frame[1] @ R[:, 2]) - 1.0) < 1e-12


def test_display_file_looks_cells_up_through_the_frame():
    """mkdisplay carries the frame; the display's locate agrees with the partition's
    for world points, and the file reads back with it (version 1.2)."""
    from formats import display
    from test_mkdisplay import BOX, make_cells, make_partition, make_patches
    from walklib.display import displaybuild
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    part = make_partition()
    part.frame = R.T.copy()                        # rows: the frame's axes in the world
    cells = make_cells()
    cells.frame = part.frame
    coarse, fine = make_patches()
    df = display.read(display.dumps(displaybuild.build(coarse, fine, part, cells)))
    assert np.array_equal(df.frame, part.frame)
    assert np.allclose(df.bounds, part.world_box(part.bounds))
    rng = np.random.default_rng(3)
    local = rng.uniform(BOX[0] - 0.5, BOX[1] + 0.5, (300, 3))
    for q in local:
        world = part.to_world(q)
        assert df.locate(world) == part.locate(world) == make_partition().locate(q)
    # A .cell in another frame than the partition's is refused
    cells.frame = None
    with pytest.raises(Exception, match="frame"):
        displaybuild.build(coarse, fine, part, cells)


@pytest.mark.slow
@pytest.mark.parametrize("axis,degrees", [("z", 30.0), ("x", 20.0)], ids=["z 30", "x 20"])
def test_office_turned_30_degrees_gets_the_same_cells_and_pvs(sample_chain, axis, degrees):
    """The office turned 30 degrees about z (or tilted 20 degrees about x),
    partitioned as the partition program does (in its own axes, at the
    Makefile's threshold): the chain's cells, boxes to 1e-9 of its size, and
    the chain's conservative PVS, polygon for polygon, in a spread of cells and
    in cells 452 and 656, where covers end exactly at enclosures' edges and
    rounding decided occluder fusion before it read covers to the allowance
    (tests/test_visibility_rounding.py). Every one of the 875 cells agrees
    (measured; the spread keeps the test short)."""
    from formats import sc
    from walklib.visibility import cells, portals, pvs
    stem = sample_chain("office", "cell")
    pf, scf = poly.read(stem + ".poly"), sc.read(stem + ".sc")
    home, cf = partition.read(stem + ".partition"), cell.read(stem + ".cell")
    opaque = cells.opaque_mask(pf, scf)
    R = Rotation.from_euler(axis, degrees, degrees=True).as_matrix()
    turned = moved(pf, R)
    limits = subdivide.Limits(**{**home.limits})
    frame, angle = subdivide.frame_for([p.vertices for p in turned.polygons], limits.tolerance)
    assert angle == pytest.approx(degrees, abs=1e-9)
    assert np.abs(frame @ R - np.eye(3)).max() < 1e-12
    part, _ = subdivide.partition_model(turned, opaque, subdivide.Weights(**home.weights),
                                        home.threshold, limits, frame=frame)
    size = float(np.max(home.bounds[1] - home.bounds[0]))
    assert len(part.leaves()) == len(home.leaves())
    assert max(np.abs(a.box - b.box).max()
               for a, b in zip(part.leaves(), home.leaves())) < 1e-9 * size
    boxes = np.array([n.box for n in part.leaves()])
    vis = pvs.Visibility.build(portals.Geometry.build(
        boxes, subdivide.in_frame(turned, part.frame).polygons, opaque))
    index_of = {int(i): k for k, i in enumerate(p.id for p in pf.polygons)}
    spread = sorted({*range(0, len(cf.cells), 37), 452, 656})
    differ = [c for c in spread
              if pvs.conservative(vis, c)[0].tolist() != [index_of[i] for i in cf.cells[c].pvs]]
    assert differ == []


@pytest.mark.slow
def test_office_turned_past_45_degrees_gets_the_same_cells_and_pvs(sample_chain):
    """Turned 73 degrees about z the office is cut in its own axes, named after
    the nearest quarter turn: its cells are the chain's, turned by that signed
    permutation (boxes to 1e-9 of its size), because two planes of equal
    priority (the mirror-image jambs of a window) are told apart by the
    polygon that comes first in the .poly, not by their axis and offset,
    which the turn changes; and the conservative PVS of a spread of cells
    is the chain's, polygon for polygon. Turned exactly 90 (by a matrix that
    is not exact) or 200 degrees: the chain's cells too."""
    from formats import sc
    from walklib.visibility import cells, portals, pvs
    stem = sample_chain("office", "cell")
    pf, scf = poly.read(stem + ".poly"), sc.read(stem + ".sc")
    home, cf = partition.read(stem + ".partition"), cell.read(stem + ".cell")
    opaque = cells.opaque_mask(pf, scf)
    R = Rotation.from_euler("z", 73.0, degrees=True).as_matrix()
    turned = moved(pf, R)
    limits = subdivide.Limits(**{**home.limits})
    frame, _ = subdivide.frame_for([p.vertices for p in turned.polygons], limits.tolerance)
    part, _ = subdivide.partition_model(turned, opaque, subdivide.Weights(**home.weights),
                                        home.threshold, limits, frame=frame)
    P = np.round(part.frame @ R)
    assert np.abs(part.frame @ R - P).max() < 1e-12 and not np.allclose(P, np.eye(3))
    size = float(np.max(home.bounds[1] - home.bounds[0]))

    def key(box):
        return tuple(np.round(np.concatenate([box.min(axis=0), box.max(axis=0)]) / size, 9))

    mine = {key(np.asarray(n.box)): k for k, n in enumerate(part.leaves())}
    theirs = [key(np.asarray(n.box) @ P.T) for n in home.leaves()]
    assert len(mine) == len(theirs) == len(home.leaves())
    assert set(theirs) == set(mine)
    boxes = np.array([n.box for n in part.leaves()])
    vis = pvs.Visibility.build(portals.Geometry.build(
        boxes, subdivide.in_frame(turned, part.frame).polygons, opaque))
    index_of = {int(i): k for k, i in enumerate(p.id for p in pf.polygons)}
    spread = range(0, len(cf.cells), 53)
    differ = [c for c in spread if pvs.conservative(vis, mine[theirs[c]])[0].tolist()
              != [index_of[i] for i in cf.cells[c].pvs]]
    assert differ == []
    # A quarter turn whose matrix is not exact (cos 90 degrees is 6e-17 in floating
    # point) and a half turn: priorities within subdivide.TIE are a tie, so
    # rounding does not decide between mirror-image planes either
    for degrees in (90.0, 200.0):
        R = Rotation.from_euler("z", degrees, degrees=True).as_matrix()
        turned = moved(pf, R)
        frame, _ = subdivide.frame_for([p.vertices for p in turned.polygons], limits.tolerance)
        part, _ = subdivide.partition_model(turned, opaque, subdivide.Weights(**home.weights),
                                            home.threshold, limits, frame=frame)
        F = part.frame if part.frame is not None else np.eye(3)
        P = np.round(F @ R)
        got = {key(np.asarray(n.box)) for n in part.leaves()}
        assert got == {key(np.asarray(n.box) @ P.T) for n in home.leaves()}, degrees
