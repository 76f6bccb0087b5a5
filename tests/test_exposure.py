"""render's exposure: metered from the scene by default, smoothed along the path, or fixed.

The scene is one closed box room, every face one coarse polygon of one
uniform colour in one circuit: its frames show that colour wherever a
surface is seen, so the metered exposure is known exactly. The path walks
through it and turns, and may change the circuit's level.
"""
from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest

from formats import display, path
from stages import render
from walklib.display import viewer
from walklib.display.viewer import Settings, Viewer, render_walk, to_srgb8

ROOM = np.array([4.0, 3.0, 2.5])
SMALL = Settings(width=32, height=24)


def box_display(colour: float) -> display.DisplayFile:
    """The box room 0..ROOM, its six faces inward, grey `colour` (lm/m^2) at every vertex."""
    x, y, z = ROOM
    c = [np.array(p, float) for p in
         [(0, 0, 0), (x, 0, 0), (x, y, 0), (0, y, 0), (0, 0, z), (x, 0, z), (x, y, z), (0, y, z)]]
    quads = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (2, 6, 7, 3), (0, 3, 7, 4), (1, 5, 6, 2)]
    vertices = np.array([c[i] for q in quads for i in q], np.float32)
    n = len(quads)
    return display.DisplayFile(
        "m", "full", [{"id": 0, "name": "C01", "level": 1.0}],
        np.array([[0, 0, 0], ROOM], float), vertices,
        np.arange(0, 4 * n + 1, 4, dtype=np.uint32), np.arange(4 * n, dtype=np.uint32),
        np.array([[-1, -1, 0, 0]] * n, np.int32), np.array([[j, 0] for j in range(n)], np.uint32),
        np.array([0, n], np.uint32), np.arange(n, dtype=np.uint32),
        np.array([[[0, 0, 0], ROOM]], float), np.array([[-1, 0, -1]], np.int32),
        np.zeros(1), colors=np.full((len(vertices), 1, 3), colour, np.float32))


def walk(levels=(), duration: float = 2.0, fps: float = 10.0) -> path.Path:
    """Across the room, turning from the far wall to a corner."""
    events = [path.Key(0.0, np.array([0.5, 0.5, 1.6]), 60.0, look_at=np.array([4.0, 2.0, 1.2])),
              path.Key(duration, np.array([3.0, 2.0, 1.6]), 70.0,
                       look_at=np.array([0.0, 3.0, 0.5]))] + list(levels)
    events.sort(key=lambda e: e.t)
    return path.Path("m", "walk", fps, events, [])


def frames_of(df: display.DisplayFile, walk_path: path.Path, settings: Settings = SMALL,
              frames=None) -> list[tuple[np.ndarray, float]]:
    """(PNG pixels (h, w, 3) uint8, exposure) of every frame drawn."""
    view = Viewer(df, settings)
    return [(to_srgb8(f.image, f.exposure, view.white), f.exposure)
            for f in render_walk(df, walk_path, settings, frames=frames, viewer=view)]


# The grey a surface of the log-average luminance is shown at: sRGB of the key value
MID_GREY = round(255 * (1.055 * (viewer.KEY / (1 + viewer.FLOOR)) ** (1 / 2.4) - 0.055))


@pytest.mark.parametrize("dim, bright, same_bytes", [
    # the same room at a tenth of its light and at ten times as much (the white
    # level with it): the very same pictures
    ((box_display(0.5), ()), (box_display(5e3), ()), True),
    # one room, its lights dimmed to 2% along the whole path, or full (a light-coloured
    # flat preview: reflectance 0.8 everywhere, the white level 0.8): the meter's
    # epsilon (a thousandth of the white level) lets them differ by a level
    ((box_display(0.8), [path.Levels(0.0, {"C01": 0.02})]), (box_display(0.8), ()), False),
])
def test_auto_exposure_brings_a_dim_and_a_bright_scene_to_the_same_mid_grey(dim, bright,
                                                                             same_bytes):
    shown = []
    for df, levels in (dim, bright):
        pixels = np.array([p for p, _ in frames_of(df, walk(levels))])
        assert (pixels.max(axis=3) > 0).mean() > 0.99
        assert np.all(np.abs(pixels.astype(int) - MID_GREY) <= 1)
        shown.append(pixels)
    assert np.array_equal(shown[0], shown[1]) == same_bytes


def test_the_white_level_exposure_shows_a_uniform_room_all_white_and_a_dimmed_one_dark():
    """What auto exposure fixes: at --exposure 0 the bright room is 100% white."""
    df = box_display(0.8)
    bright = frames_of(df, walk(), Settings(32, 24, exposure=0.0))
    dimmed = frames_of(df, walk([path.Levels(0.0, {"C01": 0.02})]), Settings(32, 24, exposure=0.0))
    assert all(np.all(p == 255) for p, _ in bright)
    assert all(np.all(p < 0.2 * 255) for p, _ in dimmed)


def test_smoothed_exposure_changes_by_a_bounded_step_and_settles_on_the_reading():
    """The lights drop to 1% at t = 1 s: the reading jumps log2(100) stops at once;
    the exposure follows by at most a share a = 1 - exp(-dt / ADAPT_S) of it a frame."""
    fps, drop = 30.0, 0.01
    levels = [path.Levels(1.0, {"C01": drop}, 0.0)]
    shown = frames_of(box_display(100.0), walk(levels, duration=8.0, fps=fps))
    ev = np.array([e for _, e in shown])
    steps = np.abs(np.diff(ev))
    alpha = 1.0 - np.exp(-1.0 / (fps * viewer.ADAPT_S))
    jump = -np.log2(drop)
    assert steps.max() <= alpha * jump + 2e-4
    assert steps.max() <= alpha * (viewer.EV_RANGE[1] - viewer.EV_RANGE[0])
    before, after = ev[int(fps) - 1], ev[-1]
    # Settled 7 s later, on the reading (the meter's epsilon aside)
    assert after - before == pytest.approx(jump - np.log2(1 + viewer.FLOOR / drop), abs=0.01)
    assert ev[int(fps) + 1] - before < 0.1 * jump                 # no jump at the change


def test_a_frame_range_gets_the_exposure_of_the_whole_run():
    levels = [path.Levels(0.5, {"C01": 0.1}, 0.0)]
    df, walk_path = box_display(10.0), walk(levels)
    whole = frames_of(df, walk_path)
    cut = 9
    part = frames_of(df, walk_path, frames=(cut, None))
    assert [e for _, e in part] == [e for _, e in whole[cut:]]
    assert all(np.array_equal(a, b) for (a, _), (b, _) in zip(part, whole[cut:]))


def test_a_view_with_no_surface_keeps_the_exposure():
    meter = viewer.metered_exposure
    image = np.ones((4, 4, 3), np.float32)
    assert meter(image, np.zeros((4, 4), bool), 1.0) is None
    # Black surfaces do not brighten it without bound
    assert meter(0 * image, np.ones((4, 4), bool), 1.0) == viewer.EV_RANGE[1]
    # Outside the room looking away from it, then turning to it: the exposure
    # stays at the white level's until the room comes into view, then adapts
    eye = np.array([8.0, 1.5, 1.2])
    away = path.Path("m", "away", 10.0, [
        path.Key(0.0, eye, 60.0, look_at=np.array([20.0, 1.5, 1.2])),
        path.Key(1.0, eye, 60.0, look_at=np.array([20.0, 1.5, 1.2])),
        path.Key(2.0, eye, 60.0, look_at=np.array([0.0, 1.5, 1.2])),
        path.Key(5.0, eye, 60.0, look_at=np.array([0.0, 1.5, 1.2]))], [])
    exposures = [e for _, e in frames_of(box_display(3.0), away,
                                         Settings(32, 24, cull_back=False))]
    assert exposures[:11] == [0.0] * 11
    assert exposures[-1] == pytest.approx(np.log2(viewer.KEY / (1 + viewer.FLOOR)), abs=0.2)
    alpha = 1.0 - np.exp(-0.1 / viewer.ADAPT_S)
    assert np.abs(np.diff(exposures)).max() <= alpha * (viewer.EV_RANGE[1] - viewer.EV_RANGE[0])


# ---------------------------------------------------------------- the stage

def _inputs(tmp_path):
    """The box room and a walk of 1 s at 6 frames a second, its lights dimmed at 0.5 s."""
    dpath, ppath = tmp_path / "box.display", tmp_path / "walk.path"
    dpath.write_bytes(display.dumps(box_display(20.0)))
    ppath.write_bytes(path.dumps(walk([path.Levels(0.5, {"C01": 0.25}, 0.0)], duration=1.0,
                                      fps=6.0)))
    return str(dpath), str(ppath)


def _run(tmp_path, name, *options) -> tuple[dict, list[dict]]:
    dpath, ppath = _inputs(tmp_path)
    out, log = tmp_path / name, tmp_path / f"{name}.log"
    assert render.main([dpath, ppath, "-o", str(out), "--size", "24x16", "--log", str(log),
                        "-q", *options]) == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    return {p.name: p.read_bytes() for p in sorted(out.iterdir())}, records


def test_a_fixed_exposure_gives_the_white_level_bytes(tmp_path):
    """--exposure EV draws min(c 2^EV / W, 1) through the sRGB curve, as before."""
    dpath, ppath = _inputs(tmp_path)
    df, walk_path = display.read(open(dpath, "rb").read()), path.read(open(ppath, "rb").read())
    settings = Settings(24, 16)
    view = Viewer(df, settings)
    linear = [f.image for f in render_walk(df, walk_path, settings, viewer=view)]
    for ev in ("0", "1.5"):
        files, records = _run(tmp_path, f"fixed{ev}", "--exposure", ev)
        assert [r["exposure"] for r in records] == [float(ev)] * len(linear)
        for (name, data), image in zip(files.items(), linear):
            got = oiio.ImageBuf(str(tmp_path / f"fixed{ev}" / name)).get_pixels(oiio.UINT8)
            assert np.array_equal(got, to_srgb8(image, float(ev), view.white)), name


def test_auto_is_the_default_and_its_logged_exposure_draws_the_same_frame(tmp_path):
    files, records = _run(tmp_path, "auto")
    assert files == _run(tmp_path, "auto2", "--exposure", "auto")[0]
    exposures = [r["exposure"] for r in records]
    assert len(set(exposures)) > 1            # the lights change at 0.5 s
    for frame, ev in enumerate(exposures):
        fixed, _ = _run(tmp_path, f"at{frame}", "--exposure", repr(ev),
                        "--frames", f"{frame}:{frame + 1}")
        name = f"walk.{frame:04d}.png"
        assert fixed[name] == files[name]


@pytest.mark.parametrize("value", ["bright", "nan", ""])
def test_a_bad_exposure_is_a_usage_error(tmp_path, capsys, value):
    dpath, ppath = _inputs(tmp_path)
    with pytest.raises(SystemExit) as exc:
        render.main([dpath, ppath, "-o", str(tmp_path / "f"), "--exposure", value])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--exposure" in err and len(err.strip().splitlines()) == 1


def test_the_meter_keeps_saturated_colours_from_clipping():
    """A view of pure-red surfaces has a low luminance for its red channel: metered
    on luminance alone it would clip red everywhere. The meter lowers the exposure
    until at most viewer.HIGHLIGHTS of the pixels clip, and leaves grey views be."""
    rng = np.random.default_rng(7)
    covered = np.ones((24, 32), dtype=bool)
    white = 100.0
    red = np.zeros((24, 32, 3))
    red[..., 0] = rng.uniform(20.0, 40.0, size=(24, 32))
    ev = viewer.metered_exposure(red, covered, white)
    luminance_only = np.log2(viewer.KEY / np.exp(np.mean(np.log(
        red[covered] @ viewer.LUMINANCE_RGB / white + viewer.FLOOR))))
    assert ev < luminance_only
    clipped = (red[..., 0] * 2.0 ** ev / white > 1.0 + 1e-9).mean()
    assert clipped <= viewer.HIGHLIGHTS
    # Scale-free: ten times the light meters the same picture
    assert viewer.metered_exposure(10 * red, covered, 10 * white) == pytest.approx(ev)
    # A grey view is metered on its log-average luminance, as before
    grey = np.repeat(red[..., :1], 3, axis=2)
    want = np.log2(viewer.KEY / np.exp(np.mean(np.log(grey[covered] @ viewer.LUMINANCE_RGB
                                                      / white + viewer.FLOOR))))
    assert viewer.metered_exposure(grey, covered, white) == pytest.approx(want)
