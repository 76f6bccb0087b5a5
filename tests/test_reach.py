"""The direct light weighs only the emitters a point's cell can see (walklib/lighting/reach.py)."""
import os

import numpy as np
import pytest

from formats import cell, circuit, poly, sc
from stages import radiosity as radiosity_stage
from walklib.lighting import gather, patches, reach, shoot


def _read(stem):
    pf = poly.read(stem + ".poly")
    return pf, sc.read(stem + ".sc"), circuit.read(stem + ".circuit"), cell.read(stem + ".cell")


@pytest.fixture(scope="module")
def threeroom_lit(sample_chain):
    """The three-room sample diced, its emission, its gather points and its Reach."""
    sample_chain("threeroom", "circuit")
    stem = sample_chain("threeroom", "cell")
    pf, scf, cf, cells = _read(stem)
    diced = patches.dice_model(pf, 0.5, 1, None, 0.0)
    pt, owner = patches.build_patches(pf, scf, diced)
    emission, _ = patches.emission_of(pf, cf, list(cf.circuits), pt, owner, 0, None,
                                      area_only=True)
    lit = np.ones((2, len(pt)), bool)
    position, normal, *_ = gather.gather_points(diced, pt, lit)
    caster = shoot.Caster(pt)
    eps = shoot.OFFSET * caster.size
    return {"stem": stem, "pf": pf, "cells": cells, "patches": pt, "owner": owner,
            "emission": emission, "origin": position + eps * normal, "normal": normal,
            "caster": caster, "eps": eps, "reach": reach.Reach(cells, pf)}


def test_every_emitter_a_point_sees_is_among_its_candidates(threeroom_lit):
    """Conservative: wherever an unculled shadow ray reaches an emitter unblocked, that
    emitter is in the point's list (so culling can only drop terms that are zero)."""
    m = threeroom_lit
    em = gather._emitters(m["patches"], m["emission"])
    g = len(m["origin"])
    rng = np.random.default_rng(3)
    group, ptr, idx = reach.everything(g, len(em["patch"]))
    which, target, _ = gather._nee_kernel(m["origin"], m["normal"], em["corners"], em["split"],
                                          em["normal"], em["importance"],
                                          rng.random((g, 64, 3)), group, ptr, idx)
    d = target - m["origin"][:, None]
    dist = np.linalg.norm(d, axis=2)
    hit, t = m["caster"].cast(np.repeat(m["origin"], 64, axis=0),
                              (d / np.maximum(dist, 1e-300)[..., None]).reshape(-1, 3))
    own = em["patch"][np.maximum(which.ravel(), 0)]
    seen = ((which.ravel() >= 0) & ((hit == own) | (t >= dist.ravel() * (1 - 1e-6)
                                                    - 4 * m["eps"]))).reshape(g, 64)
    group, ptr, idx = m["reach"].emitters(m["owner"][em["patch"]]).candidates(m["origin"])
    allowed = [set(idx[ptr[q]:ptr[q + 1]].tolist()) for q in range(len(ptr) - 1)]
    missing = [(i, int(j)) for i, j in zip(*np.nonzero(seen))
               if int(which[i, j]) not in allowed[group[i]]]
    assert seen.sum() > 1000
    assert not missing
    # and the culling does cull: some point weighs fewer than every emitter
    assert min(ptr[q + 1] - ptr[q] for q in range(len(ptr) - 1)) < len(em["patch"])


def test_culled_direct_light_is_the_same_light(threeroom_lit):
    """Every point's direct light, with and without culling, agrees within the noise of
    the shadow rays (each circuit's total over the points to 1%)."""
    m = threeroom_lit
    out = []
    for r in (None, m["reach"]):
        em = gather._emitters(m["patches"], m["emission"], r, m["owner"])
        rng = np.random.default_rng(11)
        out.append(shoot.luminance(gather._direct(m["caster"], em, m["origin"], m["normal"],
                                                  64, rng, m["eps"])))
    full, culled = out
    assert full.sum() > 0
    np.testing.assert_allclose(culled.sum(axis=0), full.sum(axis=0), rtol=0.01)
    # point by point: where the full estimate is unshadowed-exact, so is the culled one
    assert np.abs(culled - full).sum() / full.sum() < 0.05


def test_locate_places_points_in_their_boxes_and_none_outside(threeroom_lit):
    m = threeroom_lit
    boxes = m["reach"].boxes
    rng = np.random.default_rng(5)
    k = rng.integers(0, len(boxes), 500)
    u = rng.uniform(0.01, 0.99, (500, 3))
    p = boxes[k, 0] + u * (boxes[k, 1] - boxes[k, 0])
    assert (m["reach"].locate(m["cells"].to_world(p)) == k).all()
    far = boxes[:, 1].max(axis=0) + 1.0
    assert (m["reach"].locate(np.array([far, -far])) == -1).all()


def test_locate_in_a_turned_partition():
    """Boxes in a partition's frame: a world point is turned into it first."""
    c = np.cos(0.3)
    s = np.sin(0.3)
    frame = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    boxes = np.array([[[0, 0, 0], [1, 1, 1]], [[1, 0, 0], [2, 1, 1]]], float)
    cells = [cell.Cell(i, b, [], [], []) for i, b in enumerate(boxes)]
    cf = cell.CellFile("m", "conservative", {}, 2, 0, cells, frame=frame)
    r = reach.Reach(cf, poly.PolyFile("m", []))
    local = np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [2.5, 0.5, 0.5]])
    assert r.locate(cf.to_world(local)).tolist() == [0, 1, -1]


def test_radiosity_warns_of_a_sampled_cell_file_and_refuses_a_foreign_one(threeroom_lit,
                                                                           tmp_path, capsys):
    m = threeroom_lit
    stem = m["stem"]
    sampled = m["cells"]
    sampled.method = "sampling"
    bad = tmp_path / "s.cell"
    bad.write_bytes(cell.dumps(sampled))
    sampled.method = "conservative"
    out = tmp_path / "x.1.patch"
    args = [stem + ".poly", stem + ".sc", stem + ".circuit", "--accuracy", "draft",
            "--refine", "0", "--estimate", "off", "--gather", "16", "-o", str(out)]
    # a sampled PVS may miss an emitter: said in one line, and nothing is culled
    assert radiosity_stage.main([*args, "--pvs", str(bad)]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "sampling" in ln]
    assert len(warned) == 1 and "conservative" in warned[0]
    out.unlink()
    # cells of another model: refused by the polygon count, and nothing written
    other = cell.CellFile("m", "conservative", {}, 1, len(m["pf"].polygons) + 1,
                          [cell.Cell(0, np.array([[0, 0, 0], [1, 1, 1]], float), [], [], [])])
    foreign = tmp_path / "o.cell"
    foreign.write_bytes(cell.dumps(other))
    assert radiosity_stage.main([*args, "--pvs", str(foreign)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "polygons" in err[0]
    assert not out.exists()


def test_radiosity_with_cells_matches_without_within_its_noise(threeroom_lit, tmp_path):
    """The whole solve, culled and not: the vertex colours agree within the noise the
    solver estimates of itself, and the file names the .cell it read."""
    from formats import patch
    stem = threeroom_lit["stem"]
    got = []
    for extra in ([], ["--pvs", stem + ".cell"]):
        out = tmp_path / f"r{len(extra)}.1.patch"
        assert radiosity_stage.main(["-q", stem + ".poly", stem + ".sc", stem + ".circuit",
                                     "--accuracy", "draft", "--refine", "0", *extra,
                                     "-o", str(out)]) == 0
        got.append(patch.read(str(out)))
    a, b = got
    va = np.concatenate([shoot.luminance(r.vertex_colors["front"]) for r in a.polygons])
    vb = np.concatenate([shoot.luminance(r.vertex_colors["front"]) for r in b.polygons])
    noise = max(a.solver["error"]["all_rms"], b.solver["error"]["all_rms"])
    np.testing.assert_allclose(vb.sum(axis=0), va.sum(axis=0), rtol=max(0.02, noise / 2))
    assert any(str(i.get("path", "")).endswith(".cell") for i in b.provenance[-1]["inputs"])


def test_radiosity_is_the_same_bytes_on_one_thread_and_on_two(threeroom_lit, tmp_path):
    """Ray casting on threads (WALK_THREADS) and numba's kernels (NUMBA_NUM_THREADS)
    change the time, not the file."""
    import subprocess
    import sys
    stem = threeroom_lit["stem"]
    files = []
    for n in ("1", "2"):
        out = tmp_path / f"t{n}.1.patch"
        env = dict(os.environ, WALK_THREADS=n, NUMBA_NUM_THREADS=n)
        subprocess.run([sys.executable, "-m", "stages.radiosity", "-q", stem + ".poly",
                        stem + ".sc", stem + ".circuit", "--pvs", stem + ".cell",
                        "--accuracy", "draft", "-o", str(out)], check=True, env=env,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        files.append(out.read_bytes())
    assert files[0] == files[1]
