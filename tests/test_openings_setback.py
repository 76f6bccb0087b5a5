"""openings: windows set back from their wall, reveals, doors by name, and the
samples that have them.

Small hand-made walls with known answers (a window set back 0.1 m behind
and in front of its wall, one too far, one not parallel, a window between
a wall's two faces, a partition and its door drawn from both sides, names
that are and are not openings); the eplus sample, whose ground floor's
windows are set back 5 to 25 cm and whose doors lie on partitions drawn
from both sides; and the samples without such openings, which the new
rules leave as they were.

Closed means: every edge, split at every vertex lying on it, is shared by
exactly two polygons (the edge of a wall's outline aside), traversed in
opposite directions where both polygons belong to one consistently
oriented surface; and rays aimed through the gap round a set-back window
are blocked.
"""
from __future__ import annotations

import math
import re
from collections import Counter

import numpy as np
import pytest

from formats import poly
from samples.eplus import generate as eplus
from stages import dxf2poly, openings
from walklib.geom.polygon import unit_normal
from walklib.geom.rays import intersect_reference, triangles_of
from walklib.repair import openings as cut
from test_repair import make, rect_xz


# ---------------------------------------------------------------- helpers

def flipped(v):
    return list(v)[::-1]


def edge_uses(polygons, digits=9) -> dict[tuple, list[tuple[int, int]]]:
    """Every edge of the polygons split at every vertex lying inside it:
    {(a, b) with a < b, rounded: [(polygon index, +1 if run a -> b else -1)]}."""
    points = np.unique(np.round(np.concatenate([p.vertices for p in polygons]), digits), axis=0)
    uses: dict[tuple, list[tuple[int, int]]] = {}
    for k, p in enumerate(polygons):
        v = np.round(p.vertices, digits)
        for i in range(len(v)):
            a, b = v[i], v[(i + 1) % len(v)]
            edge = b - a
            t = (points - a) @ edge / (edge @ edge)
            off = np.linalg.norm(points - a - np.outer(t, edge), axis=1)
            inside = (off < 10.0 ** -(digits - 2)) & (t > 1e-12) & (t < 1 - 1e-12)
            chain = [a] + [points[j] for j in np.flatnonzero(inside)[np.argsort(t[inside])]] + [b]
            for s, e in zip(chain[:-1], chain[1:]):
                s, e = tuple(s.tolist()), tuple(e.tolist())
                key, sign = ((s, e), 1) if s < e else ((e, s), -1)
                uses.setdefault(key, []).append((k, sign))
    return uses


def on_outline(segment, outline) -> bool:
    """Whether a segment lies along an edge of a polygon's outline (k, 3)."""
    a, b = (np.array(x) for x in segment)
    for i in range(len(outline)):
        p, q = outline[i], outline[(i + 1) % len(outline)]
        d = q - p
        for x in (a, b):
            t = (x - p) @ d / (d @ d)
            if not (-1e-9 <= t <= 1 + 1e-9 and np.linalg.norm(x - p - t * d) < 1e-7):
                break
        else:
            return True
    return False


def assert_closed(polygons, outlines=(), glass=(), triple=()):
    """Every edge shared by exactly two polygons, opposite ways, except edges
    along the given wall outlines (free), edges of the glass polygons (their
    orientation is their own) and edges of the triple polygons (shared by
    three: a window between two reveals)."""
    for segment, use in edge_uses(polygons).items():
        if any(on_outline(segment, o) for o in outlines):
            continue
        owners = {k for k, _ in use}
        expected = 3 if owners & set(triple) else 2
        assert len(use) == expected, (segment, [polygons[k].parents for k, _ in use])
        oriented = [s for k, s in use if k not in glass]
        if len(oriented) == 2:
            assert sum(oriented) == 0, (segment, [polygons[k].parents for k, _ in use])


def first_hits(polygons, origins, directions):
    """(polygon index (n,), t (n,)) of rays against the polygons."""
    triangles, owner = triangles_of([(k, p.vertices) for k, p in enumerate(polygons)])
    return intersect_reference(triangles, owner, np.asarray(origins, float),
                               np.asarray(directions, float))


def kinds(polygons, pf):
    """Output polygons sorted into wall pieces, reveals and kept openings by parents."""
    out = {"pieces": [], "reveals": [], "kept": []}
    for k, p in enumerate(polygons):
        if len(p.parents) == 2:
            out["reveals"].append(k)
        elif cut.is_opening(pf.polygons[p.parents[0]], cut.DEFAULT_LAYERS, cut.DEFAULT_ACI,
                            [], cut.DEFAULT_NAMES):
            out["kept"].append(k)
        else:
            out["pieces"].append(k)
    return out


WALL = rect_xz(0, 4, 0, 3)


# ---------------------------------------------------------------- set back

@pytest.mark.parametrize("y, facing", [(0.1, 1), (-0.1, 1), (0.1, -1)],
                         ids=["behind", "in front", "behind facing in"])
def test_a_window_set_back_is_cut_through_its_wall_and_closed_by_four_reveals(y, facing):
    window = rect_xz(1, 3, 1, 2, y=y)
    pf = make([("A-WALL", WALL), ("A-GLAZ", window if facing > 0 else flipped(window))])
    result = cut.cut_openings(pf)
    out = result.polyfile.polygons
    got = kinds(out, pf)
    assert len(got["pieces"]) == 4 and len(got["reveals"]) == 4 and len(got["kept"]) == 1
    # The glass stays where it is, as drawn
    assert np.array_equal(out[got["kept"][0]].vertices, pf.polygons[1].vertices)
    # Reveals: the wall's surface, parents wall and window, planar, their own normals
    for k in got["reveals"]:
        r = out[k]
        assert r.surface == "A-WALL" and r.parents == [0, 1] and r.source["handle"] == "10"
        assert np.allclose(unit_normal(r.vertices), r.normal)
        assert abs(r.normal[1]) < 1e-12
        assert np.ptp(r.vertices[:, 1]) == pytest.approx(0.1)
    assert_closed(out, outlines=[np.array(WALL)], glass=got["kept"])
    assert result.counts() == {"opening set back, reveals added": 1, "wall cut": 1}
    assert result.notes == ["openings found 1: on their wall 0, set back and projected 1, "
                            "unhosted 0; reveal faces added 4"]


def test_reveals_of_a_window_behind_its_wall_face_into_the_opening():
    pf = make([("A-WALL", WALL), ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.1))])
    out = cut.cut_openings(pf).polyfile.polygons
    axis = np.array([2.0, 0.0, 1.5])
    for r in (p for p in out if len(p.parents) == 2):
        centre = r.vertices.mean(axis=0)
        towards = axis - centre
        towards[1] = 0.0
        assert r.normal @ towards > 0


def test_rays_through_the_gap_round_a_set_back_window_are_blocked():
    """From the room behind the wall towards points of the hole: every ray
    meets the glass or a reveal before the wall's plane; with the reveals
    taken out, those that miss the glass get through."""
    pf = make([("A-WALL", WALL), ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.1))])
    out = cut.cut_openings(pf).polyfile.polygons
    rng = np.random.default_rng(7)
    origins = np.column_stack([rng.uniform(-1, 5, 400), rng.uniform(0.3, 2.0, 400),
                               rng.uniform(0, 3, 400)])
    targets = np.column_stack([rng.uniform(1.001, 2.999, 400), np.zeros(400),
                               rng.uniform(1.001, 1.999, 400)])
    hit, t = first_hits(out, origins, targets - origins)
    assert np.all(hit >= 0) and np.all(t < 1.0)
    assert {len(out[k].parents) for k in hit} == {1, 2}    # glass and reveals both
    without = [p for p in out if len(p.parents) == 1]
    hit, t = first_hits(without, origins, targets - origins)
    assert np.any(hit < 0)


def test_a_window_beyond_the_setback_or_not_parallel_is_not_cut():
    far = make([("A-WALL", WALL), ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.5))])
    result = cut.cut_openings(far)
    assert [c.line() for c in result.changes] == ["opening on no wall (kept): polygon 1: A-GLAZ"]
    assert len(result.polyfile.polygons) == 2
    # A setback of 0.6 m reaches it
    wider = cut.cut_openings(far, setback=0.6)
    assert wider.counts() == {"opening set back, reveals added": 1, "wall cut": 1}
    # Turned 10 degrees about its vertical axis: not parallel
    c, s = math.cos(math.radians(10)), math.sin(math.radians(10))
    turned = [[2 + (x - 2) * c, 0.1 + (x - 2) * s, z] for x, _, z in rect_xz(1, 3, 1, 2)]
    result = cut.cut_openings(make([("A-WALL", WALL), ("A-GLAZ", turned)]))
    assert result.counts() == {"opening on no wall (kept)": 1}
    assert result.notes[0].endswith("set back and projected 0, unhosted 1; reveal faces added 0")


def test_a_window_whose_projection_the_wall_does_not_cover_is_not_cut():
    # Half of it beyond the wall's end
    pf = make([("A-WALL", WALL), ("A-GLAZ", rect_xz(3, 5, 1, 2, y=0.1))])
    assert cut.cut_openings(pf).counts() == {"opening on no wall (kept)": 1}
    # Covered by two walls of one plane together: both are cut
    pf = make([("A-WALL", rect_xz(0, 2.5, 0, 3)), ("A-WALL", rect_xz(2.5, 4, 0, 3)),
               ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.1))])
    result = cut.cut_openings(pf)
    assert result.counts() == {"opening set back, reveals added": 1, "wall cut": 2}
    out = result.polyfile.polygons
    got = kinds(out, pf)
    # Each reveal continues the wall at the middle of its edge: the right one the second
    assert sorted(out[k].parents[0] for k in got["reveals"]) == [0, 0, 0, 1]
    assert_closed(out, outlines=[np.array(rect_xz(0, 2.5, 0, 3)),
                                 np.array(rect_xz(2.5, 4, 0, 3))], glass=got["kept"])


def test_the_nearest_covering_wall_is_the_one_cut():
    pf = make([("A-WALL", WALL), ("A-WALL", rect_xz(0, 4, 0, 3, y=0.3)),
               ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.4))])
    result = cut.cut_openings(pf)
    assert result.counts() == {"opening set back, reveals added": 1, "wall cut": 1}
    assert {p.parents[0] for p in result.polyfile.polygons if len(p.parents) == 2} == {1}


def test_a_window_between_the_two_faces_of_a_wall_cuts_both():
    outer, inner = rect_xz(0, 4, 0, 3), flipped(rect_xz(0, 4, 0, 3, y=0.25))
    pf = make([("A-WALL-EXTR", outer), ("A-WALL", inner),
               ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.1))])
    result = cut.cut_openings(pf)
    out = result.polyfile.polygons
    got = kinds(out, pf)
    assert len(got["pieces"]) == 8 and len(got["reveals"]) == 8 and len(got["kept"]) == 1
    assert Counter(out[k].surface for k in got["reveals"]) == {"A-WALL-EXTR": 4, "A-WALL": 4}
    assert result.counts() == {"opening set back, reveals added": 1, "wall cut": 2}
    assert [c.detail for c in result.changes if c.kind == cut.SET_BACK] == [
        "projected onto polygon 0 (0.1 m away) and polygon 1 (0.15 m away): 8 reveal faces"]
    assert_closed(out, outlines=[np.array(outer), np.array(inner)], glass=got["kept"],
                  triple=got["kept"])
    # Through the wall, near and far from the axis: the glass or a reveal
    rng = np.random.default_rng(3)
    origins = np.column_stack([rng.uniform(-2, 6, 300), np.full(300, -1.0),
                               rng.uniform(-1, 4, 300)])
    targets = np.column_stack([rng.uniform(1.001, 2.999, 300), np.full(300, 0.25),
                               rng.uniform(1.001, 1.999, 300)])
    hit, t = first_hits(out, origins, targets - origins)
    assert np.all(hit >= 0) and np.all(t < 1.0)


def test_a_window_drawn_from_both_sides_of_a_partition_shares_one_reveal():
    window = rect_xz(1, 3, 1, 2, y=0.1)
    pf = make([("ZONE_A:aci43", WALL), ("ZONE_B:aci43", flipped(WALL)),
               ("ZONE_A:aci143", window), ("ZONE_B:aci143", flipped(window))])
    result = cut.cut_openings(pf)
    out = result.polyfile.polygons
    reveals = [p for p in out if len(p.parents) == 2]
    # Four reveals, continuing the face that has the window behind it
    assert len(reveals) == 4 and {p.surface for p in reveals} == {"ZONE_A:aci43"}
    twin = [c.line() for c in result.changes if c.kind == cut.SET_BACK][1]
    assert twin.endswith(": shares the hole and reveals of opening 2")
    assert result.notes == ["openings found 2: on their wall 0, set back and projected 2, "
                            "unhosted 0; reveal faces added 4"]
    # Each partition face has one hole
    assert result.counts()["wall cut"] == 2


# ---------------------------------------------------------------- doors and names

def test_a_door_on_a_partition_drawn_from_both_sides_cuts_both_faces():
    door = rect_xz(1, 2, 0, 2.1)
    faces = [("Office Partition", WALL), ("Corridor Partition", flipped(WALL)),
             ("Office Door", door), ("Corridor Door", flipped(door))]
    result = cut.cut_openings(make(faces))
    out = result.polyfile.polygons
    assert [p.surface for p in out] == ["Office Partition", "Corridor Partition"]
    assert all(len(p.vertices) == 8 for p in out)      # one concave piece each
    assert result.counts() == {"opening removed": 2, "wall cut": 2}
    assert [c.detail for c in result.changes if c.kind == cut.HOLE_CUT] == [
        "by opening 2, 3: 1 pieces"] * 2
    kept = cut.cut_openings(make(faces), keep=True).polyfile.polygons
    assert [p.surface for p in kept] == [f for f, _ in faces]


@pytest.mark.parametrize("name, is_one", [
    ("Door_1", True), ("EXTDOOR", True), ("Window 3", True), ("GLASS", True),
    ("Glazing", True), ("A-OPENING-1", True), ("Zone 1:aci45", True), ("A-WIND", True),
    ("windowframe", False), ("Door Frame", False), ("WINDOW_SILL", False), ("Jamb", False),
    ("Outdoor Wall", False), ("Wall", False), ("GlView", False)])
def test_default_names_of_openings(name, is_one):
    p = make([(name, WALL)]).polygons[0]
    assert cut.is_opening(p, cut.DEFAULT_LAYERS, cut.DEFAULT_ACI, [], cut.DEFAULT_NAMES) == is_one
    assert not cut.is_opening(p, [], [], [], [])


def test_no_defaults_finds_no_door_by_name():
    pf = make([("Wall", WALL), ("Door", rect_xz(1, 2, 0, 2.1))])
    assert cut.cut_openings(pf).counts() == {"opening removed": 1, "wall cut": 1}
    assert cut.cut_openings(pf, defaults=False).changes == []


def test_the_program_reports_counts_and_takes_a_setback(tmp_path, capsys):
    pf = make([("A-WALL", WALL), ("A-GLAZ", rect_xz(1, 3, 1, 2, y=0.2))])
    (tmp_path / "m.poly").write_bytes(poly.dumps(pf))
    assert openings.main([str(tmp_path / "m.poly"), "--setback", "0.15",
                          "-o", str(tmp_path / "a.poly")]) == 0
    assert "set back and projected 0, unhosted 1" in capsys.readouterr().err
    assert openings.main([str(tmp_path / "m.poly"), "-o", str(tmp_path / "b.poly")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[-2:] == [
        "openings: openings found 1: on their wall 0, set back and projected 1, unhosted 0; "
        "reveal faces added 4",
        "openings: 2 polygons in, 9 out; opening set back, reveals added 1, wall cut 1"]
    assert poly.read(str(tmp_path / "b.poly")).extra["counts"] == {
        "opening set back, reveals added": 1, "wall cut": 1}
    assert openings.main([str(tmp_path / "m.poly"), "--setback", "-1"]) == 2


# ---------------------------------------------------------------- samples

@pytest.fixture(scope="module")
def eplus_poly(tmp_path_factory) -> poly.PolyFile:
    folder = tmp_path_factory.mktemp("eplus")
    eplus.generate(str(folder))
    assert dxf2poly.main([str(folder / "eplus.dxf"), "-o", str(folder / "eplus.poly"), "-q"]) == 0
    return poly.read(str(folder / "eplus.poly"))


def _windows(pf):
    return [i for i, p in enumerate(pf.polygons) if p.surface.endswith(f":aci{eplus.WINDOW}")]


def _cut_by(result) -> set[int]:
    """Ids of the openings named by the 'wall cut' changes."""
    out = set()
    for c in result.changes:
        if c.kind == cut.HOLE_CUT:
            out |= {int(m) for m in re.findall(r"(\d+)(?: set back)?(?:, |$)",
                                               c.detail.split(":")[0][len("by opening "):])}
    return out


def test_eplus_every_window_s_wall_is_cut_and_closed(eplus_poly):
    pf = eplus_poly
    windows = _windows(pf)
    doors = [i for i, p in enumerate(pf.polygons) if p.surface.endswith(f":aci{eplus.DOOR}")]
    set_back = [i for i in windows if pf.polygons[i].source["layer"].startswith("GF_")]
    assert len(windows) == 45 and len(set_back) == 22 and len(doors) == 21
    result = cut.cut_openings(pf, keep=True)
    assert _cut_by(result) >= {pf.polygons[i].id for i in windows + doors}
    assert len(_cut_by(result) & {pf.polygons[i].id for i in windows}) == len(windows)
    assert result.notes == ["openings found 66: on their wall 44, set back and projected 22, "
                            "unhosted 0; reveal faces added 88",
                            "glazing kept as its own surface in its cut wall: 23 faces "
                            "(--glass hole removes them)"]
    out = result.polyfile.polygons
    # Around each set-back window: its reveals' edges each shared by two, opposite ways
    uses = edge_uses(out)
    reveals = [k for k, p in enumerate(out) if len(p.parents) == 2]
    assert len(reveals) == 88
    for segment, use in uses.items():
        if {k for k, _ in use} & set(reveals):
            assert len(use) == 2 and sum(s for _, s in use) == 0, segment
    # Rays from 1 m inside and from 1 m outside the wall through each window's
    # middle meet the glass first
    kept = {p.parents[0]: k for k, p in enumerate(out) if len(p.parents) == 1}
    setback = {(0, -1): 0.10, (1, 0): 0.20, (0, 1): 0.05, (-1, 0): 0.25}
    origins, directions, expected = [], [], []
    for i in windows:
        w = pf.polygons[i]
        n = w.normal                        # out of its zone
        depth = setback[(round(n[0]), round(n[1]))] if i in set_back else 0.0
        middle = w.vertices.mean(axis=0)
        origins += [middle - n, middle + (1.0 + depth) * n]
        directions += [n, -n]
        expected += [kept[w.id]] * 2
    hit, _ = first_hits(out, origins, directions)
    assert hit.tolist() == expected
    # Before: from outside, each set-back window's ray met its wall
    outside = [2 * windows.index(i) + 1 for i in set_back]
    hit, _ = first_hits(pf.polygons, np.array(origins)[outside], np.array(directions)[outside])
    assert all(pf.polygons[h].surface.endswith(f":aci{eplus.WALL}") for h in hit)


def test_eplus_doorways_open_and_glass_stays_by_default(eplus_poly):
    pf = eplus_poly
    result = cut.cut_openings(pf)
    surfaces = Counter(p.surface.rsplit(":", 1)[1] for p in result.polyfile.polygons)
    # Doors become holes; panes stay: 22 set back in their reveals, 23 in their cut walls
    assert surfaces[f"aci{eplus.DOOR}"] == 0 and surfaces[f"aci{eplus.WINDOW}"] == 22 + 23
    assert result.counts()["opening removed"] == 21
    result = cut.cut_openings(pf, glass="hole")
    surfaces = Counter(p.surface.rsplit(":", 1)[1] for p in result.polyfile.polygons)
    assert surfaces[f"aci{eplus.DOOR}"] == 0 and surfaces[f"aci{eplus.WINDOW}"] == 22
    assert result.counts()["opening removed"] == 23 + 21


@pytest.mark.parametrize("name", ["threeroom", "office", "hall"])
def test_samples_without_set_back_openings_are_unchanged(sample_chain, name):
    """The name heuristics and the setback find nothing new in the samples
    drawn with NCS layers: the output is the bytes of the rules before them
    (NCS layers and EnergyPlus colours, openings on their wall only)."""
    pf = poly.read(sample_chain(name, "poly") + ".poly")
    now = cut.cut_openings(pf)
    before = cut.cut_openings(pf, layers=cut.DEFAULT_LAYERS, acis=cut.DEFAULT_ACI,
                              defaults=False, setback=0.0)
    assert poly.dumps(now.polyfile) == poly.dumps(before.polyfile)
    assert now.changes == before.changes
