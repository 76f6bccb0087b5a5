"""Large .patch files without holding them twice: streamed writing and reading, the
patch areas of a whole file at once, the two halves' mean made in place."""
from __future__ import annotations

import os

import numpy as np
import pytest

from formats import jsonl, patch
from formats.area import polygon_area
from walklib import cli
from walklib.lighting import estimate, shoot
from walklib.lighting.patches import _mean_of_halves


def _polygons(seed: int = 3, degenerate: bool = False) -> list[patch.PatchPolygon]:
    """Random polygons of triangles and quads (and a two-vertex patch: degenerate), two
    circuits."""
    rng = np.random.default_rng(seed)
    out = []
    for pid in range(12):
        v = rng.normal(size=(7, 3)) * rng.uniform(0.1, 100.0)
        patches = [list(rng.choice(7, size=int(rng.choice([3, 4])), replace=False))
                   for _ in range(int(rng.integers(1, 6)))]
        if degenerate and pid == 5:
            patches.append([0, 1])
        rad = {s: rng.uniform(0, 50, (len(patches), 2, 3)) for s in patch.SIDES}
        vc = {s: rng.uniform(0, 50, (7, 2, 3)) for s in patch.SIDES}
        out.append(patch.PatchPolygon(pid, v, [[int(i) for i in p] for p in patches], rad, vc))
    return out


def _file(polygons) -> patch.PatchFile:
    return patch.PatchFile("m", 1, [{"id": 0, "name": "A"}, {"id": 1, "name": "B"}], 0.5,
                           ["front", "back"], polygons, [], {"shots": 1, "seed": 1,
                                                             "residual": [0.0, 0.0]})


def test_patch_areas_are_polygon_areas_to_the_last_bit():
    polygons = _polygons(degenerate=True)
    every = patch.patch_areas(polygons)
    expected = [polygon_area(pp.vertices[p]) for pp in polygons for p in pp.patches]
    assert every.tolist() == expected
    assert np.concatenate([pp.patch_areas() for pp in polygons]).tolist() == expected
    # A unit square and a right triangle of legs 2 and 3
    square = patch.PatchPolygon(0, np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]),
                                [[0, 1, 2, 3], [0, 1, 3]], {}, {})
    assert square.patch_areas().tolist() == [1.0, 0.5]
    assert patch.patch_areas([]).shape == (0,)


def test_dump_lines_are_dumps_and_write_output_streams_them(tmp_path):
    pf = _file(_polygons())
    whole = patch.dumps(pf)
    assert b"".join(patch.dump_lines(pf)) == whole
    target = tmp_path / "m.1.patch"
    cli.write_output(str(target), patch.dump_lines(pf))
    assert target.read_bytes() == whole
    assert patch.dumps(patch.read(str(target))) == whole


def test_a_failing_stream_leaves_the_old_file(tmp_path):
    target = tmp_path / "m.1.patch"
    target.write_bytes(b"old\n")

    def lines():
        yield b"first\n"
        raise ValueError("non-finite number in output")

    with pytest.raises(ValueError):
        cli.write_output(str(target), lines())
    assert target.read_bytes() == b"old\n"
    assert sorted(os.listdir(tmp_path)) == ["m.1.patch"]


@pytest.mark.parametrize("text", [b"{}", b"{}\n", b"{}\n1\n2", b"{}\n1\n2\n", b"{}\n\n1\n",
                                  b"{}\n1\n\n", b"\n", b"{}\n\n"])
def test_lines_after_the_header_are_those_split_gives(text):
    pieces = text.split(b"\n")
    if pieces and pieces[-1] == b"":
        pieces.pop()
    first = text.find(b"\n")
    assert list(jsonl._lines_after(text, first)) == pieces[1:]


def test_mean_of_halves_in_place_equals_the_mean():
    rng = np.random.default_rng(1)

    def half(ambient: bool):
        r = rng.uniform(0, 9, (2, 5, 3, 3))
        amb = rng.uniform(0, 1, r.shape) if ambient else None
        values = r + amb if ambient else r
        sol = shoot.Solution(r, rng.uniform(0, 1, r.shape), rng.uniform(0, 1, 3), 4, 100, 2,
                             {"history": [1]})
        return sol, values, amb, [rng.uniform(0, 9, (4, 2, 3, 3)) for _ in range(3)]

    for ambient in (True, False):
        a, b = half(ambient), half(ambient)
        expect = [0.5 * (a[0].radiosity + b[0].radiosity), 0.5 * (a[0].unshot + b[0].unshot),
                  0.5 * (a[1] + b[1]), [0.5 * (x + y) for x, y in zip(a[3], b[3])]]
        expect_amb = 0.5 * (a[2] + b[2]) if ambient else None
        noise = estimate.vertex_noise(a[3], b[3])
        assert all(np.array_equal(n, (shoot.luminance(x - y) / 2.0) ** 2)
                   for n, x, y in zip(noise, a[3], b[3]))
        solved = [a, b]
        sol, values, amb, colours = _mean_of_halves(solved)
        assert solved == []
        assert np.array_equal(sol.radiosity, expect[0]) and np.array_equal(sol.unshot, expect[1])
        assert np.array_equal(values, expect[2])
        assert all(np.array_equal(c, e) for c, e in zip(colours, expect[3]))
        assert (sol.shots, sol.rays, sol.rounds) == (8, 200, 4)
        if ambient:
            assert np.array_equal(amb, expect_amb)
        else:
            # The values are the radiosity itself: averaged once, not twice
            assert amb is None and values is sol.radiosity
