"""The model-space subdivision: metrics, the paper's three-room result, hard cases.

Models are hand-made from axis-aligned rectangles (walls, floors, doors)
whose metrics are known, plus the three-room and office samples built from
their generators through dxf2poly and dxf2sc.
"""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from formats import partition, poly, sc
from samples.office import generate as office_generate
from samples.threeroom import generate as threeroom_generate
from stages import dxf2poly, dxf2sc
from stages import partition as partition_stage
from walklib.geom import planeunion
from walklib.visibility import subdivide

EXACT = subdivide.Limits(max_depth=32, min_cell_size=0.0, max_polygons=0)


# ---------------------------------------------------------------- building blocks

def rect(axis, offset, u0, v0, u1, v1):
    """(4, 3) vertices of a rectangle on the plane `axis = offset`, spanning
    [u0, u1] x [v0, v1] on the plane's two other axes (x < y < z)."""
    u, v = planeunion.PLANE_AXES[axis]
    out = np.zeros((4, 3))
    out[:, axis] = offset
    out[:, u] = [u0, u1, u1, u0]
    out[:, v] = [v0, v0, v1, v1]
    return out


def wall_with_door(axis, offset, u0, u1, height, door_u0, door_u1, door_height):
    """A wall on `axis = offset` from u0 to u1 (the other in-plane axis is z),
    with a doorway: three rectangles (left, lintel, right)."""
    return [rect(axis, offset, u0, 0, door_u0, height),
            rect(axis, offset, door_u0, door_height, door_u1, height),
            rect(axis, offset, door_u1, 0, u1, height)]


def two_room_model():
    """A 7 x 4 x 3 box split by a wall at x = 3 with a doorway, and the east
    room split again by a wall at y = 2.5 with a doorway; floor, ceiling and
    outer walls are cut at the inner walls so neither plane cuts a polygon."""
    polys = [rect(2, 0, 0, 0, 3, 4), rect(2, 0, 3, 0, 7, 2.5), rect(2, 0, 3, 2.5, 7, 4),
             rect(2, 3, 0, 0, 3, 4), rect(2, 3, 3, 0, 7, 2.5), rect(2, 3, 3, 2.5, 7, 4),
             rect(0, 0, 0, 0, 4, 3), rect(0, 7, 0, 0, 2.5, 3), rect(0, 7, 2.5, 0, 4, 3),
             rect(1, 0, 0, 0, 3, 3), rect(1, 0, 3, 0, 7, 3),
             rect(1, 4, 0, 0, 3, 3), rect(1, 4, 3, 0, 7, 3)]
    polys += wall_with_door(0, 3, 0, 4, 3, 1.2, 2.1, 2.1)
    polys += wall_with_door(1, 2.5, 3, 7, 3, 5.0, 5.9, 2.1)
    # A table in the west room
    polys += [rect(2, 0.8, 0.5, 0.5, 1.7, 1.3)]
    return polys


def poly_file(polygons, units="m", surfaces=None) -> poly.PolyFile:
    out = []
    for i, v in enumerate(polygons):
        n = np.cross(v[1] - v[0], v[2] - v[0])
        out.append(poly.Polygon(i, surfaces[i] if surfaces else "A-WALL", v,
                                n / np.linalg.norm(n)))
    return poly.PolyFile(units, out)


# ---------------------------------------------------------------- plane union

def test_cross_section_unions_overlaps_and_clips_to_the_cell():
    # Two overlapping wall pieces on y = 1 and one half outside the cell
    box = np.array([[0.0, 0.0, 0.0], [4.0, 2.0, 2.0]])
    pieces = [rect(1, 1, 0, 0, 2, 2), rect(1, 1, 1, 0, 3, 2), rect(1, 1, 3.5, 1, 6, 2)]
    geometry = planeunion.cross_section(pieces, 1, 1.0, box)
    assert geometry.area == pytest.approx(6.0 + 0.5)
    assert planeunion.coverage(pieces, 1, 1.0, box) == pytest.approx(6.5 / 8.0)
    # Polygons off the plane are ignored; a flat cross-section covers nothing
    assert planeunion.coverage([rect(1, 1.5, 0, 0, 4, 2)], 1, 1.0, box) == 0.0
    flat = np.array([[0.0, 0.0, 0.0], [4.0, 2.0, 0.0]])
    assert planeunion.coverage(pieces, 1, 1.0, flat) == 0.0


def test_flat_shape_of_a_bow_tie_is_made_valid():
    bow = np.array([[0.0, 0, 0], [2, 2, 0], [2, 0, 0], [0, 2, 0]])
    shape = planeunion.flat_shape(bow, 2)
    assert shape.is_valid and shape.area == pytest.approx(2.0)
    assert isinstance(planeunion.rectangle(np.array([[0.0, 0, 0], [1, 2, 3]]), 0),
                      shapely.Polygon)


# ---------------------------------------------------------------- the metrics

def test_metrics_of_a_half_wall_are_the_documented_fractions():
    # Box 4 x 2 x 2; a wall at x = 1 covering the lower half of the cross-section
    polys = [rect(2, 0, 0, 0, 4, 2),           # floor: cut by x = 1
             rect(0, 1, 0, 0, 2, 1),           # the half wall: on the plane
             rect(2, 1.5, 0.2, 0.2, 0.8, 0.8),  # below
             rect(2, 1.5, 2.0, 0.2, 3.0, 0.8),  # above
             rect(2, 1.5, 3.0, 0.2, 3.5, 0.8),  # above
             rect(0, 0, 0, 0, 2, 2), rect(0, 4, 0, 0, 2, 2)]  # end walls: one each side
    model = subdivide.Model(polys, np.ones(len(polys), bool))
    scores = {(p.axis, p.offset): p for p in subdivide.score_planes(
        model, np.arange(len(polys)), model.bounds)}
    plane = scores[(0, 1.0)]
    assert plane.occlusion == pytest.approx(0.5)
    assert plane.balance == pytest.approx(1 - abs(2 - 3) / 5)
    assert plane.split == pytest.approx(1 - 1 / 6)
    assert plane.priority == pytest.approx(0.5 * 0.5 + 0.3 * 0.8 + 0.2 * (5 / 6))
    # The floor and ceiling planes lie on the box: never candidates
    assert all(not (axis == 2 and offset in (0.0, 2.0)) for axis, offset in scores)


def test_glass_counts_for_balance_but_never_occludes():
    polys = [rect(0, 1, 0, 0, 2, 2), rect(0, 0, 0, 0, 2, 2), rect(0, 2, 0, 0, 2, 2)]
    for opaque, occlusion in (([True] * 3, 1.0), ([False, True, True], 0.0)):
        model = subdivide.Model(polys, opaque)
        [plane] = subdivide.score_planes(model, np.arange(3), model.bounds)
        assert plane.occlusion == occlusion and plane.balance == 1.0 and plane.split == 1.0


def test_coplanar_overlaps_and_a_door_over_its_wall_count_once():
    # A whole wall with a door face drawn over it and a duplicate piece
    polys = [rect(0, 1, 0, 0, 2, 2), rect(0, 1, 0.5, 0, 1.2, 1.8), rect(0, 1, 0, 0, 1, 2),
             rect(0, 0, 0, 0, 2, 2), rect(0, 2, 0, 0, 2, 2)]
    model = subdivide.Model(polys, np.ones(5, bool))
    [plane] = subdivide.score_planes(model, np.arange(5), model.bounds)
    assert plane.occlusion == 1.0
    # The door's plane is the wall's plane: one candidate, all three lie in it
    assert plane.balance == 1.0 and plane.split == 1.0


def test_walls_a_rounding_error_off_their_plane_are_one_plane():
    polys = [rect(0, 1.0, 0, 0, 1, 2), rect(0, 1.0 + 1e-12, 1, 0, 2, 2),
             rect(0, 0, 0, 0, 2, 2), rect(0, 2, 0, 0, 2, 2)]
    model = subdivide.Model(polys, np.ones(4, bool))
    [plane] = subdivide.score_planes(model, np.arange(4), model.bounds)
    assert plane.occlusion == pytest.approx(1.0)


# ---------------------------------------------------------------- the paper's three rooms

@pytest.fixture(scope="module")
def threeroom(tmp_path_factory):
    out = tmp_path_factory.mktemp("threeroom")
    threeroom_generate.generate(str(out))
    base = str(out / "threeroom")
    assert dxf2poly.main(["-q", "--map", base + ".scmap", base + ".dxf",
                          "-o", base + ".poly"]) == 0
    assert dxf2sc.main(["-q", "--map", base + ".scmap", base + ".dxf", base + ".poly",
                        "-o", base + ".sc"]) == 0
    return base


def test_threeroom_splits_at_y1_then_x1_and_each_room_is_a_cell(threeroom, capsys):
    assert partition_stage.main(["--sc", threeroom + ".sc", threeroom + ".poly",
                                 "-o", threeroom + ".partition"]) == 0
    err = capsys.readouterr().err
    assert "partition: 3 cells, depth 2" in err
    part = partition.read(threeroom + ".partition")
    root = part.nodes[0]
    assert (root.split.axis, root.split.offset) == (1, 1.0)
    north = part.nodes[root.children[1]]
    assert (north.split.axis, north.split.offset) == (0, 1.0)
    # The y = 1 wall with its doorway: 2 x 0.3 less 0.09 x 0.21, over 2 x 0.3
    assert root.split.occlusion == pytest.approx(1 - 0.09 * 0.21 / 0.6)
    assert root.split.split == 1.0 and north.split.split == 1.0
    # One cell per room, found by descent
    for room, (_, x0, y0, x1, y1) in threeroom_generate.ROOMS.items():
        cell = part.locate(((x0 + x1) / 2, (y0 + y1) / 2, 0.15))
        box = part.leaves()[cell].box
        assert np.allclose(box[:, :2], [[x0, y0], [x1, y1]]), room


# ---------------------------------------------------------------- hard cases

def test_polygons_on_a_splitting_plane_go_to_both_cells_and_cell_faces_are_not_candidates():
    tree = subdivide.subdivide(two_room_model(), limits=EXACT)
    root = tree.nodes[0]
    assert (root.split.axis, root.split.offset) == (0, 3.0)
    west, east = (tree.nodes[c] for c in root.children)
    # The x = 3 wall (3 pieces) lies on the face of both halves
    model = subdivide.Model(two_room_model(), np.ones(len(two_room_model()), bool))
    on_x3 = np.sum(model.on_plane[:, 0] == np.searchsorted(model.offsets[0], 3.0))
    assert on_x3 == 3
    # West: floor, ceiling, three outer walls, the table and the x = 3 wall's pieces
    assert west.is_leaf and west.polygons == 5 + 1 + 3
    # East is split at y = 2.5, which cuts one piece of the x = 3 wall on its face
    assert (east.split.axis, east.split.offset) == (1, 2.5)
    south, north = (tree.nodes[c] for c in east.children)
    assert south.polygons == 4 + 2 + 3 + 1 and north.polygons == 4 + 1 + 3
    assert tree.polygons_cut == 1
    # Neither cell is split again at the plane it lies on
    for node in tree.nodes:
        if not node.is_leaf:
            assert node.box[0][node.split.axis] < node.split.offset < node.box[1][node.split.axis]
    assert len(tree.leaves()) == 3


def test_thin_cells_between_close_walls_stay_consistent(tmp_path):
    gap = 1e-3
    polys = [rect(2, 0, 0, 0, 4, 2), rect(2, 2, 0, 0, 4, 2),
             rect(0, 0, 0, 0, 2, 2), rect(0, 4, 0, 0, 2, 2),
             rect(0, 2.0, 0, 0, 2, 2), rect(0, 2.0 + gap, 0, 0, 2, 2)]
    tree = subdivide.subdivide(polys, limits=EXACT)
    widths = sorted(float(n.box[1][0] - n.box[0][0]) for n in tree.leaves())
    assert widths[0] == pytest.approx(gap) and len(widths) == 3
    part = partition.Partition("m", tree.bounds, subdivide.Weights().record(), 0.55,
                               EXACT.record(), tree.nodes)
    back = partition.read(partition.dumps(part))
    thin = back.locate((2.0 + gap / 2, 1.0, 1.0))
    assert back.leaves()[thin].box[0][0] == 2.0
    # With a minimum cell size the sliver is not cut off
    coarse = subdivide.subdivide(polys, limits=subdivide.Limits(min_cell_size=0.01))
    assert len(coarse.leaves()) == 2


def test_translated_and_rotated_model_gives_the_same_cells():
    polys = two_room_model()
    base = subdivide.subdivide(polys, limits=EXACT)
    # Rotate 90 degrees about z and move 10^6 units away: (x, y) -> (t - y, t + x)
    t = 1e6
    moved = [np.column_stack([t - v[:, 1], t + v[:, 0], v[:, 2]]) for v in polys]
    tree = subdivide.subdivide(moved, limits=EXACT)
    expect = []
    for n in base.leaves():
        (x0, y0, z0), (x1, y1, z1) = n.box
        expect.append(((t - y1, t + x0, z0), (t - y0, t + x1, z1), n.polygons))
    got = [(tuple(n.box[0]), tuple(n.box[1]), n.polygons) for n in tree.leaves()]
    assert len(got) == len(expect) == 3
    for lo, hi, count in sorted(expect):
        match = [g for g in got if np.allclose(g[0], lo, rtol=0, atol=1e-6) and
                 np.allclose(g[1], hi, rtol=0, atol=1e-6)]
        assert len(match) == 1 and match[0][2] == count


def test_empty_and_single_polygon_models_are_one_cell(tmp_path, capsys):
    for polys in ([], [rect(2, 0, 0, 0, 3, 2)]):
        path = tmp_path / "m.poly"
        path.write_bytes(poly.dumps(poly_file(polys)))
        assert partition_stage.main([str(path)]) == 0
        captured = capsys.readouterr()
        part = partition.read(captured.out.encode())
        assert len(part.nodes) == 1 and part.leaves()[0].polygons == len(polys)
        assert "1 cells" in captured.err


def test_a_model_open_to_the_outside_still_partitions():
    # Two rooms side by side with no ceiling and no outer walls on two sides
    polys = [rect(2, 0, 0, 0, 2, 2), rect(2, 0, 2, 0, 4, 2),
             rect(1, 0, 0, 0, 4, 2), rect(0, 0, 0, 0, 2, 2)]
    polys += wall_with_door(0, 2, 0, 2, 2, 0.8, 1.2, 1.8)
    tree = subdivide.subdivide(polys, limits=EXACT)
    assert [(n.split.axis, n.split.offset) for n in tree.nodes if not n.is_leaf] == [(0, 2.0)]


# ---------------------------------------------------------------- seeded properties

def random_model(rng, n):
    """n axis-aligned rectangles on a coarse grid, so planes coincide often."""
    out = []
    for _ in range(n):
        axis = int(rng.integers(3))
        a, b = np.sort(rng.integers(0, 9, size=2))
        c, d = np.sort(rng.integers(0, 9, size=2))
        out.append(rect(axis, float(rng.integers(0, 9)), a, c, b + 1, d + 1))
    return out


def test_pruned_choice_equals_scoring_every_plane():
    rng = np.random.default_rng(7)
    for trial in range(40):
        polys = random_model(rng, int(rng.integers(2, 40)))
        opaque = rng.random(len(polys)) < 0.8
        model = subdivide.Model(polys, opaque)
        weights = subdivide.Weights(*rng.dirichlet([1, 1, 1]))
        idx = np.arange(len(polys))
        threshold = float(rng.uniform(0.0, 0.7))
        every = [p for p in subdivide.score_planes(model, idx, model.bounds, weights)
                 if p.priority > threshold]
        best = subdivide.best_plane(model, idx, model.bounds, weights, threshold)
        if not every:
            assert best is None, trial
            continue
        top = max(p.priority for p in every)
        plane_of = {(axis, float(model.offsets[axis][k])): k
                    for axis in range(3) for k in range(len(model.offsets[axis]))}
        expect = min((p for p in every if p.priority >= top - subdivide.TIE),
                     key=lambda p: model.tie_key(p.axis, plane_of[(p.axis, p.offset)]))
        assert best == expect, trial


def test_cells_tile_the_box_and_hold_the_polygons_that_reach_into_them():
    rng = np.random.default_rng(11)
    for trial in range(15):
        polys = random_model(rng, 30)
        tree = subdivide.subdivide(polys, threshold=0.3, limits=EXACT)
        part = partition.read(partition.dumps(partition.Partition(
            "m", tree.bounds, subdivide.Weights().record(), 0.3, EXACT.record(), tree.nodes)))
        leaves = part.leaves()
        volume = np.prod(part.bounds[1] - part.bounds[0])
        assert sum(np.prod(n.box[1] - n.box[0]) for n in leaves) == pytest.approx(volume)
        # Descent finds the leaf whose box holds the point
        for p in rng.uniform(part.bounds[0], part.bounds[1], size=(50, 3)):
            box = leaves[part.locate(p)].box
            assert np.all(box[0] <= p) and np.all(p <= box[1])
        # A leaf holds the polygons whose box reaches into it, or lies on its faces
        lo = np.array([v.min(axis=0) for v in polys])
        hi = np.array([v.max(axis=0) for v in polys])
        for n in leaves:
            inside = np.all(((lo < n.box[1]) & (hi > n.box[0])) |
                            ((lo == hi) & (lo >= n.box[0]) & (hi <= n.box[1])), axis=1)
            assert n.polygons == int(inside.sum()), trial


# ---------------------------------------------------------------- the stage

def test_stage_is_deterministic_and_writes_data_only_on_stdout(tmp_path, capsys):
    path = tmp_path / "two.poly"
    path.write_bytes(poly.dumps(poly_file(two_room_model())))
    outputs = []
    for _ in range(2):
        assert partition_stage.main(["--min-cell-size", "0", str(path)]) == 0
        captured = capsys.readouterr()
        outputs.append(captured.out)
        assert all(line.startswith("partition: ") for line in captured.err.splitlines())
    assert outputs[0] == outputs[1]
    part = partition.read(outputs[0].encode())
    assert part.limits["min_cell_size"] == 0.0 and part.counts == {"polygons_cut": 1}
    assert part.provenance[-1]["program"] == "partition"


def test_stage_reads_opacity_from_the_sc_and_rejects_unknown_surfaces(tmp_path, capsys):
    polys = two_room_model()
    names = ["A-GLAZ" if np.all(v[:, 0] == 3.0) else "A-WALL" for v in polys]
    path = tmp_path / "two.poly"
    path.write_bytes(poly.dumps(poly_file(polys, surfaces=names)))
    glass = sc.Surface("A-GLAZ", [0.1] * 3, [0.1] * 3, opaque=False, rule="default:A-GLAZ")
    wall = sc.Surface("A-WALL", [0.5] * 3, [0.5] * 3, rule="default:A-WALL")
    sc_path = tmp_path / "two.sc"
    sc_path.write_bytes(sc.dumps(sc.ScFile("m", [glass, wall])))
    assert partition_stage.main(["--min-cell-size", "0", "--sc", str(sc_path), str(path)]) == 0
    part = partition.read(capsys.readouterr().out.encode())
    assert all(not (n.split.axis == 0 and n.split.offset == 3.0)
               for n in part.nodes if not n.is_leaf)
    # A surface the .sc does not know: exit 1, one line, nothing on stdout
    sc_path.write_bytes(sc.dumps(sc.ScFile("m", [wall])))
    assert partition_stage.main(["--sc", str(sc_path), str(path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "'A-GLAZ'" in captured.err


def test_stage_rejects_a_file_that_is_not_a_poly(tmp_path, capsys):
    path = tmp_path / "bad.poly"
    path.write_bytes(b'{"format":"walkthrough.sc","version":"1.0"}\n')
    assert partition_stage.main([str(path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "bad.poly:1" in captured.err


# ---------------------------------------------------------------- the office sample

@pytest.mark.slow
def test_office_cells_are_rooms_and_corridor_segments(tmp_path):
    office_generate.generate(str(tmp_path))
    base = str(tmp_path / "office")
    assert dxf2poly.main(["-q", "--map", base + ".scmap", base + ".dxf",
                          "-o", base + ".poly"]) == 0
    assert dxf2sc.main(["-q", "--map", base + ".scmap", base + ".dxf", base + ".poly",
                        "-o", base + ".sc"]) == 0
    assert partition_stage.main(["-q", "--sc", base + ".sc", base + ".poly",
                                 "-o", base + ".partition"]) == 0
    part = partition.read(base + ".partition")
    leaves = part.leaves()
    assert 500 <= len(leaves) <= 1000
    for n in leaves:
        size = n.box[1] - n.box[0]
        # No cell spans two storeys (144 in floor to floor: the hollows of the
        # walls, which run up to the slab, are one storey high); no
        # room-height cell is more than two 12 ft bays
        assert size[2] <= 144.0
        if size[2] == 108.0:
            assert size[0] <= 2 * 150.0 and size[1] <= 260.0
    # The ground floor's offices and corridor segments are each one bay wide
    ground = [n for n in leaves if n.box[0][2] == 0.0 and n.box[1][2] == 108.0]
    assert sum(1 for n in ground if n.box[1][0] - n.box[0][0] <= 160.0) >= 20
