"""The mkpath stage: a viewer tour made from the cells and portals.

On the three-room sample (decametres: the eye 1.6 m up is 0.16) the tour
must stop in every room, pass both doorways through their middle at eye
height, keep to the walking speed and turn rate, and stay in free space
frame by frame. A hand-made building (a corridor with three rooms off it
and a room with no door) checks the same and the note for the room that
cannot be reached; the office sample checks stairs and the time taken.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from formats import cell, partition, path, poly, sc
from samples.threeroom import generate as threeroom_sample
from stages import cells as cells_stage
from stages import mkpath
from stages import partition as partition_stage
from walklib.geom.rays import RayScene
from walklib.visibility import tour
from walklib.visibility.cells import opaque_mask

SPEED_MARGIN = 1.03          # the spline may outpace the walk by this much
TURN_MARGIN = 1.10           # and the gaze the turn rate


def run_mkpath(stem: str, out: str, *options: str) -> path.Path:
    argv = ["-q", *options, *(f"{stem}.{e}" for e in ("partition", "cell", "poly", "sc")),
            "-o", out]
    assert mkpath.main(argv) == 0
    return path.read(out)


def opaque_scene(stem: str) -> RayScene:
    pf = poly.read(stem + ".poly")
    keep = opaque_mask(pf, sc.read(stem + ".sc"))
    return RayScene.from_polygons((p.id, p.vertices) for p, o in zip(pf.polygons, keep) if o)


def frames(walk: path.Path) -> tuple[np.ndarray, np.ndarray]:
    """(eyes (n, 3), unit gazes (n, 3)) of every frame at the path's fps."""
    poses = [walk.pose_at(t) for t in walk.frames()]
    eyes = np.array([p[0] for p in poses])
    gazes = np.array([p[1] - p[0] for p in poses])
    return eyes, gazes / np.linalg.norm(gazes, axis=1)[:, None]


def assert_in_free_space(scene: RayScene, points: np.ndarray) -> None:
    """No opaque polygon between consecutive points."""
    step = np.diff(points, axis=0)
    moving = np.linalg.norm(step, axis=1) > 0
    blocked = scene.occluded(points[:-1][moving], step[moving], 1.0)
    assert not blocked.any(), points[:-1][moving][blocked][:5]


def assert_walks_like_a_person(walk: path.Path, eyes: np.ndarray, gazes: np.ndarray,
                               meters_per_unit: float) -> None:
    speed = np.linalg.norm(np.diff(eyes, axis=0), axis=1) * walk.fps * meters_per_unit
    assert speed.max() <= tour.Walker().speed * SPEED_MARGIN, speed.max()
    turn = np.degrees(np.arccos(np.clip((gazes[1:] * gazes[:-1]).sum(axis=1), -1, 1)))
    assert (turn * walk.fps).max() <= tour.Walker().turn_rate * TURN_MARGIN


def stops_of(walk: path.Path) -> list[tuple[path.Stop, np.ndarray, np.ndarray]]:
    """(stop, eye, unit gaze) of every stop."""
    out = []
    for s in walk.of(path.Stop):
        eye, look_at, _, _ = walk.pose_at(s.t)
        out.append((s, eye, (look_at - eye) / np.linalg.norm(look_at - eye)))
    return out


# ---------------------------------------------------------------- the three-room sample

@pytest.fixture(scope="module")
def threeroom_tour(sample_chain, tmp_path_factory):
    stem = sample_chain("threeroom", "cell")
    walk = run_mkpath(stem, str(tmp_path_factory.mktemp("tour") / "threeroom.tour.path"))
    return stem, walk, frames(walk)


def test_threeroom_tour_stops_in_every_room_facing_into_it(threeroom_tour):
    stem, walk, _ = threeroom_tour
    part = partition.read(stem + ".partition")
    stops = stops_of(walk)
    assert sorted(part.locate(eye) for _, eye, _ in stops) == [0, 1, 2]
    for s, eye, gaze in stops:
        assert s.duration >= tour.Walker().stop
        # Facing into the room: a metre (0.1 dam) ahead is still in it
        assert part.locate(eye + 0.1 * gaze) == part.locate(eye)


def test_threeroom_doorways_are_passed_through_their_middle(threeroom_tour):
    _, _, (eyes, _) = threeroom_tour
    eye = 0.16                      # 1.6 m in decametres
    middles = [(sum(threeroom_sample.DOOR_SOUTH) / 2, 1.0, eye),
               (1.0, sum(threeroom_sample.DOOR_NORTH) / 2, eye)]
    for middle in middles:
        # Frames are 1.2 m/s / 30 fps = 4 cm apart: the nearest within 2.5 cm
        assert np.linalg.norm(eyes - middle, axis=1).min() < 0.0025, middle


def test_threeroom_eye_is_at_eye_height_above_the_floor(threeroom_tour):
    stem, walk, (eyes, _) = threeroom_tour
    pf = poly.read(stem + ".poly")
    hits = opaque_scene(stem).intersect(eyes, np.tile([0.0, 0.0, -1.0], (len(eyes), 1)))
    normals = np.array([p.normal for p in pf.polygons])
    assert (normals[hits.polygon, 2] > 0.99).all()         # a floor below every frame
    np.testing.assert_allclose(hits.t, 0.16, atol=1e-5)    # 1.6 m in decametres
    np.testing.assert_allclose([k.eye[2] for k in walk.of(path.Key)], 0.16, atol=1e-12)


def test_threeroom_tour_stays_in_free_space(threeroom_tour):
    stem, walk, (eyes, _) = threeroom_tour
    scene = opaque_scene(stem)
    assert_in_free_space(scene, eyes)
    assert_in_free_space(scene, np.array([k.eye for k in walk.of(path.Key)]))
    part = partition.read(stem + ".partition")
    assert all(part.locate(e) is not None for e in eyes)


def test_threeroom_tour_walks_at_a_persons_pace_and_turns_smoothly(threeroom_tour):
    _, walk, (eyes, gazes) = threeroom_tour
    assert_walks_like_a_person(walk, eyes, gazes, 10.0)
    # It does walk: the tour is longer than its stops
    assert walk.duration > 3 * tour.Walker().stop + 10.0


def test_threeroom_tour_is_the_same_bytes_twice(threeroom_tour, tmp_path):
    stem, _, _ = threeroom_tour
    run_mkpath(stem, str(tmp_path / "a.path"))
    run_mkpath(stem, str(tmp_path / "b.path"))
    assert (tmp_path / "a.path").read_bytes() == (tmp_path / "b.path").read_bytes()


def test_start_and_walker_options(threeroom_tour, tmp_path):
    stem, _, _ = threeroom_tour
    part = partition.read(stem + ".partition")
    walk = run_mkpath(stem, str(tmp_path / "r.path"), "--start", "2", "--stop", "5",
                      "--eye-height", "1.5", "--fps", "10")
    first, eye, _ = stops_of(walk)[0]
    assert part.locate(eye) == 2 and first.t == 0.0 and first.duration == 5.0
    assert walk.fps == 10.0
    np.testing.assert_allclose([k.eye[2] for k in walk.of(path.Key)], 0.15, atol=1e-12)
    walk = run_mkpath(stem, str(tmp_path / "p.path"), "--start", "0.5,1.5,0.16")
    assert part.locate(stops_of(walk)[0][1]) == 1


def test_bad_options_are_usage_errors(threeroom_tour, tmp_path, capsys):
    stem, _, _ = threeroom_tour
    inputs = [f"{stem}.{e}" for e in ("partition", "cell", "poly", "sc")]
    assert mkpath.main(["--speed", "0", *inputs, "-o", str(tmp_path / "x.path")]) == 2
    assert mkpath.main(["--start", "7", *inputs, "-o", str(tmp_path / "x.path")]) == 1
    assert "no such room" in capsys.readouterr().err
    assert not (tmp_path / "x.path").exists()


# ---------------------------------------------------------------- a hand-made building

HEIGHT, DOOR_WIDTH, DOOR_HEIGHT = 3.0, 1.0, 2.1
CORRIDOR = (0.0, 0.0, 12.0, 2.0)
ROOMS = [(0.0, 2.0, 4.0, 6.0), (4.0, 2.0, 8.0, 6.0), (8.0, 2.0, 12.0, 6.0)]
DOORS = [2.0, 6.0, 10.0]              # x of each room's doorway in the y = 2 wall
SEALED = (0.0, -4.0, 4.0, 0.0)        # a room with no door, south of the corridor


def building(stem: str, face_out: bool = False) -> None:
    """The corridor, its three rooms and the sealed room as .poly and .sc (metres).

    face_out : floors and ceilings face out of their rooms (down and up), as
               energy-model exports draw them
    """
    faces = []

    def add(surface, corners, normal):
        corners, normal = np.array(corners, dtype=float), np.array(normal, dtype=float)
        if face_out and surface in ("FLOOR", "CEILING"):
            corners, normal = corners[::-1].copy(), -normal
        faces.append(poly.Polygon(len(faces), surface, corners, normal))

    def wall_y(x0, x1, y, z0, z1):
        add("WALL", [(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)], (0, -1, 0))

    def wall_x(y0, y1, x):
        add("WALL", [(x, y0, 0), (x, y0, HEIGHT), (x, y1, HEIGHT), (x, y1, 0)], (-1, 0, 0))

    for x0, y0, x1, y1 in [CORRIDOR, *ROOMS, SEALED]:
        add("FLOOR", [(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)], (0, 0, 1))
        add("CEILING", [(x0, y1, HEIGHT), (x1, y1, HEIGHT), (x1, y0, HEIGHT),
                        (x0, y0, HEIGHT)], (0, 0, -1))
    x = 0.0
    for door in DOORS:   # the y = 2 wall: a doorway into each room
        wall_y(x, door - DOOR_WIDTH / 2, 2.0, 0.0, HEIGHT)
        wall_y(door - DOOR_WIDTH / 2, door + DOOR_WIDTH / 2, 2.0, DOOR_HEIGHT, HEIGHT)
        x = door + DOOR_WIDTH / 2
    wall_y(x, 12.0, 2.0, 0.0, HEIGHT)
    for x0, x1, y in [(0, 4, 0), (4, 12, 0), (0, 4, -4), (0, 4, 6), (4, 8, 6), (8, 12, 6)]:
        wall_y(x0, x1, y, 0.0, HEIGHT)
    for y0, y1, x in [(0, 2, 0), (2, 6, 0), (0, 2, 12), (2, 6, 12), (2, 6, 4), (2, 6, 8),
                      (-4, 0, 0), (-4, 0, 4)]:
        wall_x(y0, y1, x)
    with open(stem + ".poly", "wb") as f:
        f.write(poly.dumps(poly.PolyFile("m", faces)))
    surfaces = [sc.Surface(name, [0.5] * 3, [0.5] * 3, rule="test")
                for name in ("CEILING", "FLOOR", "WALL")]
    with open(stem + ".sc", "wb") as f:
        f.write(sc.dumps(sc.ScFile("m", surfaces)))
    assert partition_stage.main(["-q", "--sc", stem + ".sc", stem + ".poly",
                                 "-o", stem + ".partition"]) == 0
    assert cells_stage.main(["-q", "--sc", stem + ".sc", "--jobs", "1", stem + ".partition",
                             stem + ".poly", "-o", stem + ".cell"]) == 0


def _inside(point, rect) -> bool:
    x0, y0, x1, y1 = rect
    return x0 < point[0] < x1 and y0 < point[1] < y1


@pytest.mark.parametrize("face_out", [False, True])
def test_corridor_building_tour_and_the_room_that_cannot_be_reached(tmp_path, capsys, face_out):
    """Drawn either way: floors facing into their rooms, or facing down and
    out of them as energy-model exports draw every surface."""
    stem = str(tmp_path / "corridor")
    building(stem, face_out)
    capsys.readouterr()
    out = str(tmp_path / "corridor.tour.path")
    argv = [*(f"{stem}.{e}" for e in ("partition", "cell", "poly", "sc")), "-o", out]
    assert mkpath.main(argv) == 0
    err = capsys.readouterr().err
    assert ("floors drawn facing down" in err) == face_out
    walk = path.read(out)
    stops = [eye for _, eye, _ in stops_of(walk)]
    for rect in [CORRIDOR, *ROOMS]:
        assert sum(_inside(e, rect) for e in stops) == 1, rect
    assert not any(_inside(e, SEALED) for e in stops)
    # The sealed room is named on stderr as skipped
    part = partition.read(stem + ".partition")
    sealed = part.locate((2.0, -2.0, 1.6))
    assert "skipped" in err and f"cells {sealed})" in err
    eyes, gazes = frames(walk)
    for door in DOORS:
        assert np.linalg.norm(eyes - (door, 2.0, 1.6), axis=1).min() < 0.025, door
    np.testing.assert_allclose(eyes[:, 2], 1.6, atol=1e-9)
    assert_in_free_space(opaque_scene(stem), eyes)
    assert_walks_like_a_person(walk, eyes, gazes, 1.0)


# ---------------------------------------------------------------- the office

@pytest.mark.slow
def test_office_tour_takes_the_stairs_to_every_room(sample_chain):
    stem = sample_chain("office", "cell")
    part, cf = partition.read(stem + ".partition"), cell.read(stem + ".cell")
    pf = poly.read(stem + ".poly")
    opaque = opaque_mask(pf, sc.read(stem + ".sc"))
    result = tour.plan(part, cf, pf, opaque)
    assert len(result.rooms) > 60 and not result.skipped
    assert sorted(result.order) == list(range(len(result.rooms)))
    # Stops on all three storeys (144 in apart), every key joined to the next in free space
    storeys = {math.floor(r.stop[2] / 144.0) for r in result.rooms}
    assert storeys == {0, 1, 2}
    eyes = np.array([e.eye for e in result.events if isinstance(e, path.Key)])
    assert_in_free_space(RayScene.from_polygons(
        (p.id, p.vertices) for p, o in zip(pf.polygons, opaque) if o), eyes)
