"""The bulk paths of the import give what the plain one-at-a-time paths give.

dxf2poly places a block's faces, cleans faces, drops duplicates, writes the
.poly and reads it back in numpy, many polygons at once; each bulk path is
checked here against the reference it stands in for: the block faces
placed one by one (face @ matrix + translation, reversed when mirrored),
`clean_face` on each face, the general JSON Lines writer, and the
line-by-line reader with the schema validator (same polygons, or the same
error naming the same line and field).
"""
import io

import numpy as np
import pytest

import dxfmake
from formats import jsonl, poly
from walklib import cli
from walklib.dxf import dxfscene, faces, polygons

RNG = np.random.default_rng(16)


def convert(doc):
    msgs = cli.Messages("dxf2poly", stream=io.StringIO())
    pf, _ = polygons.dxf_to_poly(doc, "test.dxf", dxfscene.units_of(doc), msgs)
    return pf


# ---------------------------------------------------------------- placing blocks

def placed_one_by_one(doc):
    """(vertices, path) of every face in walk order, placed a face at a time."""
    out = []
    for entity, ctx, cell in dxfscene.walk(doc):
        if cell is not None or entity.dxftype() not in dxfscene.FACE_TYPES:
            continue
        for f in dxfscene.entity_faces(entity, np.radians(dxfscene.ARC_ANGLE)):
            if ctx is not None:
                m = ctx.world_from_block
                f = f @ m[:3, :3] + m[3, :3]
                if np.linalg.det(m[:3, :3]) < 0:
                    f = f[::-1]
            out.append((f, ctx.path if ctx is not None else None))
    return out


def test_placed_blocks_are_the_faces_placed_one_at_a_time():
    doc, msp = dxfmake.new()
    tile = doc.blocks.new("TILE")
    tile.add_3dface([(0, 0, 0), (1.1, 0, 0), (1.1, 0.7, 0.3), (0, 0.7, 0.3)])
    tile.add_3dface([(0, 0, 1), (0.3, 0.1, 1), (0.2, 0.9, 1.2)])
    tile.add_lwpolyline([(0, 0), (0.5, 0), (0.5, 0.25), (0, 0.25)], close=True,
                        dxfattribs={"thickness": 0.4, "elevation": 2.0})
    room = doc.blocks.new("ROOM")
    room.add_blockref("TILE", (3, 0, 0), dxfattribs={"rotation": 33.0})
    room.add_blockref("TILE", (0, 5, 0), dxfattribs={"xscale": -1.5, "yscale": 0.8})
    msp.add_3dface([(0, 0, -1), (9, 0, -1), (9, 9, -1), (0, 9, -1)])
    msp.add_blockref("ROOM", (100.25, 7.5, 0.1), dxfattribs={"rotation": 17.0})
    msp.add_blockref("ROOM", (-40, 3, 0), dxfattribs={"xscale": -1, "rotation": 250.0})
    grid = msp.add_blockref("TILE", (7, 7, 7), dxfattribs={"rotation": 45.0})
    grid.dxf.row_count, grid.dxf.column_count = 2, 3
    grid.dxf.row_spacing, grid.dxf.column_spacing = 2.5, 1.75
    pf = convert(doc)
    expected = placed_one_by_one(doc)
    # Every face is sound and flat: cleaning keeps each whole, in walk order
    assert "non-planar faces split" not in pf.extra["counts"]
    assert len(pf.polygons) == len(expected) == 1 + 2 * 2 * 8 + 6 * 8
    for p, (v, path) in zip(pf.polygons, expected):
        assert np.array_equal(p.vertices, v)         # the same products, bit for bit
        assert p.source.get("path") == path
        assert np.dot(p.normal, np.cross(v[1] - v[0], v[2] - v[0])) > 0


def test_duplicates_dropped_and_back_to_back_kept_in_walk_order():
    doc, msp = dxfmake.new()
    blk = doc.blocks.new("PANEL")
    blk.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    msp.add_3dface([(5, 0, 0), (6, 0, 0), (6, 1, 0), (5, 1, 0)], dxfattribs={"layer": "A"})
    msp.add_blockref("PANEL", (5, 0, 0), dxfattribs={"layer": "B"})      # the same cycle
    msp.add_3dface([(6, 1, 0), (5, 1, 0), (5, 0, 0), (6, 0, 0)])          # rotated: the same
    msp.add_3dface([(5, 1, 0), (6, 1, 0), (6, 0, 0), (5, 0, 0)])          # reversed: the back
    msp.add_3dface([(5, 0, 0), (5, 0, 0), (5, 0, 0), (5, 0, 0)])          # no area
    pf = convert(doc)
    assert [p.source["layer"] for p in pf.polygons] == ["A", "0"]        # the first wins
    assert [p.id for p in pf.polygons] == [0, 1]
    assert np.allclose(pf.polygons[1].normal, [0, 0, -1])
    counts = pf.extra["counts"]
    assert counts["duplicate faces dropped"] == 2
    assert counts["back-to-back faces kept"] == 1
    assert counts["zero-area faces dropped"] == 1


# ---------------------------------------------------------------- cleaning

def raw_faces():
    """Faces of every kind clean_face tells apart, several sizes, shuffled."""
    out = []
    for _ in range(40):
        k = int(RNG.integers(3, 9))
        angle = np.sort(RNG.uniform(0, 2 * np.pi, k))
        ring = np.column_stack([np.cos(angle), np.sin(angle), np.zeros(k)]) * RNG.uniform(0.5, 9)
        out.append(ring + RNG.normal(size=3) * 50)                         # convex, flat
        warped = ring.copy()
        warped[0, 2] += 0.4
        out.append(warped)                                                 # not flat
        repeated = np.insert(ring, 1, ring[0], axis=0)
        out.append(repeated)                                               # a vertex twice
        out.append(ring[[0, 2, 1] + list(range(3, k))] if k > 3 else ring)  # crossed edges
    out.append(np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]],
                        dtype=float))                                      # concave L
    out.append(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float))   # collinear
    out.append(np.array([[0, 0, 0], [1, 0, 0]], dtype=float))              # too few
    order = RNG.permutation(len(out))
    return [out[i] for i in order]


def test_clean_faces_in_bulk_is_clean_face_on_each():
    raw = raw_faces()
    tol = 1e-9 * 100.0
    pieces, counts = faces.clean_faces(raw, tol, 1e-3)
    expected_counts: dict = {}
    assert len(pieces) == len(raw)
    for f, got in zip(raw, pieces):
        want, kinds = faces.clean_face(f, tol, 1e-3)
        assert len(got) == len(want)
        for a, b in zip(got, want):
            assert np.array_equal(a, b)
        for kind in kinds:
            if kind != faces.KEPT:
                expected_counts[kind] = expected_counts.get(kind, 0) + 1
    assert counts == expected_counts
    assert {faces.NON_PLANAR, faces.REPEATED, faces.SELF_INTERSECTING,
            faces.ZERO_AREA} <= counts.keys()


# ---------------------------------------------------------------- writing

def general_bytes(pf: poly.PolyFile) -> bytes:
    return jsonl.dumps(pf.header(), (p.record() for p in pf.polygons))


def some_polygons():
    out = []
    for i in range(60):
        k = int(RNG.integers(3, 7))
        v = RNG.normal(size=(k, 3)) * 10.0 ** RNG.integers(-6, 9)
        v[0, 0] = -0.0
        out.append(poly.Polygon(i, f"S{i % 4}", v, np.array([0.0, -0.0, 1.0]),
                                {"handle": f"{i:X}", "type": "3DFACE", "layer": "A"}))
    out[3].vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]])         # ints stay ints
    out[4].id = np.int64(4)
    out[5].source = {"handle": "5", "type": "MESH", "layer": "A", "extra": -0.0}
    out[6].parents = [np.int64(2), 3]
    out[7].source = {}
    out[8].vertices = out[8].vertices.astype(np.float32)
    out[9].vertices = np.asfortranarray(out[9].vertices)
    return out


def test_dumps_is_the_general_writer_byte_for_byte():
    pf = poly.PolyFile("m", some_polygons(), [{"program": "test"}], {"counts": {"x": 1}})
    assert poly.dumps(pf) == general_bytes(pf)
    assert poly.dumps(poly.PolyFile("m", [])) == general_bytes(poly.PolyFile("m", []))
    flat = poly.PolyFile("m", [poly.Polygon(0, "S", np.zeros((4, 2)), np.zeros(3))])
    assert poly.dumps(flat) == general_bytes(flat)     # not (k, 3): written the general way


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_dumps_refuses_a_number_that_is_not_finite_as_the_general_writer(bad):
    polys = some_polygons()
    polys[11].vertices[1, 2] = bad
    pf = poly.PolyFile("m", polys)
    with pytest.raises(ValueError) as general:
        general_bytes(pf)
    with pytest.raises(ValueError) as fast:
        poly.dumps(pf)
    assert str(fast.value) == str(general.value)


# ---------------------------------------------------------------- reading

def read_line_by_line(data: bytes):
    """The reference reader: every record through the schema, one at a time."""
    header, lines = jsonl.read_lines(data, "t.poly", poly.FORMAT, poly.MAJOR, "poly")
    return poly._read_lines(lines, "t.poly")


def outcome(reader, data: bytes):
    try:
        return [(p.id, p.surface, p.vertices.tolist(), p.vertices.dtype.str, p.normal.tolist(),
                 p.source, p.parents) for p in reader(data)]
    except jsonl.FormatError as exc:
        return str(exc)


def good_file() -> bytes:
    square = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    records = [{"id": 0, "surface": "A", "vertices": square, "normal": [0, 0, 1],
                "source": {"handle": "1", "type": "3DFACE", "layer": "A"}},
               {"id": 7, "surface": "B", "vertices": [[0, 0, 1.5], [2, 0, 1.5], [0, 2, 1.5]],
                "normal": [0.0, 0.0, 1.0], "parents": [0, 3]},
               {"id": 3, "surface": "A", "vertices": [[5, 0, 0], [6, 0, 0], [6, 1, 0],
                                                      [5.5, 1.5, 0], [5, 1, 0]],
                "normal": [0, 0, 1.0004]}]
    header = jsonl.dump_line(poly.PolyFile("m", []).header())
    return header + b"".join(jsonl.dump_line(r) for r in records)


def test_read_in_bulk_is_the_line_by_line_reader():
    data = good_file()
    got = outcome(lambda d: poly.read(d, "t.poly").polygons, data)
    assert got == outcome(read_line_by_line, data)
    assert [p[0] for p in got] == [0, 7, 3]
    assert poly._read_plain(data, "t.poly") is not None       # the bulk path read it
    written = poly.dumps(poly.PolyFile("m", some_polygons()[10:]))
    assert outcome(lambda d: poly.read(d, "t.poly").polygons, written) == outcome(read_line_by_line,
                                                                         written)


BROKEN = {
    "bool in a vertex": (b'[[0,0,0],[1,0,0]', b'[[0,0,0],[true,0,0]'),
    "string number": (b'[[0,0,0],[1,0,0]', b'[[0,0,0],["1",0,0]'),
    "vertex of two": (b'[[0,0,0],[1,0,0]', b'[[0,0],[1,0,0]'),
    "vertex of four": (b'[[0,0,0],[1,0,0]', b'[[0,0,0,0],[1,0,0]'),
    "vertex a number": (b'[[0,0,0],[1,0,0]', b'[0,[1,0,0]'),
    "extra field": (b'"surface":"A"', b'"surface":"A","colour":1'),
    "empty surface": (b'"surface":"A"', b'"surface":""'),
    "surface a list": (b'"surface":"A"', b'"surface":[]'),
    "source a list": (b'"source":{', b'"source":[],"x":{'),
    "vertices a dict": (b'"vertices":[[0,0,0],[1,0,0]', b'"vertices":{"a":[[0,0,0],[1,0,0]]'),
    "record a list": (b'{"id":7', b'[{"id":7'),
    "float id": (b'"id":7', b'"id":7.0'),
    "negative id": (b'"id":7', b'"id":-7'),
    "duplicate id": (b'"id":7', b'"id":0'),
    "huge id": (b'"id":7', b'"id":9007199254740993'),
    "long normal": (b'"normal":[0.0,0.0,1.0]', b'"normal":[0.0,0.0,1.5]'),
    "normal just unit": (b'"normal":[0.0,0.0,1.0]', b'"normal":[0.0,0.0,1.0009]'),
    "normal flipped": (b'"normal":[0.0,0.0,1.0]', b'"normal":[0.0,0.0,-1.0]'),
    "source without layer": (b',"layer":"A"}', b'}'),
    "source number": (b'"handle":"1"', b'"handle":1'),
    "parent negative": (b'"parents":[0,3]', b'"parents":[0,-3]'),
    "parent float": (b'"parents":[0,3]', b'"parents":[0,3.0]'),
    "not finite": (b'[[0,0,0],[1,0,0]', b'[[0,0,0],[1e999,0,0]'),
    "blank line": (b'\n{"id":7', b'\n\n{"id":7'),
    "not json": (b'{"id":7', b'{"id":7,'),
    "collinear": (b'[[0,0,1.5],[2,0,1.5],[0,2,1.5]]', b'[[0,0,1.5],[1,0,1.5],[2,0,1.5]]'),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_read_breaks_and_oddities_as_the_line_by_line_reader(case):
    old, new = BROKEN[case]
    data = good_file()
    assert old in data
    data = data.replace(old, new, 1)
    assert outcome(lambda d: poly.read(d, "t.poly").polygons, data) == outcome(read_line_by_line, data)


# ---------------------------------------------------------------- units

def storeys():
    """Rooms of three storeys (floors, ceilings, walls) of a few vertex counts."""
    out = []
    for level in range(3):
        z = 3.0 * level
        for x in range(4):
            box = np.array([[x * 5, 0], [x * 5 + 4, 0], [x * 5 + 4, 6], [x * 5, 6]], dtype=float)
            hexagon = np.array([[x * 5 + 2 + 1.5 * np.cos(a), 10 + 1.5 * np.sin(a)]
                                for a in np.linspace(0, 2 * np.pi, 7)[:-1]])
            for ring in (box, hexagon):
                out.append(np.column_stack([ring, np.full(len(ring), z)]))
                out.append(np.column_stack([ring[::-1], np.full(len(ring), z + 2.7)]))
            out.append(np.array([[x * 5, 0, z], [x * 5 + 4, 0, z], [x * 5 + 4, 0, z + 2.7],
                                 [x * 5, 0, z + 2.7]]))
    return out


def test_units_measures_in_batches_and_from_stacks_are_the_same(monkeypatch):
    from walklib.dxf import units
    from walklib.geom.polygon import newell_normals
    polys = storeys()
    whole = units.measure(polys)
    assert units.guess(whole).unit == "m"
    by_size: dict = {}
    for i, v in enumerate(polys):
        by_size.setdefault(len(v), []).append(i)
    stacks = {k: (np.array(index), np.stack([polys[i] for i in index]))
              for k, index in by_size.items()}
    monkeypatch.setattr(units, "POINTS_AT_ONCE", 7)          # many small batches
    for m in (units.measure(polys), units.measure(polys, stacks, newell_normals(polys))):
        for field in ("size", "gaps", "walls", "doors"):
            assert np.array_equal(getattr(m, field), getattr(whole, field)), field
        assert m.feature == whole.feature


# ---------------------------------------------------------------- sizes kept in the parse cache

def test_a_size_kept_in_the_parse_cache_refuses_as_a_fresh_count(tmp_path):
    from walklib.dxf import cache
    doc, msp = dxfmake.new()
    blk = doc.blocks.new("TILE")
    blk.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    blk.add_circle((0, 0), 1.0, dxfattribs={"thickness": 2.0})
    grid = msp.add_blockref("TILE", (0, 0, 0))
    grid.dxf.row_count, grid.dxf.column_count = 3, 4
    inp = cli.read_input(dxfmake.save(doc, tmp_path))
    folder = str(tmp_path / "cache")

    def refusal(max_faces, arc_angle=dxfscene.ARC_ANGLE, where=folder):
        try:
            dxfscene.read_dxf(inp, None, max_faces, arc_angle, where)
        except cli.StageError as exc:
            return str(exc)
        return None

    fresh = refusal(100, where=None)
    # 12 cells of 1 face and a circle of 24 walls and 2 caps
    assert "expands to 324 faces in 12 insert placements" in fresh
    assert f"INSERT handle {grid.dxf.handle} block 'TILE'" in fresh
    assert refusal(100) == fresh                     # parsed, sized, kept
    assert cache.load_sized(folder, inp.sha256)[2]   # the size is in the entry
    assert refusal(100) == fresh                     # loaded with its size
    assert refusal(324) is None
    coarse = refusal(50, 90.0)                       # another arc angle: counted again
    assert coarse == refusal(50, 90.0, None) and "expands to 84 faces" in coarse


def test_an_unknown_entity_as_the_largest_part_is_named_by_its_raw_layer(tmp_path):
    doc, msp = dxfmake.new()
    path = dxfmake.save(doc, tmp_path)
    data = open(path, encoding="utf-8").read()
    at = data.index("ENTITIES\n") + len("ENTITIES\n")
    widgets = "".join(f"  0\nWIDGET\n  5\nF0{i}\n100\nAcDbEntity\n  8\nMISC\n" for i in range(2))
    open(path, "w", encoding="utf-8").write(data[:at] + widgets + data[at:])
    with pytest.raises(cli.StageError) as refused:
        dxfscene.read_dxf(cli.read_input(path), None, 1)
    assert "the largest part is WIDGET handle F00 layer MISC, 1 faces" in str(refused.value)


def test_walk_runs_groups_a_blocks_entities_between_inserts():
    doc, msp = dxfmake.new()
    leaf = doc.blocks.new("LEAF")
    leaf.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    blk = doc.blocks.new("DOOR")
    a = blk.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    b = blk.add_line((0, 0), (1, 0))
    blk.add_blockref("LEAF", (0, 0, 0))
    c = blk.add_3dface([(0, 0, 1), (1, 0, 1), (1, 1, 1)])
    msp.add_blockref("DOOR", (0, 0, 0))
    top = msp.add_3dface([(5, 0, 0), (6, 0, 0), (6, 1, 0)])
    msp.add_blockref("DOOR", (9, 0, 0))
    items = list(dxfscene.walk_runs(doc))
    runs = [(item, ctx) for item, ctx, cell in items if cell is None]
    handles = [tuple(e.dxf.handle for e in item) for item, _ in runs]
    leaf_face = (next(iter(leaf)).dxf.handle,)
    assert handles == [(a.dxf.handle, b.dxf.handle), leaf_face, (c.dxf.handle,),
                       (top.dxf.handle,),
                       (a.dxf.handle, b.dxf.handle), leaf_face, (c.dxf.handle,)]
    assert runs[0][0] is runs[4][0] and runs[2][0] is runs[6][0]    # one tuple per run
    flat = [(e, ctx, cell) for e, ctx, cell in dxfscene.walk(doc)]
    assert [e for e, _, cell in flat if cell is None] == [e for item, _ in runs for e in item]
    assert len(flat) == len(items) - len(runs) + sum(len(item) for item, _ in runs)
