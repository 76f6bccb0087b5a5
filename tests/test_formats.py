"""Every format of the chain: round trips, byte determinism, rejection.

Each format gets a small hand-made instance (`BUILDERS`, `TEXT_EXAMPLES`, also
used by the fuzz and walkinfo tests); a registered format without one fails.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import orjson
import pytest

from formats import cell, display, jsonl, partition, patch, path, poly, registry

PROV = [{"program": "dxf2poly", "version": "0.1.0", "args": ["three-rooms.dxf"],
         "inputs": [{"path": "three-rooms.dxf", "sha256": "ab" * 32}]}]


# ---------------------------------------------------------------- small instances

def make_poly() -> poly.PolyFile:
    square = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], dtype=float)
    wall = np.array([[2, 0, 0], [2, 3, 0], [2, 3, 2.5], [2, 0, 2.5]], dtype=float)
    return poly.PolyFile("m", [
        poly.Polygon(0, "A-FLOR", square, np.array([0.0, 0.0, 1.0]),
                     {"handle": "2A", "type": "3DFACE", "layer": "A-FLOR"}),
        poly.Polygon(1, "A-WALL", wall, np.array([1.0, 0.0, 0.0]),
                     {"handle": "2B", "type": "3DFACE", "layer": "A-WALL",
                      "path": "3F", "block": "WALL"}),
    ], PROV)


def make_partition() -> partition.Partition:
    """Two splits: x = 2 cuts the box, then y = 1.5 cuts the part below x = 2."""
    box = np.array([[0, 0, 0], [4, 3, 2.5]], dtype=float)
    left, right = box.copy(), box.copy()
    left[1][0] = right[0][0] = 2.0
    front, back = left.copy(), left.copy()
    front[1][1] = back[0][1] = 1.5
    nodes = [
        partition.Node(0, 0, box, partition.Split(0, 2.0, 0.9, 1.0, 1.0, 0.5), (1, 4)),
        partition.Node(1, 1, left, partition.Split(1, 1.5, 0.4, 0.2, 0.9, 0.1), (2, 3)),
        partition.Node(2, 2, front, cell=0, polygons=2),
        partition.Node(3, 2, back, cell=1, polygons=1),
        partition.Node(4, 1, right, cell=2, polygons=2),
    ]
    return partition.Partition("m", box, {"occlusion": 0.5, "balance": 0.3, "split": 0.2},
                               0.25, {"max_depth": 12, "min_cell_size": 0.5,
                                      "max_polygons": 100}, nodes, PROV)


def make_cell() -> cell.CellFile:
    part = make_partition()
    boxes = [n.box for n in part.leaves()]
    portal = cell.Portal("+x", [2], [np.array([[2, 0, 0], [2, 1.5, 0], [2, 1.5, 2],
                                               [2, 0, 2]], dtype=float)])
    cells = [cell.Cell(0, boxes[0], [portal], [0, 1], [0, 1], {"rays": 4096}),
             cell.Cell(1, boxes[1], [], [0], [0]),
             cell.Cell(2, boxes[2], [cell.Portal("-x", [0], [portal.loops[0][::-1]])],
                       [0, 1], [0, 1])]
    return cell.CellFile("m", "sampling", {"samples": 4096, "seed": 7}, 3, 2, cells, PROV)


def make_patch(level: int = 1) -> patch.PatchFile:
    circuits = [{"id": 0, "name": "C01"}, {"id": 1, "name": "C02"}]
    v = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [0, 3, 0], [2, 3, 0], [4, 3, 0]], float)
    if level == 1:
        quads = [[0, 1, 4, 3], [1, 2, 5, 4]]
        rad = np.array([[[10, 9, 8], [0, 0, 0]], [[5, 5, 5], [1, 2, 3.5]]], float)
        vcol = np.repeat(rad[:1], 6, axis=0)
    else:
        v = v[[0, 2, 5, 3]]
        quads = [[0, 1, 2, 3]]
        rad = np.array([[[7.5, 7, 6.5], [0.5, 1, 1.75]]])
        vcol = np.repeat(rad, 4, axis=0)
    polys = [patch.PatchPolygon(0, v, quads, {"front": rad, "back": rad * 0.5},
                                {"front": vcol, "back": vcol * 0.5})]
    return patch.PatchFile("m", level, circuits, 2.0, ["front", "back"], polys, PROV,
                           {"shots": 40, "seed": 1, "residual": [0.01, 0.002]})


def make_path() -> path.Path:
    e = path.Key
    events = [
        path.Refine(0.0, ["patches", "blend"]),
        e(0.0, np.array([0.5, 0.5, 1.7]), 60.0, look_at=np.array([3.5, 0.5, 1.7])),
        e(2.0, np.array([2.5, 0.5, 1.7]), 60.0, gaze=np.array([1.0, 1.0, 0.0])),
        path.Levels(2.0, {"C01": 0.5, "C02": 0.0}, 1.0),
        path.Stop(3.0, 2.0),
        e(6.0, np.array([3.5, 2.5, 1.7]), 45.0, look_at=np.array([3.5, 3.0, 1.7]),
          up=np.array([0.0, 0.0, 1.0])),
        e(8.0, np.array([2.5, 2.5, 1.7]), 45.0, look_at=np.array([0.0, 2.5, 1.7])),
    ]
    return path.Path("m", "tour", 10.0, events, PROV)


def make_display(encoding: str = "full") -> display.DisplayFile:
    """One quad refined into two quads (one level), seen from three cells."""
    part = make_partition()
    pf = make_patch(1)
    coarse = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], np.float32)
    vertices = np.concatenate([coarse, pf.polygons[0].vertices.astype(np.float32)])
    colors = np.concatenate([np.repeat(make_patch(0).polygons[0].vertex_colors["front"][:1],
                                       4, axis=0),
                             pf.polygons[0].vertex_colors["front"]]).astype(np.float32)
    faces = [[0, 1, 2, 3], [4, 5, 8, 7], [5, 6, 9, 8]]
    tree = np.array([[0, 1, 4], [1, 2, 3], [-1, 0, -1], [-1, 1, -1], [-1, 2, -1]], np.int32)
    offsets = np.array([2.0, 1.5, 0, 0, 0])
    extra = ({"colors": colors} if encoding == "full" else
             dict(zip(("chroma", "intensity", "scale"), display.encode_compact(colors))))
    return display.DisplayFile(
        "m", encoding, [{"id": 0, "name": "C01", "level": 1.0},
                        {"id": 1, "name": "C02", "level": 0.5}],
        part.bounds, vertices,
        np.array([0, 4, 8, 12], np.uint32), np.array(sum(faces, []), np.uint32),
        np.array([[-1, 1, 2, 0], [0, -1, 0, 1], [0, -1, 0, 1]], np.int32),
        np.array([[0, 0]], np.uint32), np.array([0, 1, 2, 3], np.uint32),
        np.array([0, 0, 0], np.uint32), np.stack([n.box for n in part.leaves()]),
        tree, offsets, provenance=PROV, **extra)


# The instances of my formats by format name, as (module, instance)
BUILDERS = {
    "walkthrough.poly": (poly, make_poly),
    "walkthrough.partition": (partition, make_partition),
    "walkthrough.cell": (cell, make_cell),
    "walkthrough.patch": (patch, make_patch),
    "walkthrough.path": (path, make_path),
    "walkthrough.display": (display, make_display),
}

# Hand-written files of the formats whose modules are written elsewhere
TEXT_EXAMPLES = {
    "walkthrough.scmap": [
        {"format": "walkthrough.scmap", "version": "1.0", "provenance": []},
        {"layer": "*LENS*", "emission": [1000.0, 1000.0, 1000.0], "emitter": True},
        {"layer": "A-WALL*", "surface": "wall", "reflectance": [0.7, 0.7, 0.65]},
        {"color": 143, "transmittance": [0.6, 0.6, 0.6], "opaque": False},
    ],
    "walkthrough.planmap": [
        {"format": "walkthrough.planmap", "version": "1.0", "provenance": []},
        {"name": "mullions", "layer": "Cancel", "role": "column"},
        {"layer": "*WALL*", "color": 8, "role": "wall"},
        {"block": "DOOR-*", "role": "door"},
    ],
    "walkthrough.sc": [
        {"format": "walkthrough.sc", "version": "1.0", "units": "m", "meters_per_unit": 1.0,
         "provenance": PROV, "emission_units": "lm/m^2"},
        {"surface": "A-FLOR", "reflectance": [0.3, 0.25, 0.2], "back_reflectance": [0.0, 0.0, 0.0],
         "transmittance": [0.0, 0.0, 0.0], "emission": [0.0, 0.0, 0.0], "emitter": False,
         "two_sided": False, "opaque": True, "rule": "default"},
        {"surface": "E-LITE-LENS", "reflectance": [0.8, 0.8, 0.8],
         "back_reflectance": [0.0, 0.0, 0.0], "transmittance": [0.0, 0.0, 0.0],
         "emission": [1000.0, 940.0, 860.0], "emitter": True, "two_sided": False,
         "opaque": True, "rule": "lens"},
    ],
    "walkthrough.circuit": [
        {"format": "walkthrough.circuit", "version": "1.1", "units": "m",
         "meters_per_unit": 1.0, "provenance": PROV},
        {"kind": "circuit", "id": 0, "name": "C01", "label": "Corridor", "level": 1.0},
        {"kind": "circuit", "id": 1, "name": "C02", "label": "", "level": 0.5},
        {"kind": "emitter", "id": 0, "circuit": 0, "type": "area", "fixture": "2C",
         "fixture_type": "2x4-troffer", "polygons": [3, 4], "lumens": 3200.0,
         "color": [1.0, 0.94, 0.86], "distribution": {"kind": "diffuse"}},
        {"kind": "emitter", "id": 1, "circuit": 1, "type": "spot", "fixture": "2D",
         "fixture_type": "spot", "position": [1.0, 2.0, 2.5], "direction": [0.0, 0.0, -1.0],
         "lumens": 800.0, "color": [1.0, 1.0, 1.0],
         "distribution": {"kind": "spot", "hotspot": 30.0, "falloff": 45.0, "exponent": 1.0}},
        {"kind": "emitter", "id": 2, "circuit": 1, "type": "spot", "fixture": "2E",
         "fixture_type": "spot", "position": [1.0, 3.0, 2.5], "direction": [0.0, 0.0, -1.0],
         "length_axis": [0.0, 1.0, 0.0], "lumens": 800.0, "color": [1.0, 1.0, 1.0],
         "distribution": {"kind": "spot", "hotspot": 30.0, "falloff": 45.0, "exponent": 1.0}},
    ],
    "walkthrough.template": [
        {"format": "walkthrough.template", "version": "1.0", "units": "m",
         "meters_per_unit": 1.0, "provenance": PROV},
        {"kind": "viewpoint", "name": "door", "eye": [0.5, 0.5, 1.7],
         "look_at": [3.5, 2.5, 1.7], "up": [0.0, 0.0, 1.0], "fov": 60.0},
        {"kind": "levels", "name": "default", "levels": {"C01": 1.0, "C02": 0.5}},
        {"kind": "group", "name": "doors", "handles": ["2A"], "polygons": [0, 1]},
        {"kind": "extra", "name": "north", "surface": "arrow", "color": [1.0, 0.0, 0.0],
         "vertices": [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]},
    ],
    "walkthrough.lum": [
        {"format": "walkthrough.lum", "version": "1.1", "provenance": []},
        {"kind": "type", "type": "2x4-troffer", "lumens": 3200.0,
         "color": [1.0, 0.94, 0.86], "distribution": {"kind": "diffuse"}},
        {"kind": "type", "type": "spot", "lumens": 800.0, "color": [1.0, 1.0, 1.0],
         "distribution": {"kind": "spot", "hotspot": 30.0, "falloff": 45.0}},
        {"kind": "assign", "layer": "E-LITE-*", "block": "PENDANT*", "circuit": "C07",
         "type": "2x4-troffer"},
        {"kind": "circuit", "name": "C01", "level": 1.0, "label": "Corridor north"},
    ],
}


def example_bytes(fmt: str) -> bytes:
    """A small valid file of format fmt (fails when the format has no example here)."""
    if fmt in BUILDERS:
        module, build = BUILDERS[fmt]
        return module.dumps(build())
    if fmt in TEXT_EXAMPLES:
        return b"".join(orjson.dumps(line) + b"\n" for line in TEXT_EXAMPLES[fmt])
    pytest.fail(f"no small example of {fmt} is kept here")


def same(a, b) -> bool:
    """Structural equality of format objects holding numpy arrays."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


ALL_FORMATS = list(registry.MODULES)


# ---------------------------------------------------------------- every format

@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_round_trip_is_byte_identical(fmt):
    module = registry.module(fmt)
    data = example_bytes(fmt)
    obj = module.read(data, "x")
    assert module.dumps(obj) == data
    assert module.dumps(module.read(module.dumps(obj))) == data
    assert isinstance(module.summary(obj), list) and module.summary(obj)


@pytest.mark.parametrize("fmt", list(BUILDERS))
def test_read_of_dumps_equals_the_object(fmt):
    module, build = BUILDERS[fmt]
    obj = build()
    assert module.dumps(obj) == module.dumps(build())
    assert same(module.read(module.dumps(obj)), obj)


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_unknown_major_version_is_rejected(fmt):
    module = registry.module(fmt)
    data = example_bytes(fmt)
    head, rest = data.split(b"\n", 1)
    header = orjson.loads(head)
    header["version"] = "9.0"
    with pytest.raises(jsonl.FormatError, match=r"x:1: field 'version'"):
        module.read(orjson.dumps(header) + b"\n" + rest, "x")


@pytest.mark.parametrize("fmt", [f for f in ALL_FORMATS if f != "walkthrough.display"])
def test_schema_break_names_line_and_field(fmt):
    module = registry.module(fmt)
    lines = example_bytes(fmt).split(b"\n")
    record = orjson.loads(lines[1])
    key = next(k for k, v in record.items() if k != "kind")
    record[key] = {"not": "this"}
    lines[1] = orjson.dumps(record)
    with pytest.raises(jsonl.FormatError) as err:
        module.read(b"\n".join(lines), "x.file")
    assert str(err.value).startswith(f"x.file:2: field '{key}")


@pytest.mark.parametrize("fmt", list(BUILDERS))
def test_negative_zero_written_as_zero_and_nan_refused(fmt):
    module, build = BUILDERS[fmt]
    obj = build()
    array = _first_float_array(obj)
    array.flat[0] = 0.0
    zero = module.dumps(obj)
    array.flat[0] = -0.0
    data = module.dumps(obj)
    # The same bytes as +0.0: in the text of a JSON line, in the blob of a binary file
    assert data == zero
    assert math.copysign(1.0, float(_first_float_array(module.read(data)).flat[0])) == 1.0
    array.flat[0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        module.dumps(obj)


def _first_float_array(obj) -> np.ndarray:
    """The first float array in a format object: vertices, box, eye, ..."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray) and value.dtype.kind == "f" and f.name != "bounds":
            return value
        for item in value if isinstance(value, list) else []:
            found = _first_float_array(item) if dataclasses.is_dataclass(item) else None
            if found is not None:
                return found
    return None


# ---------------------------------------------------------------- semantic checks

def _break(data: bytes, line: int, change) -> bytes:
    lines = data.split(b"\n")
    record = orjson.loads(lines[line - 1])
    change(record)
    lines[line - 1] = orjson.dumps(record)
    return b"\n".join(lines)


SEMANTIC_ERRORS = [
    # (format, line, change, field in message)
    ("walkthrough.poly", 3, lambda r: r.update(id=0), "id"),
    ("walkthrough.partition", 2, lambda r: r.update(children=[1, 9]), "children[1]"),
    ("walkthrough.partition", 3, lambda r: r["split"].update(offset=9.0), "split.offset"),
    ("walkthrough.partition", 5, lambda r: r.update(cell=3), "cell"),
    ("walkthrough.cell", 2, lambda r: r.update(pvs=[1, 0]), "pvs[1]"),
    ("walkthrough.cell", 2, lambda r: r.update(polygons=[0, 5]), "polygons[1]"),
    ("walkthrough.cell", 3, lambda r: r.update(cell=0), "cell"),
    ("walkthrough.cell", 2, lambda r: r["portals"][0].update(neighbors=[7]),
     "portals[0].neighbors[0]"),
    ("walkthrough.cell", 2, lambda r: r["portals"][0].update(face="-y"), "portals[0].loops[0]"),
    ("walkthrough.patch", 2, lambda r: r["patches"][1].__setitem__(2, 6), "patches[1][2]"),
    ("walkthrough.patch", 2, lambda r: r["radiosity"]["front"].pop(), "radiosity.front"),
    ("walkthrough.patch", 2, lambda r: r["vertex_colors"].pop("back"), "vertex_colors"),
    ("walkthrough.path", 4, lambda r: r.update(t=0.0), "t"),
    ("walkthrough.path", 5, lambda r: r.update(t=1.0), "t"),
    ("walkthrough.path", 6, lambda r: r.update(duration=3.5), "duration"),
    ("walkthrough.path", 3, lambda r: r.update(look_at=r["eye"]), "look_at"),
]


@pytest.mark.parametrize("fmt,line,change,field", SEMANTIC_ERRORS)
def test_semantic_error_names_line_and_field(fmt, line, change, field):
    module, build = BUILDERS[fmt]
    bad = _break(module.dumps(build()), line, change)
    with pytest.raises(jsonl.FormatError) as err:
        module.read(bad, "f")
    assert str(err.value).startswith(f"f:{line}: field '{field}'"), str(err.value)


def test_patch_level_0_has_one_patch_per_polygon():
    data = patch.dumps(make_patch(0))
    assert patch.read(data).polygons[0].radiosity["front"].shape == (1, 2, 3)
    header = orjson.loads(data.split(b"\n")[0])
    header["level"] = 0
    level1 = patch.dumps(make_patch(1)).split(b"\n", 1)[1]
    with pytest.raises(jsonl.FormatError, match="f:2: field 'patches'"):
        patch.read(orjson.dumps(header) + b"\n" + level1, "f")


def test_patch_accessors_have_the_documented_shapes():
    pp = patch.read(patch.dumps(make_patch(1))).polygons[0]
    assert pp.radiosity["back"].shape == (2, 2, 3)
    assert pp.vertex_colors["front"].shape == (6, 2, 3)
    assert np.allclose(pp.patch_areas(), [6.0, 6.0])


# ---------------------------------------------------------------- partition

def test_locate_descends_the_two_split_tree():
    part = partition.read(partition.dumps(make_partition()))
    assert part.locate([1, 1, 1]) == 0
    assert part.locate([1, 2, 1]) == 1
    assert part.locate([3, 0.1, 2]) == 2
    # On a plane: above
    assert part.locate([2.0, 0.5, 1]) == 2
    assert part.locate([1.0, 1.5, 1]) == 1
    assert part.locate([5, 1, 1]) is None
    assert [n.cell for n in part.leaves()] == [0, 1, 2]


def test_locate_agrees_with_leaf_boxes_on_random_points():
    part = make_partition()
    rng = np.random.default_rng(3)
    for p in rng.uniform(part.bounds[0], part.bounds[1], size=(200, 3)):
        box = part.leaves()[part.locate(p)].box
        assert np.all(box[0] <= p) and np.all(p <= box[1])


def test_partition_preorder_is_enforced():
    data = partition.dumps(make_partition())
    # Swap the two leaves below the first split: node ids no longer preorder
    bad = _break(data, 2, lambda r: r.update(children=[3, 2]))
    with pytest.raises(jsonl.FormatError, match=r"f:\d+: field '(node|box)'"):
        partition.read(bad, "f")


# ---------------------------------------------------------------- cell

def test_cell_shard_holds_a_range_of_cells():
    cf = make_cell()
    cf.cells, cf.shard = cf.cells[1:], (1, 2)
    back = cell.read(cell.dumps(cf))
    assert back.shard == (1, 2) and [c.cell for c in back.cells] == [1, 2]
    cf.cells = cf.cells[:1]
    with pytest.raises(jsonl.FormatError, match="1 cells, expected 2"):
        cell.read(cell.dumps(cf))


def test_cell_summary_has_the_table_1_figures():
    text = "\n".join(cell.summary(make_cell()))
    assert "PVS polygons per cell: avg 1.7, max 2" in text
    assert "speedup: avg 1.3, min 1.0" in text


# ---------------------------------------------------------------- path

def test_path_passes_through_its_keys():
    p = path.read(path.dumps(make_path()))
    for key in p.of(path.Key):
        eye, look_at, up, fov = p.pose_at(key.t)
        assert np.allclose(eye, key.eye) and np.allclose(look_at, key.target())
        assert fov == key.fov and np.allclose(up, [0, 0, 1])


def test_path_holds_the_pose_during_a_stop():
    p = make_path()
    held = p.pose_at(3.0)
    for t in np.linspace(3.0, 5.0, 9):
        assert p.is_stopped(t) or t == 5.0
        eye, look_at, _, fov = p.pose_at(t)
        assert np.array_equal(eye, held[0]) and np.array_equal(look_at, held[1])
    assert not p.is_stopped(2.9) and not p.is_stopped(5.0)
    # The motion resumes continuously after the stop
    assert np.allclose(p.pose_at(5.0 + 1e-7)[0], held[0], atol=1e-5)
    assert not np.allclose(p.pose_at(5.5)[0], held[0])


def test_path_is_smooth_and_fov_linear_between_keys():
    p = make_path()
    ts = np.linspace(0, 8, 801)
    eyes = np.array([p.pose_at(t)[0] for t in ts])
    steps = np.linalg.norm(np.diff(eyes, axis=0), axis=1)
    assert steps.max() < 0.05
    assert p.pose_at(1.0)[3] == 60.0 and p.pose_at(7.0)[3] == 45.0
    # Before the first key and after the last the pose is held
    assert np.array_equal(p.pose_at(100.0)[0], p.of(path.Key)[-1].eye)


def test_path_levels_fade_and_refinements():
    p = make_path()
    assert p.levels_at(1.0, {"C01": 1.0}) == {"C01": 1.0}
    assert p.levels_at(2.5, {"C01": 1.0}) == {"C01": 0.75, "C02": 0.0}
    assert p.levels_at(9.0, {"C01": 1.0})["C01"] == 0.5
    assert p.allowed_at(1.0) == {"patches", "blend"}
    assert p.duration == 8.0
    assert len(p.frames()) == 81 and p.frames()[-1] == 8.0


def test_path_rejects_a_stop_that_covers_the_motion_between_keys():
    p = make_path()
    p.events.insert(4, path.Stop(2.0, 1.5))
    with pytest.raises(jsonl.FormatError, match="stop begins before"):
        path.read(path.dumps(p), "f")
    p.events[4:6] = [path.Stop(2.0, 4.0)]
    with pytest.raises(jsonl.FormatError, match="cover all the time"):
        path.read(path.dumps(p), "f")


# ---------------------------------------------------------------- display

@pytest.mark.parametrize("encoding", ["full", "compact"])
def test_display_layout_is_aligned_and_described(encoding):
    df = make_display(encoding)
    data = display.dumps(df)
    head, blob = data.split(b"\n", 1)
    assert (len(head) + 1) % 8 == 0
    header = orjson.loads(head)
    for a in header["arrays"]:
        assert a["offset"] % 8 == 0
        array = np.frombuffer(blob, dtype=a["dtype"], count=math.prod(a["shape"]),
                              offset=a["offset"]).reshape(a["shape"])
        assert np.array_equal(array, getattr(df, a["name"]))
    back = display.read(data)
    assert same(back, df)
    assert back.locate([3, 1, 1]) == 2 and list(back.cell_list(2)) == [0]
    assert list(back.children(0)) == [1, 2] and list(back.face(2)) == [5, 6, 9, 8]


def test_compact_colours_are_close_to_full_ones():
    rng = np.random.default_rng(5)
    for _ in range(20):
        colors = rng.uniform(0, 1, (50, 3, 3)) * rng.uniform(0, 1000, (50, 1, 1))
        colors[rng.uniform(size=(50, 3)) < 0.2] = 0.0
        chroma, intensity, scale = display.encode_compact(colors)
        decoded = display.decode_compact(chroma, intensity, scale)
        # Each circuit's peak within half a step of its 8-bit intensity
        peak = colors.max(axis=2)
        unit = scale * np.exp2(chroma[:, 3].astype(float) - 128)
        assert np.all(np.abs(decoded.max(axis=2) - peak) <= 0.5 / 255 * unit[:, None] + 1e-3)
    # One circuit: the colour itself, to within the 8-bit steps of chroma and intensity
    single = rng.uniform(0.1, 1, (50, 1, 3)) * 300.0
    decoded = display.decode_compact(*display.encode_compact(single))
    peak = single.max(axis=2, keepdims=True)
    assert np.all(np.abs(decoded - single) <= 2.0 / 255 * peak + 1e-4)
    # A single grey circuit decodes exactly
    grey = np.full((1, 1, 3), 2.5)
    assert np.allclose(display.decode_compact(*display.encode_compact(grey)), grey)


DISPLAY_ERRORS = [
    (lambda d: d.nodes.__setitem__((2, 0), 1), "nodes"),
    (lambda d: d.face_indices.__setitem__(3, 99), "face_indices[3]"),
    (lambda d: d.cell_polygons.__setitem__(0, 4), "cell_polygons[0]"),
    (lambda d: d.tree.__setitem__((1, 2), 0), "tree[1]"),
    (lambda d: d.vertices.__setitem__((0, 0), np.inf), "vertices"),
]


@pytest.mark.parametrize("change,field", DISPLAY_ERRORS)
def test_display_references_are_checked(change, field):
    df = make_display()
    data = bytearray(display.dumps(df))
    back = display.read(bytes(data))
    arrays = {n: np.array(getattr(back, n)) for n in display.ARRAYS if getattr(back, n) is not None}
    bad = dataclasses.replace(back, **arrays)
    change(bad)
    # Write the broken arrays in place, bypassing the writer's checks
    header = orjson.loads(bytes(data).split(b"\n", 1)[0])
    start = bytes(data).index(b"\n") + 1
    for a in header["arrays"]:
        raw = getattr(bad, a["name"]).astype(a["dtype"]).tobytes()
        data[start + a["offset"]:start + a["offset"] + a["length"]] = raw
    with pytest.raises(jsonl.FormatError) as err:
        display.read(bytes(data), "d")
    assert str(err.value).startswith(f"d: field '{field}"), str(err.value)


def test_display_damage_anywhere_is_refused_by_its_digest():
    """A flipped bit in a colour or vertex float passes every structural check
    but not the blob's SHA-256; bytes after the last array are refused too."""
    data = display.dumps(make_display())
    header = orjson.loads(data.split(b"\n", 1)[0])
    start = data.index(b"\n") + 1
    for name in ("vertices", "colors"):
        a = next(a for a in header["arrays"] if a["name"] == name)
        flipped = bytearray(data)
        flipped[start + a["offset"] + 1] ^= 0x10
        with pytest.raises(jsonl.FormatError, match="blob_sha256"):
            display.read(bytes(flipped), "d")
    with pytest.raises(jsonl.FormatError, match="after the last array"):
        display.read(data + b"\0" * 8, "d")
    assert display.read(data, "d").counts() == make_display().counts()


def test_display_truncated_blob_is_rejected():
    data = display.dumps(make_display())
    with pytest.raises(jsonl.FormatError, match="truncated"):
        display.read(data[:-9], "d")


def test_dump_text_is_one_line_per_item():
    df = make_display("compact")
    text = display.dump_text(df)
    assert text == display.dump_text(display.read(display.dumps(df)))
    assert "node 0: level 0 polygon 0 front children 1+2 face 0 1 2 3" in text
    assert "tree 0: x 2 -> 1 4" in text and "cell 2: 0" in text
    assert sum(line.startswith("vertex ") for line in text.splitlines()) == 10
