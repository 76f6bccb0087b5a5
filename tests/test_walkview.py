"""walkview: the server, and the page in a real headless Chromium (Debian's package,
driven by Playwright at /usr/bin/chromium).

On the office sample the page must load without a console error, draw the
eye's cell's PVS and nothing else, match render's frame at a path
viewpoint, refine toward render's anti-aliased frame when standing still,
dim one circuit's room and no other, walk at eye height without passing
through a wall, and report its frame time over 300 frames with and without
PVS culling.

The image bound: at a path frame where the viewer moves (the coarse level),
the page's capture and render's PNG (same camera, same circuit levels,
exposure 0) differ by a mean of at most 0.002 and an RMS of at most 0.02
(OpenImageIO's compare, channels 0..1), and at most 0.2% of the pixels by
more than 0.1: the two rasterisers' edges and depth ties differ, their
shading does not. At a stop, once render anti-aliases, the page's refined
image keeps the same mean and RMS bounds and is closer to render's frame
than the coarse image it draws while moving (render's diagonal choice and
subdivision of the patches are the rest of the difference).
"""
from __future__ import annotations

import base64
import contextlib
import hashlib
import os
import signal
import subprocess
import threading
import urllib.error
import urllib.request
import warnings

import numpy as np
import OpenImageIO as oiio
import orjson
import pytest

from formats import display, jsonl, path
from stages import render
from walklib.display import gltf, raster, refine, walkview
from walklib.display.viewer import Settings, Viewer, camera_at

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
# Software WebGL (SwiftShader) in a headless browser without a GPU; the page composited in
# software (Skia), which costs a shown frame about 15 ms less of the GPU process's time
# than compositing through SwiftShader
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--disable-gpu-compositing"]
MEAN_BOUND, RMS_BOUND, FAIL_AT, FAIL_SHARE = 0.002, 0.02, 0.1, 0.002

# One browser for the module: its tests go to one test process (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("walkview")


def _site(stem: str) -> walkview.Site:
    df = display.read(stem + ".display")
    return walkview.Site(gltf.to_glb(df, df.provenance), df, path.read(stem + ".path"))


@contextlib.contextmanager
def serving(site: walkview.Site):
    server = walkview.make_server(site, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield walkview.url_of(server)
    finally:
        server.shutdown()
        server.server_close()


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=30) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


# ---------------------------------------------------------------- the server

def test_server_hands_out_the_page_three_the_model_and_the_path(threeroom):
    site = _site(threeroom)
    with serving(site) as url:
        assert url.startswith("http://127.0.0.1:")
        status, page = _get(url)
        assert status == 200 and b'src="walkview.js"' in page and b"importmap" in page
        assert _get(url + "walkview.js")[0] == 200
        assert _get(url + "three/build/three.module.js")[0] == 200
        assert _get(url + "three/examples/jsm/loaders/GLTFLoader.js")[0] == 200
        assert _get(url + "model.glb") == (200, site.glb)
        for bad in ("three/../package.json", "three/package.json", "three/%2e%2e/package.json",
                    "../walkview.py", "nothing"):
            assert _get(url + bad)[0] == 404, bad
        assert _get(url + "path.json?width=0&height=10")[0] == 400
        status, body = _get(url + "path.json?width=64&height=48")
    assert status == 200
    frames = orjson.loads(body)["frames"]
    walk, df = site.walk, site.df
    times = walk.frames()
    assert len(frames) == len(times)
    states = refine.schedule(walk, times, df.circuits)
    for f in (0, len(frames) // 2, len(frames) - 1):
        cam = camera_at(df, walk, times[f], 64, 48)
        assert np.array_equal(np.reshape(frames[f]["view"], (4, 4)).T, cam.camera_from_world)
        assert np.array_equal(np.reshape(frames[f]["projection"], (4, 4)).T, cam.clip_from_camera)
        assert frames[f]["levels"] == list(states[f].levels)
        assert (frames[f]["level"], frames[f]["blend"], frames[f]["samples"]) == \
            (states[f].level, states[f].blend, states[f].samples)
    assert max(f["samples"] for f in frames) > 1          # a stop is anti-aliased


def test_listens_on_the_loopback_only(threeroom):
    with pytest.raises(ValueError, match="loopback"):
        walkview.make_server(_site(threeroom), 0, "0.0.0.0")


def test_stage_prints_one_url_line_and_serves_a_fresh_glb_over_a_stale_one(threeroom, tmp_path):
    stem = str(tmp_path / "threeroom")
    for ext in (".display", ".path"):
        os.symlink(threeroom + ext, stem + ext)
    with open(stem + ".glb", "wb") as f:      # a .glb of another display file
        f.write(gltf.to_glb(display.read(threeroom + ".display"), []))
    exe = os.path.join(ROOT, ".venv", "bin", "walkview")
    proc = subprocess.Popen([exe, "--port", "0", stem], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:") and url.endswith("/")
        status, glb = _get(url + "model.glb")
        assert status == 200
        assert gltf.made_from(gltf.loads(glb)[0], _sha256(stem + ".display"))
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and out == ""
    assert "threeroom.glb was not made from" in err


def _sha256(name: str) -> str:
    with open(name, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


# ---------------------------------------------------------------- the page in Chromium

@pytest.fixture(scope="module")
def office(sample_chain):
    stem = sample_chain("office", "display")
    return stem, _site(stem)


@pytest.fixture(scope="module")
def page(office):
    """The office sample's page, loaded, frozen (the test draws its frames), 640x480."""
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} missing (make test installs Debian's chromium)")
    from playwright.sync_api import sync_playwright
    stem, site = office
    with serving(site) as url, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        tab = browser.new_page(viewport={"width": 1280, "height": 720})
        tab.problems = []
        tab.on("console", lambda m: m.type == "error" and tab.problems.append(m.text))
        tab.on("pageerror", lambda e: tab.problems.append(str(e)))
        tab.goto(url)
        tab.evaluate("() => window.walk.ready")
        tab.wait_for_timeout(500)             # a few frames of the page's own loop
        tab.evaluate("async () => { window.walk.freeze(); await window.walk.resize(640, 480); }")
        yield tab
        browser.close()


def _capture(page, folder) -> np.ndarray:
    """(h, w, 3) float in 0..1: the page's canvas, drawn again and read as a PNG."""
    url = page.evaluate("() => window.walk.capture()")
    name = os.path.join(folder, "capture.png")
    with open(name, "wb") as f:
        f.write(base64.b64decode(url.split(",", 1)[1]))
    return oiio.ImageBuf(name).get_pixels(oiio.FLOAT)[:, :, :3]


@pytest.fixture(scope="module")
def coarse(office):
    """The office's coarse triangles (render's mesh), for casting rays."""
    return refine.Hierarchy.of(office[1].df).coarse


def _moving_frames(site: walkview.Site) -> list[int]:
    states = refine.schedule(site.walk, site.walk.frames(), site.df.circuits)
    return [s.frame for s in states if s.level == 0]


@pytest.mark.slow
def test_page_loads_the_office_without_console_errors(page, office):
    assert page.problems == []
    info = page.evaluate("() => window.walk.info()")
    assert info["polygons"] > 0 and info["drawn"] > 0
    assert page.evaluate("() => window.walk.pathLength()") == len(office[1].walk.frames())
    assert page.evaluate("() => window.walk.circuits()") == [c["name"] for c in office[1].df.circuits]


@pytest.mark.slow
def test_triangles_drawn_are_the_eye_cells_pvs(page, office):
    _, site = office
    df = site.df
    hierarchy = refine.Hierarchy.of(df)
    frames = _moving_frames(site)
    for f in frames[::len(frames) // 6]:
        cam = camera_at(df, site.walk, site.walk.frames()[f], 640, 480)
        cell = df.locate(cam.eye)
        pvs = np.sort(df.cell_list(cell).astype(np.int64))
        coarse = page.evaluate(f"() => window.walk.showPathFrame({f}, 0)")
        fine = page.evaluate(f"() => window.walk.showPathFrame({f}, 1)")
        assert coarse["cell"] == cell and coarse["polygons"] == len(pvs)
        assert coarse["triangles"] == {"coarse": len(hierarchy.coarse.draw_list(pvs)), "fine": 0}
        assert fine["triangles"] == {"coarse": 0, "fine": len(hierarchy.patches.draw_list(pvs))}
    page.evaluate("() => { document.getElementById('pvs').click(); }")
    everything = page.evaluate(f"() => window.walk.showPathFrame({frames[0]}, 0)")
    page.evaluate("() => { document.getElementById('pvs').click(); }")
    assert everything["pvs"] is False and everything["polygons"] == len(df.polygons)
    assert everything["triangles"]["coarse"] == len(hierarchy.coarse.triangles)


@pytest.mark.slow
def test_screenshot_matches_renders_frame(page, office, tmp_path):
    stem, site = office
    frame = _moving_frames(site)[len(_moving_frames(site)) // 2]
    assert render.main(["-q", stem + ".display", stem + ".path", "--frames",
                        f"{frame}:{frame + 1}", "--size", "640x480", "--exposure", "0",
                        "-o", str(tmp_path / "render.%04d.png")]) == 0
    page.evaluate(f"() => window.walk.showPathFrame({frame})")
    ours = _capture(page, tmp_path)
    theirs = oiio.ImageBuf(str(tmp_path / f"render.{frame:04d}.png"))
    result = oiio.ImageBufAlgo.compare(oiio.ImageBuf(np.ascontiguousarray(ours)), theirs,
                                       FAIL_AT, FAIL_AT / 5)
    assert ours.mean() > 0.05                     # a lit view, not a black one
    assert result.meanerror <= MEAN_BOUND, result.meanerror
    assert result.rms_error <= RMS_BOUND, result.rms_error
    assert result.nfail <= FAIL_SHARE * ours.shape[0] * ours.shape[1], result.nfail


def _compare(ours: np.ndarray, theirs: str):
    return oiio.ImageBufAlgo.compare(oiio.ImageBuf(np.ascontiguousarray(ours)),
                                     oiio.ImageBuf(theirs), FAIL_AT, FAIL_AT / 5)


@pytest.mark.slow
def test_standing_still_refines_toward_renders_refined_frame(page, office, tmp_path):
    """At a stop, late enough for anti-aliasing, the page's refined image (the fine level,
    jittered samples accumulated as render's schedule asks) is closer to render's frame
    than the coarse image the page draws while moving, and within the moving bound."""
    stem, site = office
    states = refine.schedule(site.walk, site.walk.frames(), site.df.circuits)
    stop = [s for s in states if s.samples > 1]
    frame = next(s.frame for s, after in zip(stop, stop[1:] + [None])
                 if after is None or after.frame != s.frame + 1)   # the first stop's last frame
    assert render.main(["-q", stem + ".display", stem + ".path", "--frames",
                        f"{frame}:{frame + 1}", "--size", "640x480", "--exposure", "0",
                        "-o", str(tmp_path / "render.%04d.png")]) == 0
    theirs = str(tmp_path / f"render.{frame:04d}.png")
    page.evaluate(f"() => window.walk.showPathFrame({frame}, 0)")
    moving = _capture(page, tmp_path)
    info = page.evaluate(f"() => window.walk.showPathFrame({frame})")
    refined = _capture(page, tmp_path)
    assert (info["level"], info["blend"], info["samples"]) == ("fine", 1, states[frame].samples)
    far, near = _compare(moving, theirs), _compare(refined, theirs)
    assert near.rms_error < far.rms_error and near.meanerror < far.meanerror, (near, far)
    assert near.meanerror <= MEAN_BOUND and near.rms_error <= RMS_BOUND, near.rms_error
    # Anti-aliased: thin features that one sample per pixel breaks up are whole again,
    # so fewer pixels differ by more than FAIL_AT
    assert near.nfail < far.nfail, (near.nfail, far.nfail)
    warnings.warn(f"walkview against render at stop frame {frame} ({info['samples']} samples), "
                  f"640x480: refined mean {near.meanerror:.5f}, RMS {near.rms_error:.5f}, "
                  f"{near.nfail} pixels off by > {FAIL_AT}; moving (coarse) mean "
                  f"{far.meanerror:.5f}, RMS {far.rms_error:.5f}, {far.nfail} pixels",
                  stacklevel=1)


def _circuit_light(site: walkview.Site, frames: list[int]) -> np.ndarray:
    """(frames, circuits): each circuit's mean colour, at the path's levels, over the pixels
    of each frame's coarse view (from render's rasteriser's triangle ids)."""
    df, walk = site.df, site.walk
    states = refine.schedule(walk, walk.frames(), df.circuits)
    viewer = Viewer(df, Settings(96, 72))
    mesh = viewer.hierarchy.coarse
    light = np.zeros((len(frames), len(df.circuits)))
    for i, f in enumerate(frames):
        cam = camera_at(df, walk, walk.frames()[f], 96, 72)
        polygons = viewer.visible(cam, df.locate(cam.eye))
        ids = raster.draw(cam.clip_from_world, mesh.vertices, np.zeros((len(mesh.vertices), 3)),
                          mesh.triangles, mesh.draw_list(polygons), 96, 72).ids
        drawn = ids[ids >= 0]
        corners = mesh.circuit_colors[mesh.triangles[drawn]]       # (n, 3, k, 3)
        light[i] = corners.mean(axis=(1, 3)).sum(axis=0) / ids.size * states[f].levels
    return light


@pytest.mark.slow
def test_a_dimmer_darkens_its_circuits_room_and_no_other(page, office, tmp_path):
    _, site = office
    frames = _moving_frames(site)[::20]
    light = _circuit_light(site, frames)
    share = light / np.maximum(light.sum(axis=1, keepdims=True), 1e-30)
    # A circuit that lights most of one view and (next to) nothing of another lit view
    total = light.sum(axis=1)
    choices = [(share[a, c], c, a, b) for c in range(light.shape[1])
               for a in [int(np.argmax(share[:, c]))]
               for b in np.flatnonzero((light[:, c] <= 1e-4 * total) & (total > 0))[:1]]
    best, circuit, lit, dark = max(choices, default=(0.0, None, None, None))
    assert best > 0.5, "no circuit lights most of one view of the path and not another"
    name = site.df.circuits[circuit]["name"]
    slider = page.locator(f'#dimmers input[data-circuit="{name}"]')
    images = {}
    for which, f in (("lit", frames[lit]), ("other", frames[dark])):
        page.evaluate(f"() => window.walk.showPathFrame({f}, 0)")
        before = _capture(page, tmp_path)
        level = page.evaluate("() => window.walk.levels()")[circuit]
        slider.fill("0")
        after = _capture(page, tmp_path)
        slider.fill(str(level))
        images[which] = (before, after)
    linear = {k: [np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4).mean()
                  for v in pair] for k, pair in images.items()}
    assert linear["lit"][1] < 0.5 * linear["lit"][0], (name, linear)
    assert np.abs(images["other"][1] - images["other"][0]).max() <= 1.5 / 255, name


@pytest.mark.slow
def test_walks_at_eye_height_and_stops_at_a_wall(page, office, coarse):
    _, site = office
    df = site.df
    unit = 1.0 / jsonl.UNITS_M[df.units]
    # From a path pose's eye, toward the nearest wall at least a metre away
    eye = camera_at(df, site.walk, site.walk.frames()[_moving_frames(site)[0]], 640, 480).eye
    ahead = [np.array(d, float) for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))]
    wall, direction = min((d, tuple(a)) for a in ahead
                          for d in [_hits(coarse, eye, a).min()] if d > unit)
    target = (eye + np.array(direction)).tolist()
    page.evaluate(f"() => {{ document.activeElement.blur(); "
                  f"window.walk.setPose({eye.tolist()}, {target}); window.walk.freeze(false); }}")
    page.keyboard.down("Shift")
    page.keyboard.down("w")
    seconds = (wall + 1.5 * unit) / (3 * 1.4 * unit) + 0.5      # time enough to pass the wall
    page.wait_for_timeout(int(1000 * seconds))
    page.keyboard.up("w")
    page.keyboard.up("Shift")
    page.wait_for_timeout(300)
    info = page.evaluate("() => window.walk.info()")
    page.evaluate("() => window.walk.freeze()")
    walked = float((np.array(info["eye"]) - eye) @ np.array(direction))
    assert walked > 0.3 * unit, (walked, wall)                  # it moved
    assert walked <= wall - 0.2 * unit, (walked, wall)         # and stayed short of the wall
    floor = info["eye"][2] - _hits(coarse, np.array(info["eye"]), np.array([0.0, 0.0, -1.0])).min()
    assert abs(info["eye"][2] - floor - 1.6 * unit) < 0.01 * unit


@pytest.mark.slow
def test_plays_the_path_with_the_map_inset(page):
    page.evaluate("() => window.walk.freeze(false)")
    page.click("#play")
    page.wait_for_timeout(1500)
    hud = page.inner_text("#hud")
    colours = page.evaluate("""() => {
      const map = document.getElementById("map");
      const rgba = map.getContext("2d").getImageData(0, 0, map.width, map.height).data;
      let yellow = 0, red = 0;
      for (let i = 0; i < rgba.length; i += 4) {
        if (rgba[i] > 200 && rgba[i + 1] > 200 && rgba[i + 2] < 80) yellow++;
        if (rgba[i] > 200 && rgba[i + 1] < 80 && rgba[i + 2] < 80) red++;
      }
      return { yellow, red };
    }""")
    page.evaluate("() => window.walk.freeze()")
    assert "path frame" in hud and "triangles" in hud and " ms" in hud, hud
    assert colours["yellow"] > 0 and colours["red"] > 0, colours     # the eye's cell, the eye


def _hits(mesh: refine.Mesh, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Distances along a ray to the triangles of mesh it meets (Moller-Trumbore)."""
    a, b, c = (mesh.vertices[mesh.triangles[:, i]] for i in range(3))
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    return t[ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)]


def _gpu_seconds() -> float:
    """CPU time (user + system) so far of the GPU processes of the browsers this process
    started: where SwiftShader draws, so less sensitive than wall time to other load."""
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if b"--type=gpu-process" not in f.read():
                    continue
            ancestor = pid
            while ancestor not in ("0", "1", str(os.getpid())):
                with open(f"/proc/{ancestor}/stat") as f:
                    ancestor = f.read().rsplit(")", 1)[1].split()[1]
            if ancestor != str(os.getpid()):
                continue
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError):
            continue
    return total


def _timed(page, script: str) -> dict:
    """The page's figures for script, with the GPU process's CPU ms a frame added."""
    before = _gpu_seconds()
    result = page.evaluate(script)
    result["gpu_ms"] = 1000 * (_gpu_seconds() - before) / result["frames"]
    return result


@pytest.mark.slow
def test_frame_time_over_300_frames_with_and_without_pvs(page, office):
    """Reports (never asserts) the frame time at 1280x720: 300 moving path frames with and
    without PVS culling, and a stop's first frames as they refine (the fine level blended
    in, then anti-aliasing samples, one a frame)."""
    _, site = office
    start = _moving_frames(site)[0]
    states = refine.schedule(site.walk, site.walk.frames(), site.df.circuits)
    stop = next(s.frame for s in states if s.level)
    refining = next(s.frame for s in states[stop:] if not s.level) - stop
    page.evaluate("async () => { await window.walk.resize(1280, 720); }")
    load = os.getloadavg()[0]
    try:
        culled = _timed(page, f"() => window.walk.bench(300, {{pvs: true, from: {start}}})")
        whole = _timed(page, f"() => window.walk.bench(300, {{pvs: false, from: {start}}})")
        still = _timed(page, f"() => window.walk.bench({refining}, {{from: {stop}}})")
        shown = _timed(page, f"() => window.walk.shown(300, {{pvs: true, from: {start}}})")
    finally:
        page.evaluate("async () => { await window.walk.resize(640, 480); }")
    assert culled["triangles"] < whole["triangles"]
    assert shown["triangles"] == culled["triangles"]
    # one draw call a moving frame, the page's own work a small part of it
    assert culled["calls"] == whole["calls"] == 1
    assert culled["ms"] > 0 and whole["ms"] > 0 and still["ms"] > 0 and shown["ms"] > 0

    def figures(r):
        return f"{r['ms']:.1f} ms ({r['fps']:.1f} fps, {r['gpu_ms']:.1f} ms of the GPU process's CPU time)"

    warnings.warn(f"walkview frame time, office at 1280x720 over 300 path frames (software "
                  f"WebGL, load average {load:.1f}): {figures(culled)} with PVS culling, "
                  f"{culled['triangles']:.0f} triangles in {culled['calls']:.0f} draw call, "
                  f"{culled['issuedMs']:.1f} ms of it the page's; {figures(whole)} without, "
                  f"{whole['triangles']:.0f} triangles; shown in the page (composited), "
                  f"{figures(shown)} with PVS culling; standing still, {still['ms']:.1f} ms "
                  f"({still['fps']:.1f} fps) over the {refining} frames of a stop's blend and "
                  f"anti-aliasing", stacklevel=1)
