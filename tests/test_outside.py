"""What render draws beyond the model: the daylight circuits' sky and ground.

A box room open at the top, lit by nothing but a uniform sky circuit: a view
up through the opening sees the sky at pi L = E_h (the uniform sky's
horizontal illuminance), scaled by the circuit's level; a view of the walls
is the walls; without --sky, or at level 0, the opening is black.
"""
from __future__ import annotations

import numpy as np

from formats import circuit, display, path
from stages import render
from walklib.display import camera, outside
from walklib.display.viewer import Settings, Viewer, render_walk

ROOM = np.array([4.0, 4.0, 3.0])
E_H = 10000.0
GROUND = 0.2


def open_box() -> display.DisplayFile:
    """The room 0..ROOM, its floor and four walls (no ceiling), grey 100 lm/m^2."""
    x, y, z = ROOM
    c = [np.array(p, float) for p in
         [(0, 0, 0), (x, 0, 0), (x, y, 0), (0, y, 0), (0, 0, z), (x, 0, z), (x, y, z), (0, y, z)]]
    quads = [(0, 1, 2, 3), (0, 4, 5, 1), (2, 6, 7, 3), (0, 3, 7, 4), (1, 5, 6, 2)]
    vertices = np.array([c[i] for q in quads for i in q], np.float32)
    n = len(quads)
    return display.DisplayFile(
        "m", "full", [{"id": 0, "name": "SKY", "level": 1.0}],
        np.array([[0, 0, 0], ROOM], float), vertices,
        np.arange(0, 4 * n + 1, 4, dtype=np.uint32), np.arange(4 * n, dtype=np.uint32),
        np.array([[-1, -1, 0, 0]] * n, np.int32), np.array([[j, 0] for j in range(n)], np.uint32),
        np.array([0, n], np.uint32), np.arange(n, dtype=np.uint32),
        np.array([[[0, 0, 0], ROOM]], float), np.array([[-1, 0, -1]], np.int32),
        np.zeros(1), colors=np.full((len(vertices), 1, 3), 100.0, np.float32))


def sky_circuit(name: str = "SKY") -> circuit.CircuitFile:
    sky = circuit.Emitter(0, 0, "sky", "SKY", "", 0.0, [1.0, 1.0, 1.0],
                          {"kind": "sky", "model": "uniform", "illuminance": E_H,
                           "ground": GROUND}, polygons=[0])
    return circuit.CircuitFile("m", [circuit.Circuit(0, name, "", 1.0)], [sky])


def look(target, levels=()) -> path.Path:
    eye = np.array([2.0, 2.0, 1.6])
    events = [path.Key(0.0, eye, 60.0, look_at=np.asarray(target, float)),
              path.Key(0.1, eye, 60.0, look_at=np.asarray(target, float))] + list(levels)
    events.sort(key=lambda e: e.t)
    return path.Path("m", "look", 10.0, events, [])


def first_frame(df, walk, sky) -> np.ndarray:
    settings = Settings(width=32, height=24, exposure=0.0)
    frame = next(render_walk(df, walk, settings, frames=(0, 1),
                             viewer=Viewer(df, settings, sky)))
    return frame.image


def test_view_directions_go_through_the_pixels():
    cam = camera.Camera.from_pose([0, 0, 0], [1, 0, 0], [0, 0, 1], 90.0, 64, 48, 0.1, 100.0)
    centre = outside.view_directions(cam, np.array([[23.5 - 0.5, 31.5 - 0.5]]), (0.5, 0.5))
    np.testing.assert_allclose(centre, [[1.0, 0.0, 0.0]], atol=1e-12)
    corners = outside.view_directions(cam, np.array([[0, 0], [47, 63]]))
    assert corners[0, 2] > 0 and corners[0, 1] > 0      # top left: up and to the left (+y)
    assert corners[1, 2] < 0 and corners[1, 1] < 0
    # They project back onto their pixels' centres
    far = cam.project(cam.eye + 10.0 * corners)
    np.testing.assert_allclose(far[:, :2], [[0.5, 0.5], [63.5, 47.5]], atol=1e-9)


def test_the_sky_is_seen_through_an_opening_at_its_circuits_level():
    df = open_box()
    sky = outside.Outside.of(sky_circuit(), df)
    assert sky is not None and len(sky.terms) == 1
    up = first_frame(df, look([2.0, 2.1, 10.0]), sky)
    # Looking up through the open top: every pixel is the uniform sky, pi L = E_h
    np.testing.assert_allclose(up, E_H, rtol=1e-5)
    # Without the sky, black
    np.testing.assert_array_equal(first_frame(df, look([2.0, 2.1, 10.0]), None), 0.0)
    # Dimmed to a quarter, a quarter of the sky
    quarter = first_frame(df, look([2.0, 2.1, 10.0], [path.Levels(0.0, {"SKY": 0.25})]), sky)
    np.testing.assert_allclose(quarter, 0.25 * E_H, rtol=1e-5)
    # The walls are the walls
    side = first_frame(df, look([10.0, 2.0, 1.0]), sky)
    walls = side[side < E_H / 2]
    assert walls.size > 0.3 * side.size
    np.testing.assert_allclose(walls, 100.0, rtol=1e-5)


def test_the_ground_is_below_the_horizon():
    sky = outside.Outside([(0, sky_circuit().emitters[0])])
    dirs = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, -0.8]])
    got = sky.colours(dirs, (1.0,))[:, 0]
    np.testing.assert_allclose(got, [E_H, E_H, GROUND * E_H], rtol=1e-9)
    np.testing.assert_array_equal(sky.colours(dirs, (0.0,)), 0.0)


def test_a_circuit_file_without_daylight_or_of_other_circuits_gives_none():
    df = open_box()
    assert outside.Outside.of(sky_circuit("OTHER"), df) is None
    electric = circuit.CircuitFile("m", [circuit.Circuit(0, "SKY", "", 1.0)], [])
    assert outside.Outside.of(electric, df) is None


def test_render_sky_option_reads_the_circuit_file(tmp_path, capsys):
    df = open_box()
    (tmp_path / "m.display").write_bytes(display.dumps(df))
    (tmp_path / "m.path").write_bytes(path.dumps(look([2.0, 2.1, 10.0])))
    (tmp_path / "m.circuit").write_bytes(circuit.dumps(sky_circuit()))
    argv = [str(tmp_path / "m.display"), str(tmp_path / "m.path"), "--size", "16x12",
            "--frames", "0:1", "-o", str(tmp_path / "f.%04d.png")]
    assert render.main(argv + ["--sky", str(tmp_path / "m.circuit")]) == 0
    assert "outside: the sky and ground of circuits SKY" in capsys.readouterr().err
    mm = circuit.CircuitFile("mm", [], [])
    (tmp_path / "mm.circuit").write_bytes(circuit.dumps(mm))
    assert render.main(argv + ["--sky", str(tmp_path / "mm.circuit")]) == 1
    assert "units 'mm' differ" in capsys.readouterr().err
