"""The ray engine against its plain numpy reference, and far from the origin."""
import numpy as np
import pytest

from walklib.geom.rays import RayScene, intersect_reference, triangles_of
from walklib.geom.triangulate import triangulate
from walklib.geom.polygon import polygon_area


def _box_room(offset=np.zeros(3)):
    """The six inward faces of a unit cube, ids 0..5, plus a concave L panel (id 6)."""
    c = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    faces = [[0, 1, 2, 3], [4, 7, 6, 5], [0, 4, 5, 1], [2, 6, 7, 3], [1, 5, 6, 2], [0, 3, 7, 4]]
    polys = [(i, c[f] + offset) for i, f in enumerate(faces)]
    L = np.array([[.2, .2, .5], [.6, .2, .5], [.6, .4, .5], [.4, .4, .5], [.4, .6, .5], [.2, .6, .5]])
    polys.append((6, L + offset))
    return polys


def test_triangulate_concave_keeps_area_and_orientation():
    L = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    tris = triangulate(L)
    assert len(tris) == 4
    area = sum(polygon_area(L[t]) for t in tris)
    assert area == pytest.approx(3.0)
    for t in tris:
        n = np.cross(L[t[1]] - L[t[0]], L[t[2]] - L[t[0]])
        assert n[2] > 0


@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_embree_agrees_with_reference(offset):
    rng = np.random.default_rng(7)
    polys = _box_room(np.full(3, offset))
    scene = RayScene.from_polygons(polys)
    tris, owner = triangles_of(polys)
    o = offset + 0.05 + 0.9 * rng.random((500, 3))
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hits = scene.intersect(o, d)
    ref_poly, ref_t = intersect_reference(tris - offset, owner, o - offset, d)
    # Every ray from inside a closed box hits something
    assert np.all(hits.polygon >= 0)
    agree = hits.polygon == ref_poly
    # Single precision may split ties at shared edges; nothing else may differ
    assert agree.mean() > 0.99
    assert np.allclose(hits.t[agree], ref_t[agree], rtol=1e-5, atol=1e-5)


def test_occluded_and_front_side():
    polys = _box_room()
    scene = RayScene.from_polygons(polys)
    o = np.array([[0.5, 0.5, 0.9], [0.3, 0.3, 0.9]])
    d = np.array([[0, 0, -1.0], [0, 0, -1.0]])
    hits = scene.intersect(o, d)
    assert hits.polygon.tolist() == [0, 6]   # the floor, then the L panel
    assert np.allclose(hits.t, [0.9, 0.4])
    occ = scene.occluded(o, d, t_max=np.array([0.3, 0.45]))
    assert occ.tolist() == [False, True]
    # The floor runs counter-clockwise seen from +z: a ray going down meets its front
    assert hits.front.tolist() == [True, True]
    up = scene.intersect(np.array([[0.3, 0.3, 0.1]]), np.array([[0, 0, 1.0]]))
    assert up.polygon.tolist() == [6] and up.front.tolist() == [False]


def test_empty_scene():
    scene = RayScene.from_polygons([])
    hits = scene.intersect(np.zeros((3, 3)), np.ones((3, 3)))
    assert hits.polygon.tolist() == [-1, -1, -1]


def test_closest_agrees_with_intersect():
    rng = np.random.default_rng(3)
    scene = RayScene.from_polygons(_box_room())
    o = 0.05 + 0.9 * rng.random((300, 3))
    d = rng.normal(size=(300, 3))
    d[:10] = [0, 0, 0]   # degenerate directions miss
    hits = scene.intersect(o, d)
    poly, t = scene.closest(o, d)
    assert np.array_equal(poly, hits.polygon)
    assert np.array_equal(t, hits.t)


def test_triangles_of_many_polygons_are_each_polygons_own_triangulation():
    """The batched convexity test fans only what triangulate itself would fan:
    seeded convex, concave, nearly straight-cornered, collinear-cornered and
    degenerate polygons give exactly the triangles triangulate gives, in order."""
    rng = np.random.default_rng(11)
    polygons = []
    for k in range(400):
        n = int(rng.integers(3, 9))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radius = rng.uniform(0.5, 1.5, n) if k % 3 else np.ones(n)      # every third convex
        ring = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(n)], axis=1)
        if k % 7 == 0:                                                    # a straight corner
            ring = np.insert(ring, 1, 0.5 * (ring[0] + ring[1]), axis=0)
        if k % 11 == 0:                                                   # nearly straight
            ring = np.insert(ring, 1, 0.5 * (ring[0] + ring[1]) + [1e-9, 1e-9, 0], axis=0)
        if k % 13 == 0:
            ring[:] = ring[0]                                             # degenerate
        turn = rng.normal(size=3)
        q, _ = np.linalg.qr(np.column_stack([turn, rng.normal(size=3), rng.normal(size=3)]))
        polygons.append((k, ring @ q.T * 1e3 + rng.normal(size=3) * 1e6))
    tris, owner = triangles_of(polygons)
    want, want_owner = [], []
    for pid, v in polygons:
        idx = triangulate(v)
        want.extend(v[idx])
        want_owner.extend([pid] * len(idx))
    np.testing.assert_array_equal(tris, np.array(want).reshape(-1, 3, 3))
    np.testing.assert_array_equal(owner, want_owner)


def test_many_rays_cast_on_threads_give_the_same_answers():
    """A batch past one CHUNK is cast on several threads: the same bytes as on one."""
    from walklib.geom import rays
    rng = np.random.default_rng(4)
    tris = rng.random((300, 3, 3)) * 10.0
    scene = RayScene(tris, np.arange(300))
    n = 3 * rays.CHUNK + 17
    o = rng.random((n, 3)) * 10.0
    d = rng.normal(size=(n, 3))
    before = rays.threads()
    try:
        rays.set_threads(1)
        one = scene.closest(o, d), scene.occluded(o, d, 2.0)
        rays.set_threads(3)
        many = scene.closest(o, d), scene.occluded(o, d, 2.0)
    finally:
        rays.set_threads(before)
    assert (one[0][0] >= 0).any() and one[1].any() and not one[1].all()
    for a, b in ((one[0][0], many[0][0]), (one[0][1], many[0][1]), (one[1], many[1])):
        assert a.tobytes() == b.tobytes()
    with pytest.raises(ValueError):
        rays.set_threads(0)


def test_a_forked_child_casts_on_threads_of_its_own(tmp_path):
    """A process that has cast on threads and then forks (a stage's --jobs pool):
    the child casts on a pool of its own, not its parent's, whose threads it has not."""
    import os
    import subprocess
    import sys
    script = tmp_path / "fork.py"
    script.write_text(
        "import multiprocessing as mp\n"
        "import numpy as np\n"
        "from walklib.geom import rays\n"
        "rng = np.random.default_rng(0)\n"
        "scene = rays.RayScene(rng.random((200, 3, 3)), np.arange(200))\n"
        "o, d = rng.random((3 * rays.CHUNK, 3)), rng.normal(size=(3 * rays.CHUNK, 3))\n"
        "rays.set_threads(2)\n"
        "here = scene.closest(o, d)[0]\n"
        "def child(_):\n"
        "    return scene.closest(o, d)[0].tobytes() == here.tobytes()\n"
        "with mp.get_context('fork').Pool(2) as pool:\n"
        "    print(all(pool.map(child, [0, 1])))\n")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, cwd=root, env={**os.environ, "PYTHONPATH": root})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"
