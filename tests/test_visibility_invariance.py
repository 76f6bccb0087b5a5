"""The conservative PVS is a function of the model, not of its frame.

Every test's bound: the same PVS, polygon for polygon, in every cell (or
every cell checked), after the model is turned by any angle, moved far from
the origin, scaled, or its coordinates perturbed by rounding-sized noise.
The conservative search allows 4 NOISE (4e-10 of the model's size) in
every comparison (walklib/visibility/pvs.py); perturbations a hundred times
smaller than NOISE must change nothing.

A model turned by an arbitrary angle is first brought back onto its own
axes (subdivide.model_axes), as the partition program does by default
(its frame, tests/test_partition_frame.py): the PVS can be the same only
in the model's own frame. Its coordinates there differ from the
unturned model's by rounding (1e-16 to 1e-14 of its size). The random
buildings come from tests/test_stability.py, and a second kind lines up
its doorways, so that sequences graze the planes of their jambs.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from formats import cell, partition, poly, sc
from stages import partition as partition_stage
from walklib.measure.hardcases import moved_partition, rotation
from walklib.visibility import cells, portals, pvs, subdivide
from test_stability import (PROPERTY, Building, Frame, IDENTITY, buildings, find,
                            pvs_by_box)

pytestmark = pytest.mark.stability


@st.composite
def aligned_buildings(draw) -> Building:
    """Rooms of two widths whose doorways share their jambs' fractions, so that
    jambs of doors in a row lie in one plane and portal sequences graze them."""
    nx, ny = draw(st.integers(2, 4)), draw(st.integers(1, 3))
    width = st.sampled_from([2.0, 3.0])
    xs = np.concatenate([[0.0], np.cumsum([draw(width) for _ in range(nx)])]).tolist()
    ys = np.concatenate([[0.0], np.cumsum([draw(width) for _ in range(ny)])]).tolist()
    door = st.sampled_from([None, (0.25, 0.5), (0.5, 0.75), (0.25, 0.75)])
    doors = {("x", i, j): draw(door) for i in range(1, nx) for j in range(ny)}
    doors.update({("y", i, j): draw(door) for j in range(1, ny) for i in range(nx)})
    return Building(xs, ys, 2.5, doors)


def moved(pf: poly.PolyFile, R: np.ndarray, offset=np.zeros(3)) -> poly.PolyFile:
    """The .poly under p -> R p + offset (R any 3 x 3 matrix)."""
    return poly.PolyFile(pf.units, [poly.Polygon(p.id, p.surface, p.vertices @ R.T + offset,
                                                 p.normal @ R.T / np.linalg.norm(p.normal @ R.T))
                                    for p in pf.polygons], pf.provenance)


def own_frame(pf: poly.PolyFile) -> tuple[poly.PolyFile, np.ndarray]:
    """The model in its own axes, and the signed permutation that takes the
    unturned model's frame to them (the axes are named nearest x, y, z)."""
    axes, _ = subdivide.model_axes([p.vertices for p in pf.polygons])
    return moved(pf, axes), axes


def random_turn(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


@PROPERTY
@given(st.one_of(buildings(), aligned_buildings()), st.integers(0, 2 ** 16))
def test_conservative_pvs_is_invariant_under_any_turn(b, seed):
    """Turned by a random rotation, brought back onto its own axes: the same PVS."""
    pf = b.polyfile()
    home = pvs_by_box(find(b.partition(), pf), IDENTITY)
    R = random_turn(seed)
    back, axes = own_frame(moved(pf, R))
    S = np.round(axes @ R)
    assert np.abs(axes @ R - S).max() < 1e-12            # its own axes, found to rounding
    frame = Frame(S, np.zeros(3))
    assert pvs_by_box(find(b.partition(frame), back), frame) == home


@PROPERTY
@given(aligned_buildings(), st.sampled_from([1e-3, 7.3, 1e4]))
def test_conservative_pvs_is_invariant_under_scale(b, scale):
    """Scaled about the origin (a change of units): the same PVS in every cell."""
    home = find(b.partition(), b.polyfile())
    big = Building([x * scale for x in b.xs], [y * scale for y in b.ys], b.height * scale,
                   b.doors)
    scaled = find(big.partition(), big.polyfile())
    assert [c.pvs for c in scaled.cells] == [c.pvs for c in home.cells]


@PROPERTY
@given(st.one_of(buildings(), aligned_buildings()), st.integers(0, 2 ** 16),
       st.sampled_from([np.zeros(3), np.array([1e6, -1e6, 1e6])]))
def test_conservative_pvs_tolerates_rounding(b, seed, offset):
    """Every vertex moved by up to 1e-12 of the model's size (a hundred times below
    NOISE), at the origin and 1e6 from it: the same PVS in every cell."""
    pf = b.polyfile(Frame(np.eye(3), offset))
    home = find(b.partition(Frame(np.eye(3), offset)), pf)
    rng = np.random.default_rng(seed)
    size = max(b.xs[-1], b.ys[-1], b.height)
    shaken = poly.PolyFile(pf.units, [
        poly.Polygon(p.id, p.surface,
                     p.vertices + rng.uniform(-1e-12, 1e-12, p.vertices.shape) * size, p.normal)
        for p in pf.polygons], pf.provenance)
    got = find(b.partition(Frame(np.eye(3), offset)), shaken)
    assert [c.pvs for c in got.cells] == [c.pvs for c in home.cells]


def test_model_axes_of_a_turned_building():
    """model_axes: the identity exactly for a model on the world's axes; for a turned
    one its axes to rounding, named nearest x, y, z, and the angle of the turn."""
    pf = Building([0.0, 2.0, 5.0], [0.0, 3.0], 2.5, {("x", 1, 0): (0.2, 0.6)}).polyfile()
    axes, angle = subdivide.model_axes([p.vertices for p in pf.polygons])
    assert angle == 0.0 and np.array_equal(axes, np.eye(3))
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    axes, angle = subdivide.model_axes([p.vertices @ R.T for p in pf.polygons])
    assert angle == pytest.approx(30.0, abs=1e-9)
    assert np.allclose(axes @ R, np.eye(3), atol=1e-12)


def test_partition_warns_of_a_turned_model(tmp_path, capsys):
    """partition names the turn of a model off the world's axes (and cuts it in its
    own), and says nothing of one on them."""
    pf = Building([0.0, 2.0, 5.0], [0.0, 3.0], 2.5, {("x", 1, 0): (0.2, 0.6)}).polyfile()
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    for name, model in (("square", pf), ("turned", moved(pf, R))):
        (tmp_path / f"{name}.poly").write_bytes(poly.dumps(model))
        assert partition_stage.main(["--trust-inputs", str(tmp_path / f"{name}.poly"),
                                     "-o", str(tmp_path / f"{name}.partition")]) == 0
        err = capsys.readouterr().err
        assert ("turned 30 degrees from x, y, z" in err) == (name == "turned")


def office_visibility(pf, part, opaque) -> pvs.Visibility:
    boxes = np.array([n.box for n in part.leaves()])
    return pvs.Visibility.build(portals.Geometry.build(boxes, pf.polygons, opaque))


# Cells of the office whose conservative PVS a quarter turn about y changed
# before the search was made independent of its frame (24 of the 269 that did)
OFFICE_CELLS = (104, 132, 170, 172, 179, 225, 253, 283, 285, 304, 395, 483, 485, 496, 609,
                639, 672, 684, 692, 708, 720, 727, 745, 859)


@pytest.mark.slow
def test_office_pvs_is_the_same_turned_and_far_away(sample_chain):
    """The office turned a quarter about y: the same PVS as the chain's .cell in cells
    whose PVS the turn used to change; turned by an arbitrary angle and moved 1e6 away
    then brought back onto its own axes: the same PVS without occluder fusion."""
    stem = sample_chain("office", "cell")
    pf, scf = poly.read(stem + ".poly"), sc.read(stem + ".sc")
    part, cf = partition.read(stem + ".partition"), cell.read(stem + ".cell")
    opaque = cells.opaque_mask(pf, scf)
    index_of = {int(i): k for k, i in enumerate(p.id for p in pf.polygons)}
    want = {c: [index_of[i] for i in cf.cells[c].pvs] for c in OFFICE_CELLS}
    R = rotation(1)
    quarter = office_visibility(moved(pf, R), moved_partition(part, R, np.zeros(3)), opaque)
    got = {c: pvs.conservative(quarter, c)[0].tolist() for c in OFFICE_CELLS}
    assert got == want
    # Turned by any angle, occluder fusion may still be decided by rounding where
    # a cover ends exactly at an enclosure's edge; the portal search and the
    # one-plane occluders are not
    turn, offset = random_turn(20), np.full(3, 1e6)
    back, axes = own_frame(moved(pf, turn, offset))
    S = np.round(axes @ turn)
    far = office_visibility(back, moved_partition(part, S, axes @ offset), opaque)
    home = office_visibility(pf, part, opaque)
    far.fusion = home.fusion = False
    for c in OFFICE_CELLS:
        assert pvs.conservative(far, c)[0].tolist() == pvs.conservative(home, c)[0].tolist()
