"""Adaptive refinement of the display mesh at shadow edges (walklib/lighting/refine.py),
on the Ward room divided by partitions (samples/wardroom/partitions.py) against its
Mitsuba 3 reference, and the penumbra's second look in the gather."""
import os

import numpy as np
import pytest

from formats import circuit, patch, poly, sc
from formats.area import polygon_area
from samples.wardroom import generate as wardroom
from samples.wardroom import partitions
from stages import radiosity
from walklib import cli
from walklib.lighting import gather, patches
from walklib.measure import ward

HERE = os.path.dirname(os.path.abspath(__file__))
WARD = os.path.join(HERE, "..", "samples", "wardroom")


def _scene(folder, name: str) -> str:
    """The chain of a partitions scene to its .circuit, in folder."""
    from conftest import written_chain
    return written_chain(str(folder), name,
                         lambda here: partitions.generate_scene(here, partitions.SCENES[name]),
                         "circuit")


@pytest.fixture(scope="module")
def stub(tmp_path_factory):
    """The free-standing partition's chain to its .circuit."""
    return _scene(tmp_path_factory.mktemp("stub"), "ward-stub")


def _model(stem):
    return poly.read(stem + ".poly"), sc.read(stem + ".sc"), circuit.read(stem + ".circuit")


def _edges_on_boundary(polygon, a, b, tol) -> bool:
    """Whether segment a-b lies along the polygon's boundary."""
    v = polygon.vertices
    for p, q in zip(v, np.roll(v, -1, axis=0)):
        d = q - p
        length = np.linalg.norm(d)
        for x in (a, b):
            t = float(np.clip((x - p) @ d / length ** 2, 0.0, 1.0))
            if np.linalg.norm(p + t * d - x) > tol:
                break
        else:
            return True
    return False


def test_the_refined_mesh_tiles_each_polygon_without_t_junctions(stub):
    pf, scf, cf = _model(stub)
    pfile, sol = patches.radiosity(pf, scf, cf, patch_size=0.5, rays=5e4, gather_rays=16,
                                   gather_direct=16, grade=0.5, refine_depth=2, refine_tol=0.02)
    assert sum(sol.stats["refine"]["split"]) > 0
    assert pfile.counts["patches"] == sum(len(r.patches) for r in pfile.polygons)
    by_id = {p.id: p for p in pf.polygons}
    for rec in pfile.polygons:
        polygon = by_id[rec.polygon]
        v = rec.vertices
        count = {}
        area = 0.0
        for ids in rec.patches:
            assert len(ids) in (3, 4)
            c = v[ids]
            n = np.cross(c[1] - c[0], c[2] - c[0])
            if len(ids) == 4:
                n = n + np.cross(c[2] - c[0], c[3] - c[0])
            # counter-clockwise seen from the polygon's front
            assert n @ polygon.normal > 0
            area += 0.5 * np.linalg.norm(n)
            for a, b in zip(ids, ids[1:] + ids[:1]):
                key = (min(a, b), max(a, b))
                count[key] = count.get(key, 0) + 1
        assert area == pytest.approx(polygon_area(polygon.vertices), rel=1e-9)
        # An edge is shared by two patches, or lies on the polygon's edge: no T-junction
        assert max(count.values()) <= 2
        for (a, b), k in count.items():
            if k == 1:
                assert _edges_on_boundary(polygon, v[a], v[b], 1e-9 * 10.0)


def test_the_default_follows_the_shadow_edges_to_the_reference(stub, tmp_path):
    """Measured (seed 1): at most 3.7% off and 0.69% RMS at the 328 points (24.6% and
    3.6% unrefined); the rows across the shadow edges were the worst before."""
    ref = ward.read_reference(os.path.join(WARD, "ward-stub.reference.jsonl"))
    scene = partitions.SCENES["ward-stub"]
    assert [tuple(s.position) + tuple(s.normal) for s in ref.sites] == \
        [tuple(p) for p in partitions.points(scene)]
    pf, scf, _ = _model(stub)
    errors = {}
    for name, extra in (("default", []), ("unrefined", ["--refine", "0"])):
        out = str(tmp_path / f"{name}.1.patch")
        assert radiosity.main(["-q", stub + ".poly", stub + ".sc", stub + ".circuit", *extra,
                               "-o", out]) == 0
        display, _, rho = ward.values_at(patch.read(out), pf, scf, ref.sites)
        errors[name] = ward.point_errors(display / rho, ref.irradiance)
    assert errors["default"]["max"] < 0.06 and errors["default"]["rms"] < 0.015
    assert errors["unrefined"]["max"] > 0.15
    rows = np.arange(len(ref.sites) - 21 * len(scene.rows), len(ref.sites))
    assert errors["default"]["per_point"][rows].max() < 0.06 < \
        errors["unrefined"]["per_point"][rows].max()


def test_smooth_light_is_hardly_refined(tmp_path):
    """Ward's undivided room has no shadow edge: refinement splits few of its patches
    (measured: 6 of 2,965 at the default)."""
    from conftest import written_chain
    stem = written_chain(str(tmp_path), "wardroom", wardroom.generate, "circuit")
    pf, scf, cf = _model(stem)
    pfile, sol = patches.radiosity(pf, scf, cf, patch_size=patches.parse_length("14in", "m"),
                                   rays=1e5, gather_rays=64, gather_direct=64, grade=0.5,
                                   refine_depth=3, refine_tol=0.02)
    base = pfile.counts["patches"] - sum(sol.stats["refine"]["added"])
    assert sum(sol.stats["refine"]["split"]) < 0.02 * base


def test_shards_refine_the_same_mesh_and_merge(sample_chain, tmp_path):
    """The test uses every circuit's emitters: shards of different circuits refine alike."""
    s = sample_chain("threeroom", "circuit")
    common = ["-q", "--accuracy", "draft", "--estimate", "off", s + ".poly", s + ".sc",
              s + ".circuit"]
    files = []
    for name in ("C01", "C02"):
        out = str(tmp_path / f"{name}.1.patch")
        assert radiosity.main([*common, "--circuits", name, "-o", out]) == 0
        files.append(out)
    a, b = (patch.read(f) for f in files)
    assert a.solver["refine"] == 2
    assert [r.patches for r in a.polygons] == [r.patches for r in b.polygons]
    assert all(np.array_equal(x.vertices, y.vertices) for x, y in zip(a.polygons, b.polygons))
    assert radiosity.main(["-q", "--merge", *files, "-o", str(tmp_path / "m.1.patch")]) == 0


def test_a_point_in_a_penumbra_is_sampled_again(tmp_path):
    """Its visibility is all the noise there is: the second look with PENUMBRA times the
    shadow rays cuts the spread over seeds (door scene, the far edge of the light
    through the doorway)."""
    stem = _scene(tmp_path, "ward-door")
    pf, scf, cf = _model(stem)
    diced = patches.dice_model(pf, 0.5)
    pt, owner = patches.build_patches(pf, scf, diced)
    emission, _ = patches.emission_of(pf, cf, list(cf.circuits), pt, owner, 0,
                                      cli.Messages("test", quiet=True), area_only=True)
    em = gather._emitters(pt, emission)
    caster = gather.shoot.Caster(pt)
    eps = gather.shoot.OFFSET * caster.size
    x = np.array([[8.85, 3.0, eps]])
    n = np.array([[0.0, 0.0, 1.0]])
    truth = gather._direct(caster, em, x, n, 1 << 16, np.random.default_rng(0), eps,
                           penumbra=1)[0, 0, 0]
    spread = {}
    for factor in (1, gather.PENUMBRA):
        got = [gather._direct(caster, em, x, n, 64, np.random.default_rng(seed), eps,
                              penumbra=factor)[0, 0, 0] for seed in range(8)]
        spread[factor] = float(np.sqrt(np.mean((np.array(got) - truth) ** 2))) / truth
    # a penumbra indeed: some of a point's shadow rays blocked, some not
    assert 0 < truth and gather._direct_once(caster, em, x, n, 64, np.random.default_rng(0),
                                             eps)[1][0]
    assert spread[gather.PENUMBRA] < 0.3 * spread[1]
