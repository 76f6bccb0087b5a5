"""Occluder fusion reads its covers to the conservative search's allowance.

The bound: with the model's size 1 and the allowance `noise` = 4e-10 (4
NOISE), a shadow or a hull of crossings moved by a rounding error (1e-14,
as a turn of the model leaves it) gets the same answer as unmoved, in the
three places where a cover's edge meets an enclosure's edge exactly:

- how far a cover reaches around a polygon's shadow (`_cover_margin`): a
  shadow ending at the cover's edge is covered, with margin 0 (to rounding), whichever
  side of the edge rounding puts it; the margin is the distance from the
  shadow to the cover's edge (known answers), and a shadow 1e-6 past the
  edge is not covered;
- which of two occluder planes with the same margin up to rounding bounds
  an enclosure (`_enclosure`): the nearer, however rounding orders the
  margins;
- whether lines from a window that graze the edge of an open face of an
  enclosure enter it (`_enclosed`): they do, toward inclusion, on either
  side of the edge.

The office turned 30 degrees, where these three decided 2 of 875 cells, is
tests/test_partition_frame.py::test_office_turned_30_degrees_gets_the_same_cells_and_pvs.
"""
from __future__ import annotations

import numpy as np
import pytest

from walklib.visibility import pvs

NOISE = 4e-10          # 4 NOISE of a model of size 1
ROUNDING = 1e-14       # what a turn leaves on coordinates of a model of size 1
JITTER = (-ROUNDING, 0.0, ROUNDING)


def planes(*specs) -> tuple:
    """Occluder planes as `occluder_grids` packs them: each spec is (axis,
    offset, u lines, v lines, covered (len(u) - 1, len(v) - 1) bool)."""
    axes, offsets, us, vs, sums = [], [], [], [], []
    for axis, offset, gu, gv, covered in specs:
        table = np.zeros((len(gu), len(gv)), dtype=np.int64)
        table[1:, 1:] = np.asarray(covered, dtype=np.int64).cumsum(axis=0).cumsum(axis=1)
        axes.append(axis)
        offsets.append(offset)
        us.append(np.asarray(gu, dtype=np.float64))
        vs.append(np.asarray(gv, dtype=np.float64))
        sums.append(table.ravel())

    def packed(parts, dtype=np.float64):
        start = np.cumsum([0] + [len(x) for x in parts]).astype(np.int64)
        return start, np.concatenate(parts).astype(dtype)

    (us_start, us_flat), (vs_start, vs_flat) = packed(us), packed(vs)
    sums_start, sums_flat = packed(sums, np.int64)
    return (np.array(axes, dtype=np.int64), np.array(offsets, dtype=np.float64),
            us_start, us_flat, vs_start, vs_flat, sums_start, sums_flat)


def margin(grids, q, box, reach=1.0):
    return pvs._cover_margin(q, *box, *grids[2:8], reach, NOISE)


def test_cover_margin_known_answers_and_edges():
    whole = planes((2, 0.5, [0.0, 1.0], [0.0, 1.0], [[True]]))
    # The distance to the nearest edge of the cover
    assert margin(whole, 0, (0.3, 0.6, 0.4, 0.5)) == pytest.approx(0.3, abs=1e-15)
    # An L-shaped cover: the missing quarter stops the growth at 0.3, the
    # cover's own edge at 0.1
    ell = planes((2, 0.5, [0.0, 0.5, 1.0], [0.0, 0.5, 1.0], [[True, True], [True, False]]))
    assert margin(ell, 0, (0.1, 0.2, 0.15, 0.2)) == pytest.approx(0.1, abs=1e-15)
    assert margin(ell, 0, (0.35, 0.4, 0.35, 0.4)) == pytest.approx(0.1, abs=1e-15)
    # A shadow ending at the cover's edge: covered, margin 0, on either side
    for j in JITTER:
        assert margin(whole, 0, (0.2, 1.0 + j, 0.2, 0.8)) == pytest.approx(0.0, abs=1e-13)
        assert margin(whole, 0, (0.0 + j, 0.5, 0.5, 0.5)) == pytest.approx(0.0, abs=1e-13)
        assert margin(whole, 0, (0.3, 0.6 + j, 0.4, 0.5)) == pytest.approx(0.3, abs=1e-13)
    # Past the edge by far more than the allowance: not covered
    assert margin(whole, 0, (0.2, 1.0 + 1e-6, 0.2, 0.8)) == -1.0
    assert margin(ell, 0, (0.6, 0.7, 0.6, 0.7)) == -1.0


@pytest.mark.parametrize("j", JITTER)
def test_equal_margins_choose_the_nearer_plane(j):
    """A desk top (z = 0.5, x 3..3.5, y 0.25..0.75) in a cell x 0..4 with two
    panels below it in x (x = 1, x = 2) whose covers both span y, z 0..1:
    both reach 0.25 around its shadow (a step of a bisection over the cell's
    size, where rounding would split them); rounding on the nearer one's
    cover does not make the farther one the enclosure's face."""
    grids = planes((0, 1.0, [0.0, 1.0], [0.0, 1.0], [[True]]),
                   (0, 2.0, [0.0 + j, 1.0 - j], [0.0, 1.0], [[True]]))
    desk = np.array([[3.0, 0.25, 0.5], [3.5, 0.25, 0.5], [3.5, 0.75, 0.5], [3.0, 0.75, 0.5]])
    box = np.array([[0.0, 0.0, 0.0], [4.0, 1.0, 1.0]])
    lo, hi, qlo, qhi = pvs._enclosure(desk, 0, 4, box, *grids, NOISE)
    assert qlo[0] == 1 and lo[0] == 2.0
    assert qhi.tolist() == [-1, -1, -1] and qlo[1:].tolist() == [-1, -1]


@pytest.mark.parametrize("j", JITTER)
def test_lines_grazing_an_open_face_enter_it(j):
    """The enclosure x, y, z 0..1, open above (z = 1, no cover), its face
    x = 1 covered; a floor tile (z = 0, x 0..0.5) seen from a window at z = 2,
    x 2..2.2: the line from the window's edge x = 2 to the tile's edge x = 0
    crosses z = 1 exactly at the open face's edge x = 1, so lines enter the
    box there (grazing the cover) and the tile is not hidden, whichever side
    of the edge rounding puts the crossing."""
    grids = planes((0, 1.0, [0.0, 1.0], [0.0, 1.0], [[True]]))
    tile = np.array([[0.0, 0.3, 0.0], [0.5, 0.3, 0.0], [0.5, 0.7, 0.0], [0.0, 0.7, 0.0]])
    window = np.array([[2.0 + 2 * j, 0.4, 2.0], [2.2, 0.4, 2.0], [2.2, 0.6, 2.0],
                       [2.0 + 2 * j, 0.6, 2.0]])
    lo, hi = np.zeros(3), np.ones(3)
    qlo, qhi = np.full(3, -1, dtype=np.int64), np.array([0, -1, -1], dtype=np.int64)
    assert not pvs._enclosed(tile, 0, 4, window, lo, hi, qlo, qhi, *grids[2:8], NOISE)
    # A window from which every line crosses z = 1 beyond x = 1 (by far more
    # than the allowance) sees the tile only through the covered face
    far = window + np.array([0.1, 0.0, 0.0])
    assert pvs._enclosed(tile, 0, 4, far, lo, hi, qlo, qhi, *grids[2:8], NOISE)
