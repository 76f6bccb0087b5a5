"""plan2dxf: 2D floor plans made 3D, checked against the 3D samples they come from.

The three-room and office samples are drawn again as plans (samples/plans.py:
the generators' own walls, doorways and windows as lines at z = 0), made 3D
by plan2dxf and compared with the 3D samples: wall area, openings, rooms,
and the rooms that partition and cells find. Small hand-made plans check
the healing, the rules and the bad input, and the small plans of
samples/plans.py what a plan draws besides walls: a double door in a glass
wall (the pavilion's entrances), a sliding door beside a window, pools in
paving, and the office's ground and first storeys with the stair between
them (steps that the tour walks up). The two shared plans run end to end
where ../shared/models is present.

Tolerances: the office's wall area (both faces of every wall, the jambs,
sills and heads of its openings, ground storey) within 1% of the 3D
sample's; the three-room plan's single-line walls get both faces where the
sample has one sheet, so twice the sample's area within 2%; glazing area
within 1%; doorways, windows and rooms exactly.
"""
from __future__ import annotations

import os

import ezdxf
import numpy as np
import pytest

from formats import cell, partition, planmap, poly, sc
from samples import plans
from samples.office import generate as office
from samples.threeroom import generate as threeroom
from stages import cells as cells_stage
from stages import dxf2poly, dxf2sc, plan2dxf
from stages import partition as partition_stage
from walklib import cli
from walklib.dxf import plan
from walklib.geom.polygon import polygon_areas
from walklib.visibility import tour
from walklib.visibility.cells import opaque_mask

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(REPO, "..", "shared", "models")
SHARED_PLANS = {"barcelona-pavilion": "plan.dxf",
                "bishop-overland-plan": "bishop-overland-plan.dxf"}
INCH = 0.0254
# The office's heights, in metres, as plan2dxf options
OFFICE_FLAGS = ["--storey-height", str(office.STOREY * INCH),
                "--door-head", str(office.DOOR_H * INCH),
                "--sill", str(office.SILL * INCH), "--window-head", str(office.HEAD * INCH)]


def run(stage, argv, capsys, quiet=True):
    """A stage's exit status, stdout and stderr (-q unless `quiet` is False)."""
    status = stage.main((["-q"] if quiet else []) + list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def make_3d(plan_path: str, out_dir, capsys, flags=()) -> str:
    """plan2dxf, then dxf2poly and dxf2sc: the stem of the 3D model's chain."""
    stem = str(out_dir / "model")
    status, out, err = run(plan2dxf, [*flags, plan_path, "-o", stem + ".dxf"], capsys)
    assert status == 0 and out == "", err
    for stage, argv in ((dxf2poly, [stem + ".dxf", "-o", stem + ".poly"]),
                        (dxf2sc, [stem + ".dxf", stem + ".poly", "-o", stem + ".sc"])):
        status, _, err = run(stage, argv, capsys)
        assert status == 0, err
    return stem


def model_of(plan_path: str, flags=()) -> plan.Model:
    """The library's model of a plan, with plan2dxf's options."""
    args = dict(zip(flags[::2], flags[1::2]))
    settings = plan.Settings(**{k.lstrip("-").replace("-", "_"): float(v)
                                for k, v in args.items()})
    doc = ezdxf.readfile(plan_path)
    return plan.plan_to_model(doc, plan_path, settings, plan.default_rules(), None,
                              cli.Messages("test", quiet=True))


def wall_area(pf: poly.PolyFile, prefix: str = "A-WALL", top: float | None = None) -> float:
    """Area of the polygons whose surface starts with prefix (below `top`)."""
    chosen = [p.vertices for p in pf.polygons if p.surface.startswith(prefix)
              and (top is None or p.vertices[:, 2].max() <= top * (1 + 1e-9))]
    return float(polygon_areas(chosen).sum()) if chosen else 0.0


def rooms_found(stem: str, capsys) -> tour.Tour:
    """partition and cells on a chain's .poly and .sc, then the rooms of its tour."""
    for stage, argv in ((partition_stage, ["--sc", stem + ".sc", stem + ".poly",
                                           "-o", stem + ".partition"]),
                        (cells_stage, ["--sc", stem + ".sc", "--jobs", "1", stem + ".partition",
                                       stem + ".poly", "-o", stem + ".cell"])):
        status, _, err = run(stage, argv, capsys)
        assert status == 0, err
    pf = poly.read(stem + ".poly")
    opaque = opaque_mask(pf, sc.read(stem + ".sc"), stem + ".sc", stem + ".poly")
    return tour.plan(partition.read(stem + ".partition"), cell.read(stem + ".cell"), pf, opaque)


# ---------------------------------------------------------------- the samples as plans

def test_threeroom_plan_gives_the_sample_back(tmp_path, sample_chain, capsys):
    path = plans.write("threeroom", str(tmp_path))
    model = model_of(path)
    assert model.units.units == "dam" and model.units.note is None
    assert (model.report["doors"], model.report["windows"]) == (2, 0)
    assert len(model.report["rooms"]) == len(threeroom.ROOMS)
    stem = make_3d(path, tmp_path, capsys)
    sample = sample_chain("threeroom", "cell")
    # One sheet a wall in the sample, both faces of a thick wall here
    ours, theirs = wall_area(poly.read(stem + ".poly")), wall_area(poly.read(sample + ".poly"))
    assert ours == pytest.approx(2.0 * theirs, rel=0.02)
    # partition and cells find the same three rooms, joined by the same two doorways
    walk = rooms_found(stem, capsys)
    pf = poly.read(sample + ".poly")
    ref = tour.plan(partition.read(sample + ".partition"), cell.read(sample + ".cell"), pf,
                    opaque_mask(pf, sc.read(sample + ".sc"), "sc", "poly"))
    assert len(walk.rooms) == len(ref.rooms) == 3
    assert not walk.skipped and not ref.skipped
    # Each doorway through a thick wall is an opening on either face of it
    assert walk.counts["doorways"] == 2 * ref.counts["doorways"] == 4


def test_office_plan_gives_the_ground_storey_back(tmp_path, sample_chain, capsys):
    path = plans.write("office", str(tmp_path))
    model = model_of(path, OFFICE_FLAGS)
    rooms = office.rooms_of(0)
    doors = sum(len(office.doors_of(r)) for r in rooms)
    windows = sum(len(office.windows_of(r)) for r in rooms) + 2     # and the corridor's ends
    r = model.report
    assert (r["doors"], r["windows"], r["open_gaps"]) == (doors, windows, 0)
    assert r["columns"] == 4
    assert len(r["rooms"]) == len(rooms) + 1                         # and the corridor
    assert sum(r["wall_length_used"].values()) == pytest.approx(sum(r["wall_length"].values()))
    stem = make_3d(path, tmp_path, capsys, OFFICE_FLAGS)
    ours = poly.read(stem + ".poly")
    sample = poly.read(sample_chain("office", "poly") + ".poly")
    assert wall_area(ours) == pytest.approx(wall_area(sample, top=office.STOREY), rel=0.01)
    assert wall_area(ours, "A-GLAZ") == pytest.approx(
        wall_area(sample, "A-GLAZ", top=office.STOREY), rel=0.01)
    # partition and cells find every room of the storey, and walk to each
    walk = rooms_found(stem, capsys)
    assert len(walk.rooms) == len(rooms) + 1 and not walk.skipped


# ---------------------------------------------------------------- small plans

def plan_doc(units: int = 6):
    doc = ezdxf.new("R2013")
    doc.header["$INSUNITS"] = units
    return doc, doc.modelspace()


def save(doc, tmp_path, name="plan.dxf") -> str:
    path = str(tmp_path / name)
    doc.saveas(path)
    return path


def double_room(msp, x0, y0, x1, y1, t, layer="A-WALL", miss=0.0):
    """A room's walls in double lines, t thick, the outer corners missing by `miss`."""
    msp.add_lwpolyline([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True,
                       dxfattribs={"layer": layer})
    a0, b0, a1, b1 = x0 - t, y0 - t, x1 + t, y1 + t
    for p, q in (((a0, b0), (a1 - miss, b0)), ((a1, b0 + miss), (a1, b1)),
                 ((a1, b1), (a0, b1)), ((a0, b1), (a0, b0))):
        msp.add_line(p, q, dxfattribs={"layer": layer})


def test_no_wall_layer_exits_1_naming_the_layers(tmp_path, capsys):
    doc, msp = plan_doc()
    msp.add_line((0, 0), (5, 0), dxfattribs={"layer": "MURS"})
    msp.add_line((0, 0), (0, 5), dxfattribs={"layer": "MURS"})
    msp.add_text("hall", dxfattribs={"layer": "LABELS"})
    path = save(doc, tmp_path)
    out_path = str(tmp_path / "out.dxf")
    status, out, err = run(plan2dxf, [path, "-o", out_path], capsys)
    assert status == cli.EXIT_DATA and out == "" and not os.path.exists(out_path)
    line, = err.strip().splitlines()
    assert "no wall lines" in line and "MURS (2)" in line and "--rules" in line
    # Mapped by the user's own rules, the same plan is walls
    rules = tmp_path / "plan.planmap"
    rules.write_bytes(planmap.dumps(planmap.PlanMap(
        [planmap.Rule({"layer": "murs", "role": "wall"}, "mine")])))
    status, _, err = run(plan2dxf, ["--rules", str(rules), path, "-o", out_path], capsys)
    assert status == 0, err


def test_healing_closes_near_misses_and_open_ends(tmp_path, capsys):
    doc, msp = plan_doc()
    double_room(msp, 0, 0, 4, 3, 0.2, miss=0.004)      # corners 4 mm apart
    for x in (2.0, 2.1):                                # a partition 5 mm short of the wall
        msp.add_line((x, 0.005), (x, 3.0), dxfattribs={"layer": "A-WALL"})
    model = model_of(save(doc, tmp_path))
    healed = model.report["healing"]
    assert healed["wall line ends snapped together"] == 2
    assert healed["wall line ends moved onto the line they stop at"] == 2
    assert len(model.report["rooms"]) == 2
    # Walls ending at a doorway with no jamb drawn: the open ends are closed
    doc, msp = plan_doc()
    for y in (0.0, 0.2):
        msp.add_line((0, y), (2, y), dxfattribs={"layer": "A-WALL"})
        msp.add_line((2.9, y), (5, y), dxfattribs={"layer": "A-WALL"})
    msp.add_arc((2.0, 0.2), 0.9, 0, 90, dxfattribs={"layer": "A-DOOR"})
    model = model_of(save(doc, tmp_path, "door.dxf"))
    # the doorway's two ends and the walls' far ends
    assert model.report["healing"]["open wall ends closed"] == 4
    assert model.report["doors"] == 1
    layers = {layer for layer, _ in model.faces}
    assert {"A-WALL", "A-WALL-HEAD", "A-WALL-JAMB"} <= layers


def test_self_intersecting_wall_line_is_noded(tmp_path):
    doc, msp = plan_doc()
    double_room(msp, 0, 0, 4, 3, 0.2)
    msp.add_lwpolyline([(-1, 1), (5, 1), (5, 2), (2, 2), (2, -1)], dxfattribs={"layer": "A-WALL"})
    model = model_of(save(doc, tmp_path))
    assert model.report["healing"]["self-intersecting wall lines noded"] == 1


def test_window_and_free_glass(tmp_path):
    doc, msp = plan_doc()
    for y in (0.0, 0.3):                       # a wall with a 1.2 m window gap
        msp.add_line((0, y), (2, y), dxfattribs={"layer": "A-WALL"})
        msp.add_line((3.2, y), (5, y), dxfattribs={"layer": "A-WALL"})
    for x in (2.0, 3.2):
        msp.add_line((x, 0), (x, 0.3), dxfattribs={"layer": "A-WALL"})
    msp.add_line((2.0, 0.15), (3.2, 0.15), dxfattribs={"layer": "A-GLAZ"})
    # A glass wall standing free: its pane's two lines make one face
    for x in (7.0, 7.02):
        msp.add_line((x, 0), (x, 4), dxfattribs={"layer": "Crystal"})
    model = model_of(save(doc, tmp_path))
    assert (model.report["windows"], model.report["panes"]) == (1, 1)
    glass = [f for layer, f in model.faces if layer == "A-GLAZ"]
    heights = sorted((float(f[:, 2].min()), float(f[:, 2].max())) for f in glass)
    assert heights == [(0.0, 3.0), (0.9, 2.1)]
    assert {"A-WALL-SILL", "A-WALL-HEAD"} <= {layer for layer, _ in model.faces}


def test_glass_along_a_continuous_wall_cuts_a_window(tmp_path):
    doc, msp = plan_doc()
    double_room(msp, 0, 0, 4, 3, 0.3)
    msp.add_line((1.0, -0.15), (2.5, -0.15), dxfattribs={"layer": "A-GLAZ"})
    model = model_of(save(doc, tmp_path))
    assert model.report["windows_cut"] == 1 and len(model.report["rooms"]) == 1
    jambs = [f for layer, f in model.faces if layer == "A-WALL-JAMB"]
    assert len(jambs) == 2
    assert all(np.ptp(f[:, 0]) == 0.0 and f[:, 2].min() == pytest.approx(0.9) for f in jambs)


def test_units_from_the_geometry_and_the_override(tmp_path, capsys):
    """The office plan with a header that says mm: its walls say inches."""
    path = plans.write("office", str(tmp_path))
    doc = ezdxf.readfile(path)
    doc.header["$INSUNITS"] = 4
    wrong = save(doc, tmp_path, "mm.dxf")
    status, _, err = run(plan2dxf, [wrong, "-o", str(tmp_path / "a.dxf")], capsys, quiet=False)
    assert status == 0
    assert "the header says mm" in err and "say in" in err
    assert ezdxf.readfile(str(tmp_path / "a.dxf")).header["$INSUNITS"] == 1
    status = plan2dxf.main(["-q", "--units", "mm", wrong, "-o", str(tmp_path / "b.dxf")])
    assert status == 0
    assert ezdxf.readfile(str(tmp_path / "b.dxf")).header["$INSUNITS"] == 4


def test_ignored_layers_are_named_with_their_counts(tmp_path, capsys):
    doc, msp = plan_doc()
    double_room(msp, 0, 0, 4, 3, 0.2)
    msp.add_text("KITCHEN", dxfattribs={"layer": "A-ANNO-TEXT"})
    msp.add_circle((1, 1), 0.3, dxfattribs={"layer": "I-FURN"})
    msp.add_line((0, 0), (1, 1), dxfattribs={"layer": "SKETCH"})
    path = save(doc, tmp_path)
    status, _, err = run(plan2dxf, [path, "-o", str(tmp_path / "out.dxf")], capsys, quiet=False)
    assert status == 0
    assert "ignored: A-ANNO-TEXT: 1 TEXT (default:annotation)" in err
    assert "ignored: I-FURN: 1 CIRCLE (default:furniture)" in err
    assert "ignored: SKETCH: 1 LINE (no rule matches the layer)" in err


def test_same_plan_same_bytes(tmp_path):
    path = plans.write("threeroom", str(tmp_path))
    outputs = []
    for name in ("a.dxf", "b.dxf"):
        assert plan2dxf.main(["-q", path, "-o", str(tmp_path / name)]) == 0
        outputs.append((tmp_path / name).read_bytes())
    assert outputs[0] == outputs[1]


def test_bad_options_are_usage_errors(tmp_path, capsys):
    path = plans.write("threeroom", str(tmp_path))
    for argv in (["--storey-height", "0"], ["--sill", "2.5", "--window-head", "2.1"],
                 ["--arc-angle", "120"], ["--storeys", "0"], ["--pool-depth", "-1"],
                 ["--slab-thickness", "0"], ["--storeys", "2", path], ["-", "-"]):
        status, out, err = run(plan2dxf, [*argv, path], capsys)
        assert status == cli.EXIT_USAGE and out == "", err


# ---------------------------------------------------------------- the shared plans

@pytest.mark.models
@pytest.mark.skipif(not os.path.isdir(MODELS), reason=f"no third-party models at {MODELS}")
@pytest.mark.parametrize("folder", sorted(SHARED_PLANS))
def test_shared_plan_end_to_end(folder, tmp_path, capsys):
    """A shared plan made 3D: dxf2poly reads it, its walls, openings and rooms are there."""
    path = os.path.join(MODELS, folder, SHARED_PLANS[folder])
    if not os.path.exists(path):
        pytest.skip(f"{path} is not there")
    stem = make_3d(path, tmp_path, capsys)
    pf = poly.read(stem + ".poly")
    surfaces = {p.surface.split(":")[0] for p in pf.polygons}
    assert {"A-WALL", "A-WALL-HEAD", "A-WALL-JAMB", "A-FLOR", "A-CLNG"} <= surfaces
    model = model_of(path)
    r = model.report
    used = sum(r["wall_length_used"].values()) / sum(r["wall_length"].values())
    assert used > 0.95
    if folder == "bishop-overland-plan":
        # The header says mm; the walls and door swings say inches
        assert model.units.units == "in" and "header says mm" in model.units.note
        assert r["doors"] >= 15 and r["windows"] >= 6 and len(r["rooms"]) >= 12
        assert r["doors_sliding"] >= 2              # the closets' bypass doors at least
    else:
        assert model.units.units == "m" and r["columns"] == 8 and r["panes"] >= 8
        assert r["doors"] >= 3 and "Furniture" in r["ignored"]
        # The two entrances in the glass (and the annex's door in its glass wall);
        # the two pools the paving leaves open
        assert r["doors_free"] >= 2 and len(r["pools"]) == 2


# ---------------------------------------------------------------- glass doors, pools, storeys

def crossing(pf: poly.PolyFile, p, q) -> list[str]:
    """The surfaces of the polygons that the segment p -> q passes through."""
    from shapely.geometry import Point as P2, Polygon as Poly2
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    hit = []
    for pg in pf.polygons:
        v = pg.vertices
        n = np.cross(v[1] - v[0], v[2] - v[0])
        if not np.any(n):
            continue
        dp, dq = (p - v[0]) @ n, (q - v[0]) @ n
        if dp * dq > 0.0 or dp == dq:
            continue
        x = p + (q - p) * dp / (dp - dq)
        axis = int(np.argmax(np.abs(n)))
        keep = [i for i in range(3) if i != axis]
        if Poly2(v[:, keep]).buffer(1e-9).covers(P2(x[keep])):
            hit.append(pg.surface)
    return hit


def test_door_in_a_glass_wall_is_a_doorway(tmp_path, capsys):
    """The pavilion's entrances: a double door where a glass wall stops."""
    path = plans.write("glass-hall", str(tmp_path))
    r = model_of(path).report
    assert (r["doors"], r["doors_free"], r["windows"], r["panes"]) == (1, 1, 0, 2)
    assert len(r["rooms"]) == 2                # the glass wall and its door close both halves
    stem = make_3d(path, tmp_path, capsys)
    pf = poly.read(stem + ".poly")
    y = plans.HALL_GLASS_Y
    mid = sum(plans.HALL_DOOR) / 2
    # Through the doorway nothing stands, below the head nor above (the glass stops there)
    for z in (1.0, 2.5):
        assert crossing(pf, (mid, y - 1, z), (mid, y + 1, z)) == []
    # Beside it, the glass
    assert [s.split(":")[0] for s in crossing(pf, (2.0, y - 1, 1.0), (2.0, y + 1, 1.0))] \
        == ["A-GLAZ"]
    # Glass drawn on across the doorway: glass above the door head, the doorway open below
    (tmp_path / "transom").mkdir()
    path = plans.write("glass-hall", str(tmp_path / "transom"), transom=True)
    r = model_of(path).report
    assert (r["doors"], r["doors_free"]) == (1, 1)
    model = model_of(path)
    transoms = [f for layer, f in model.faces if layer == "A-GLAZ"
                and f[:, 2].min() == pytest.approx(2.1)]
    assert len(transoms) == 1 and transoms[0][:, 2].max() == pytest.approx(3.0)
    assert np.ptp(transoms[0][:, 0]) == pytest.approx(plans.HALL_DOOR[1] - plans.HALL_DOOR[0])
    # With the glass frosted (opaque to cells: a .scmap for dxf2sc), partition and
    # cells find the two rooms and the tour walks from one to the other through the door
    # (a doorway of a door's size: open to the ceiling, it would join them into one)
    stem = make_3d(path, tmp_path / "transom", capsys)
    frosted = tmp_path / "frosted.scmap"
    frosted.write_text('{"format":"walkthrough.scmap","version":"1.0","provenance":[]}\n'
                       '{"layer":"A-GLAZ*","reflectance":[0.5,0.5,0.5],'
                       '"transmittance":[0.0,0.0,0.0],"opaque":true}\n')
    status, _, err = run(dxf2sc, ["--map", str(frosted), stem + ".dxf", stem + ".poly",
                                  "-o", stem + ".sc"], capsys)
    assert status == 0, err
    walk = rooms_found(stem, capsys)
    assert len(walk.rooms) == 2 and not walk.skipped
    a, b = plans.HALL_DOOR
    assert [d for d in walk.doorways if a < d[0] < b and abs(d[1] - y) < 0.3]


def test_door_between_a_wall_and_a_column_gets_a_lintel(tmp_path):
    """A door swing at no gap, between a wall's face and a column: a doorway
    with wall above its head (no glass at either end)."""
    doc, msp = plan_doc()
    msp.add_lwpolyline([(0, 0), (5, 0), (5, 0.2), (0, 0.2)], close=True,
                       dxfattribs={"layer": "A-WALL"})
    msp.add_lwpolyline([(1.85, 1.2), (2.15, 1.2), (2.15, 1.5), (1.85, 1.5)], close=True,
                       dxfattribs={"layer": "A-COLS"})
    msp.add_arc((2.0, 0.2), 0.9, 0, 90, dxfattribs={"layer": "A-DOOR"})
    msp.add_line((2.0, 0.2), (2.9, 0.2), dxfattribs={"layer": "A-DOOR"})
    model = model_of(save(doc, tmp_path))
    r = model.report
    assert (r["doors"], r["doors_free"]) == (1, 1)
    (door,) = r["openings"]
    assert door.lintel and not door.transom
    assert door.mid[:, 1].tolist() == pytest.approx([0.2, 1.2]) or \
        door.mid[:, 1].tolist() == pytest.approx([1.2, 0.2])
    heads = [f for layer, f in model.faces if layer == "A-WALL-HEAD"]
    assert len(heads) == 5                      # four sides and the soffit
    assert all(f[:, 2].min() == pytest.approx(2.1) for f in heads)


def test_sliding_door_is_a_door_not_a_window(tmp_path):
    r = model_of(plans.write("sliding", str(tmp_path))).report
    assert (r["doors"], r["doors_sliding"], r["windows"], r["open_gaps"]) == (1, 1, 1, 0)
    (door,) = [o for o in r["openings"] if o.kind == "door"]
    (window,) = [o for o in r["openings"] if o.kind == "window"]
    assert door.sliding and (door.sill, door.head) == (0.0, pytest.approx(2.1))
    assert sorted(door.mid[:, 0]) == pytest.approx(plans.SLIDING)
    assert sorted(window.mid[:, 0]) == pytest.approx(plans.SLIDING_WINDOW)


def test_pool_gets_no_floor_slab(tmp_path, capsys):
    path = plans.write("pool", str(tmp_path))
    model = model_of(path)
    r = model.report
    x0, y0, x1, y1 = plans.POOL_BASIN
    a0, b0, a1, b1 = plans.POOL_DRAWN
    assert r["pools_drawn"] == 1
    assert sorted(p.area for p in r["pools"]) == pytest.approx([(a1 - a0) * (b1 - b0),
                                                                (x1 - x0) * (y1 - y0)])
    stem = make_3d(path, tmp_path, capsys)
    pf = poly.read(stem + ".poly")
    for cx, cy in (((x0 + x1) / 2, (y0 + y1) / 2), ((a0 + a1) / 2, (b0 + b1) / 2)):
        # Straight down through the pool: no floor at z = 0, the pool's floor 0.6 m down
        hits = crossing(pf, (cx, cy, 1.0), (cx, cy, -5.0))
        assert [s.split(":")[0] for s in hits if not s.startswith("A-CLNG")] == ["A-FLOR-POOL"]
        pool_floor = [p for p in pf.polygons if p.surface.startswith("A-FLOR-POOL")
                      and np.ptp(p.vertices[:, 2]) == 0.0]
        assert {float(p.vertices[0, 2]) for p in pool_floor} == {-0.6}
    # Paving beside the basin is floor
    hits = crossing(pf, (x0 - 0.5, y0 + 0.5, 1.0), (x0 - 0.5, y0 + 0.5, -5.0))
    assert [s.split(":")[0] for s in hits] == ["A-FLOR"]
    # --pool-depth 0: no floor there at all
    flat = model_of(path, ["--pool-depth", "0"])
    assert not any(layer == "A-FLOR-POOL" for layer, _ in flat.faces)


def test_storeys_stack_with_a_stair_between(tmp_path, capsys):
    """The office's ground and first storeys as two plans: the flight drawn on
    the ground plan becomes steps under an opening in the slab, and the tour
    walks up them to every room of the first storey."""
    paths = plans.write_storeys(str(tmp_path), 2)
    flags = OFFICE_FLAGS
    stem = str(tmp_path / "model")
    status, _, err = run(plan2dxf, [*flags, *paths, "-o", stem + ".dxf"], capsys, quiet=False)
    assert status == 0, err
    assert "storeys: 2" in err and "17 treads as steps" in err
    for stage, argv in ((dxf2poly, [stem + ".dxf", "-o", stem + ".poly"]),
                        (dxf2sc, [stem + ".dxf", stem + ".poly", "-o", stem + ".sc"])):
        status, _, err = run(stage, argv, capsys)
        assert status == 0, err
    pf = poly.read(stem + ".poly")                  # in inches, as the plans
    top = office.STOREY
    pitch = top + plan.Settings().slab_thickness / INCH      # a storey and the slab above
    zs = [p.vertices[:, 2] for p in pf.polygons]
    assert max(z.max() for z in zs) == pytest.approx(pitch + top)
    # 17 treads, 18 even risers from one floor to the next
    treads = sorted({round(float(p.vertices[0, 2]), 6) for p in pf.polygons
                     if p.surface.startswith("A-FLOR-STRS") and np.ptp(p.vertices[:, 2]) == 0})
    rise = pitch / office.RISERS
    assert treads == pytest.approx([rise * (j + 1) for j in range(office.RISERS - 1)])
    # The slab has an opening over the flight: straight up from its middle tread, nothing
    lane = office.flight_lane(0)
    x, y = (lane[0] + lane[1]) / 2, (office.FLIGHT_Y0 + office.FLIGHT_Y1) / 2
    assert crossing(pf, (x, y, 0.6 * top), (x, y, 1.5 * top)) == []
    # Every room of both storeys is walked to, the upper ones up the steps (the
    # stairwell's two storeys are one room through the slab's opening)
    walk = rooms_found(stem, capsys)
    per_storey = [len(office.rooms_of(k)) + 1 for k in (0, 1)]        # and the corridor
    assert len(walk.rooms) == sum(per_storey) - 1 and not walk.skipped
    upper = [r for r in walk.rooms if r.stop[2] > pitch]
    assert len(upper) >= per_storey[1] - 1
    # --storeys N stacks one plan N times
    model = model_of(paths[0], OFFICE_FLAGS)
    assert model.report["storey_count"] == 1
    status = plan2dxf.main(["-q", *OFFICE_FLAGS, "--storeys", "3", paths[0],
                            "-o", str(tmp_path / "three.dxf")])
    assert status == 0
    faces = ezdxf.readfile(str(tmp_path / "three.dxf")).modelspace()
    zmax = max(max(v[2] for v in (f.vertices if f.dxftype() == "MESH" else
                                  [f[i] for i in range(4)])) for f in faces)
    assert zmax == pytest.approx(2 * pitch + top, rel=1e-6)


def test_storeys_in_different_units_exit_1(tmp_path, capsys):
    metres = plans.write("sliding", str(tmp_path))
    inches = plans.write_storeys(str(tmp_path), 1)[0]
    status, out, err = run(plan2dxf, [metres, inches, "-o", str(tmp_path / "m.dxf")], capsys)
    assert status == cli.EXIT_DATA and out == "" and not (tmp_path / "m.dxf").exists()
    line, = err.strip().splitlines()
    assert inches in line and "in in" in line and "in m" in line and "--units" in line


def test_layers_tagged_by_storey_are_storeys(tmp_path, capsys):
    """One plan drawing two storeys on layers L1-... and L2-...: two storeys,
    each read by its layers' names without the tag; a stair on L1's stair
    layer gives steps under an opening in the slab."""
    doc, msp = plan_doc()
    for tag, (x1, y1) in (("L1", (8.0, 6.0)), ("L2", (6.0, 6.0))):
        double_room(msp, 0, 0, x1, y1, 0.2, layer=f"{tag}-A-WALL")
    for x in (1.0, 2.0):                         # a flight of 10 treads 0.28 m deep, +y
        msp.add_line((x, 1.0), (x, 3.8), dxfattribs={"layer": "L1-A-FLOR-STRS"})
    for j in range(11):
        msp.add_line((1.0, 1.0 + 0.28 * j), (2.0, 1.0 + 0.28 * j),
                     dxfattribs={"layer": "L1-A-FLOR-STRS"})
    msp.add_line((0, 0), (9, 9), dxfattribs={"layer": "SKETCH"})
    path = save(doc, tmp_path)
    status, _, err = run(plan2dxf, [path, "-o", str(tmp_path / "out.dxf")], capsys, quiet=False)
    assert status == 0, err
    assert "storeys: 2" in err and "10 treads as steps" in err
    assert f"ignored: SKETCH: 1 LINE ({plan.UNTAGGED})" in err
    model = model_of(path)
    r = model.report
    assert r["storey_count"] == 2 and r["flights"] == 1
    assert [len(s["rooms"]) for s in r["storeys"]] == [1, 1]
    pitch = r["pitch"]
    assert pitch == pytest.approx(3.3)
    walls = [f for layer, f in model.faces if layer == "A-WALL" and np.ptp(f[:, 2]) > 0]
    upper = [f for f in walls if f[:, 2].min() >= pitch - 1e-9]
    assert upper and all(f[:, 0].max() <= 6.2 + 1e-9 for f in upper)   # L2 is the smaller
    treads = sorted({float(f[0, 2]) for layer, f in model.faces
                     if layer == "A-FLOR-STRS" and np.ptp(f[:, 2]) == 0})
    assert treads == pytest.approx([pitch / 11 * (j + 1) for j in range(10)])
