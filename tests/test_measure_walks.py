"""walklib.measure.walks: the pixel shares, the lighting choices and the contact sheet
that bench-walks reports, on frames and logs made here with known answers."""
from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest

from walklib.measure import walks


def write_png(name: str, pixels: np.ndarray) -> None:
    out = oiio.ImageOutput.create(name)
    out.open(name, oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, "uint8"))
    out.write_image(pixels)
    out.close()


def test_frame_shares_count_pixels_by_their_brightest_channel(tmp_path):
    # Frame 0: a quarter black (4 of 255 is under 2%), a quarter pure red (saturated
    # by its red channel alone), the rest mid grey; frame 1: all mid grey
    a = np.full((8, 8, 3), 128, np.uint8)
    a[:4, :4] = 4
    a[4:, 4:] = (255, 0, 0)
    write_png(str(tmp_path / "frame.0000.png"), a)
    write_png(str(tmp_path / "frame.0001.png"), np.full((8, 8, 3), 128, np.uint8))
    frames, black, saturated, shown = walks.frame_shares(str(tmp_path))
    assert frames == 2
    assert black == pytest.approx(0.25 / 2) and saturated == pytest.approx(0.25 / 2)
    assert shown == str(tmp_path / "frame.0000.png")
    # A folder with no frames has no shares
    frames, black, saturated, shown = walks.frame_shares(str(tmp_path / "none"))
    assert frames == 0 and np.isnan(black) and np.isnan(saturated) and shown is None


def test_frame_shares_spread_their_sample_over_the_path(tmp_path):
    for i in range(10):
        write_png(str(tmp_path / f"frame.{i:04d}.png"),
                  np.full((2, 2, 3), 0 if i < 5 else 128, np.uint8))
    frames, black, _, _ = walks.frame_shares(str(tmp_path), max_frames=4)
    # Frames 0, 3, 6 and 9: two of four are black
    assert frames == 10 and black == pytest.approx(0.5)


def test_lighting_choices_are_read_from_dxf2circuits_lines():
    log = "\n".join([
        "dxf2poly: 63 polygons written",
        "dxf2circuit: generated luminaires: on (--generate auto: the model has no fixtures)",
        "dxf2circuit: generated luminaires: 5 rooms (5 from zone layers), 32 luminaires",
        "dxf2circuit: daylight: off (auto: no transmitting polygon sees the sky)"])
    got = walks.choices(log)
    assert got == {"generated luminaires": "on (--generate auto: the model has no fixtures)",
                   "daylight": "off (auto: no transmitting polygon sees the sky)"}
    w = walks.Walk("m", 0, 1.0, 1.0, got, 2, walks.Counter({"point": 3, "sky": 1}))
    assert w.lighting().startswith("2 circuits (3 point, 1 sky); generated luminaires on")


def test_contact_sheet_shows_each_walk_with_frames(tmp_path):
    write_png(str(tmp_path / "f.png"), np.full((6, 8, 3), 200, np.uint8))
    shown = walks.Walk("a", 0, 1.0, 1.0, sample_frame=str(tmp_path / "f.png"))
    fig = walks.contact_sheet([shown, walks.Walk("b", 2, 1.0, 1.0)], columns=2)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["a"]
