"""The viewer: a display file walked along a viewer path, frame by frame.

`render_walk` is the paper's viewer loop (Section 5): for each frame the
pose, circuit levels and refinement step from the path, the cell holding
the eye, its display list less what lies outside the view frustum,
vertex colours as the circuit levels' linear combination, and the
z-buffer rasteriser (raster), with adaptive refinement at a stop
(refine: the patches blended in, better diagonals, subdivision,
anti-aliasing). A `Viewer` keeps what frames share, so that a frame that
would draw the same image draws nothing; `darkness` says why a display
would draw only black frames. `map_view` is the plan from
above (the paper's Plate 3); `to_srgb8` is the tone mapping of the PNG
frames, and `AutoExposure` the camera-like meter that sets their
exposure from the scene; `check_memory` is the guard against a --size
that the machine cannot hold. Images are linear RGB, (h, w, 3) float32,
lm/m^2.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from formats import display as display_format
from formats import path as path_format
from walklib import cli
from walklib.display import camera, raster, refine
from walklib.display.outside import Outside, view_directions
from walklib.lighting.emitters import LUMINANCE_RGB


@dataclass
class Settings:
    """How frames are drawn: size, culling, the PVS, and the refinement's thresholds."""

    width: int = 640
    height: int = 480
    cull_back: bool = True
    use_pvs: bool = True
    blend_frames: int = refine.BLEND_FRAMES
    subdivide: float = 0.02
    aa_tolerance: float = 0.004
    aa_max: int = 64
    exposure: float | None = None      # stops over the white level; None: metered (auto)


@dataclass
class Frame:
    """One drawn frame: its state, cell, camera, linear image (h, w, 3) float32, log
    record and exposure (stops over the white level, as to_srgb8 takes it)."""

    state: refine.FrameState
    cell: int | None
    camera: camera.Camera
    image: np.ndarray
    log: dict
    exposure: float = 0.0


def white_level(df: display_format.DisplayFile) -> float:
    """W: the 99th percentile of the vertices' brightest channel at the default levels."""
    levels = np.array([c["level"] for c in df.circuits], np.float32)
    colours = np.einsum("vkc,k->vc", df.vertex_colors(), levels)
    peak = colours.max(axis=1) if colours.size else np.zeros(0)
    peak = peak[peak > 0]
    return float(np.percentile(peak, 99)) if len(peak) else 1.0


def darkness(df: display_format.DisplayFile, source: str) -> list[str]:
    """Warnings for a display whose frames would be black, naming the cause.

    source : the display file's name. One warning when no circuit lights
    anything (no circuits, or every vertex black in every circuit), else
    one per circuit that lights nothing; none for a lit display.
    """
    if not df.circuits:
        return [f"no circuit lights anything: {source} has no circuits, so every frame is "
                "black (the drawing marks no fixtures and dxf2circuit laid no luminaires: "
                "see its --generate)"]
    colours = df.vertex_colors()
    lit = colours.max(axis=(0, 2)) > 0 if len(colours) else np.zeros(len(df.circuits), bool)
    if not lit.any():
        return [f"no circuit lights anything: every vertex of {source} is black in all "
                f"{len(df.circuits)} circuits, so every frame is black (radiosity's warnings "
                "say why)"]
    return [f"circuit {c['name']} lights nothing in {source}"
            for c, on in zip(df.circuits, lit) if not on]


class Viewer:
    """The display file made ready to draw, with what it keeps between frames."""

    def __init__(self, df: display_format.DisplayFile, settings: Settings,
                 outside: Outside | None = None):
        self.df, self.settings, self.outside = df, settings, outside
        self.hierarchy = refine.Hierarchy.of(df)
        self.quads = refine.quads_of(df, self.hierarchy)
        self.white = white_level(df)
        self.all_polygons = np.arange(len(df.polygons), dtype=np.int64)
        self._levels = None
        self._colours: dict[str, np.ndarray] = {}
        self._secondary_key = None
        self._secondary: refine.Mesh | None = None
        self._images_key = None
        self._images: dict[str, np.ndarray] = {}
        self._accumulator: tuple | None = None
        self._secondary_flags = (False, False)

    # Circuit levels: the per-vertex dot product, only when the levels change
    def colours(self, kind: str, levels: tuple) -> np.ndarray:
        if levels != self._levels:
            self._levels, self._colours = levels, {}
        if kind not in self._colours:
            self._colours[kind] = self.mesh(kind, levels).colours(levels)
        return self._colours[kind]

    def mesh(self, kind: str, levels: tuple) -> refine.Mesh:
        if kind == "coarse":
            return self.hierarchy.coarse
        if kind == "patches":
            return self.hierarchy.patches
        key = (levels, self._secondary_flags)
        if key != self._secondary_key:
            diagonals, subdivide = self._secondary_flags
            self._secondary = refine.secondary(
                self.hierarchy.patches, *self.quads, self.colours("patches", levels),
                diagonals, subdivide, self.settings.subdivide * self.white)
            self._secondary_key = key
            self._colours.pop("secondary", None)
        return self._secondary

    def visible(self, cam: camera.Camera, cell: int | None) -> np.ndarray:
        """(n,) int64 coarse polygons to draw: the cell's PVS within the view frustum."""
        if cell is None or not self.settings.use_pvs:
            polygons = self.all_polygons
        else:
            polygons = np.sort(self.df.cell_list(cell).astype(np.int64))
        planes = camera.frustum_planes(cam.clip_from_world)
        box = self.hierarchy.bounds[polygons]
        return polygons[camera.boxes_in_frustum(planes, box[:, 0], box[:, 1])]

    def rasterise(self, kind: str, levels: tuple, cam: camera.Camera, polygons: np.ndarray,
                  jitter=(0.0, 0.0)) -> tuple[raster.Buffers, int, int]:
        """(the rasteriser's buffers, faces submitted, triangles submitted) of one level."""
        mesh = self.mesh(kind, levels)
        tris = mesh.draw_list(polygons)
        buffers = raster.draw(cam.clip_from_world, mesh.vertices, self.colours(kind, levels),
                              mesh.triangles, tris, cam.width, cam.height,
                              self.settings.cull_back, jitter)
        return buffers, mesh.face_count(polygons), len(tris)

    def draw(self, kind: str, levels: tuple, cam: camera.Camera, polygons: np.ndarray,
             jitter=(0.0, 0.0)) -> tuple[np.ndarray, int, int]:
        """(image, faces submitted, triangles submitted) of one level; where no
        polygon is met, what lies outside (`outside.Outside`, else black)."""
        buffers, faces, tris = self.rasterise(kind, levels, cam, polygons, jitter)
        return self.with_outside(buffers, cam, levels, jitter), faces, tris

    def with_outside(self, buffers: raster.Buffers, cam: camera.Camera, levels: tuple,
                     jitter=(0.0, 0.0)) -> np.ndarray:
        """The buffers' colour image with what lies outside drawn where no polygon is."""
        image = buffers.colour
        if self.outside is not None:
            miss = np.argwhere(buffers.ids < 0)
            if len(miss):
                image[miss[:, 0], miss[:, 1]] = self.outside.colours(
                    view_directions(cam, miss, jitter), levels)
        return image

    def frame(self, state: refine.FrameState, cam: camera.Camera, cell: int | None) -> tuple:
        """(image (h, w, 3) float32, polygons, triangles, samples) for one frame state."""
        polygons = self.visible(cam, cell)
        self._secondary_flags = (state.diagonals, state.subdivide)
        key = (tuple(cam.camera_from_world.ravel()), state.levels, cell, self._secondary_flags)
        if key != self._images_key:
            self._images_key, self._images = key, {}
        counts = [0, 0]

        def image_of(kind: str) -> np.ndarray:
            # Standing still, each level is drawn once and kept
            if kind not in self._images:
                img, faces, tris = self.draw(kind, state.levels, cam, polygons)
                self._images[kind] = img
                counts[0] += faces
                counts[1] += tris
            return self._images[kind]

        kind = "secondary" if state.secondary else ("patches" if state.level else "coarse")
        if state.level and state.blend == 0.0:
            return image_of("coarse"), counts[0], counts[1], 1
        if state.level and state.blend < 1.0:
            image = ((1.0 - state.blend) * image_of("coarse") +
                     state.blend * image_of("patches")).astype(np.float32)
            return image, counts[0], counts[1], 1
        if state.samples == 1:
            return image_of(kind), counts[0], counts[1], 1
        # Anti-aliasing: one accumulator per refinement run
        acc_key = (state.run, kind, key)
        if self._accumulator is None or self._accumulator[0] != acc_key:
            acc = refine.Accumulator(self.settings.aa_tolerance, self.white,
                                     max_samples=self.settings.aa_max)
            acc.add(image_of(kind), refine.filter_weight((0.0, 0.0)))
            self._accumulator = (acc_key, acc)
        acc = self._accumulator[1]
        while acc.samples < state.samples and not acc.converged:
            offset = refine.jitter(acc.samples)
            img, faces, tris = self.draw(kind, state.levels, cam, polygons, offset)
            acc.add(img, refine.filter_weight(offset))
            counts[0] += faces
            counts[1] += tris
        return acc.image(), counts[0], counts[1], acc.samples


def camera_at(df: display_format.DisplayFile, walk: path_format.Path, t: float,
              width: int, height: int) -> camera.Camera:
    """The camera of the path's pose at time t, its near plane clear of the eye's cell walls."""
    eye, target, up, fov = walk.pose_at(t)
    near, far = camera.depth_range(eye, df.bounds)
    cell = df.locate(eye)
    if cell is not None and cell >= 0:
        # Near a wall, the near plane must not cut through it
        near = camera.near_within(near, df.to_local(eye), df.cell_boxes[cell], fov, width,
                                  height)
    return camera.Camera.from_pose(eye, target, up, fov, width, height, near, far)


def frame_range(count: int, wanted: tuple | None) -> range:
    """Frames A to B-1 of count (wanted = (A, B), either side None for open)."""
    start, stop = wanted or (None, None)
    return range(start or 0, min(count, stop) if stop is not None else count)


def render_walk(df: display_format.DisplayFile, walk: path_format.Path, settings: Settings,
                fps: float | None = None, frames: tuple | None = None,
                msgs: cli.Messages | None = None, viewer: Viewer | None = None,
                outside: Outside | None = None):
    """Yield a Frame for each frame of the range, in order.

    Each frame's exposure is settings.exposure, or where that is None the
    AutoExposure of the path at that frame. outside: what views that meet
    no polygon see (a new viewer's; None: black).
    """
    viewer = viewer or Viewer(df, settings, outside)
    times = walk.frames(fps)
    states = refine.schedule(walk, times, df.circuits, settings.blend_frames)
    chosen = frame_range(len(times), frames)
    meter = AutoExposure(viewer, walk, states) if settings.exposure is None else None
    items = msgs.progress(chosen, len(chosen), "frames") if msgs else chosen
    for f in items:
        state = states[f]
        exposure = settings.exposure if meter is None else meter.at(f)
        t0 = time.perf_counter()
        cam = camera_at(df, walk, state.t, settings.width, settings.height)
        cell = df.locate(cam.eye)
        if cell is None and msgs:
            msgs.count("frames with the eye outside every cell (whole model drawn)")
        image, polygons, triangles, samples = viewer.frame(state, cam, cell)
        ms = 1000.0 * (time.perf_counter() - t0)
        log = {"frame": f, "t": state.t, "cell": cell, "polygons": polygons,
               "triangles": triangles, "level": state.level, "blend": state.blend,
               "samples": samples, "exposure": exposure, "ms": round(ms, 3)}
        yield Frame(state, cell, cam, image, log, exposure)


# ---------------------------------------------------------------- memory

# Peak memory of drawing a walk (bytes): a fixed part (the interpreter, numba),
# the display file as arrays and its refinement hierarchy per byte of the
# file, and per pixel the images a frame keeps (coarse, patches, refined),
# the anti-aliasing accumulator, the rasteriser's buffers and the PNG
# conversion. Fitted to the peak resident size (/usr/bin/time) of render
# drawing one anti-aliased frame of the three-room sample at 320x240 to
# 4000x3000 and of the office at 320x240 and 1280x960: within 25% of each,
# never under.
MEMORY_FIXED = 210e6
MEMORY_PER_DISPLAY_BYTE = 6.5
MEMORY_PER_PIXEL = 150.0


def memory_estimate(display_bytes: int, width: int, height: int) -> float:
    """The peak bytes of drawing frames of width x height from a display file of that size."""
    return (MEMORY_FIXED + MEMORY_PER_DISPLAY_BYTE * display_bytes
            + MEMORY_PER_PIXEL * width * height)


def check_memory(display_bytes: int, width: int, height: int, budget: int) -> float:
    """The bytes drawing would need; over `budget`, a StageError in one line that
    names the estimate and the largest --size of the same shape that fits."""
    need = memory_estimate(display_bytes, width, height)
    if need <= budget:
        return need
    pixels = (budget - memory_estimate(display_bytes, 0, 0)) / MEMORY_PER_PIXEL
    scale = np.sqrt(max(pixels, 0.0) / (width * height))
    fits = (int(width * scale), int(height * scale))
    fix = (f"--size {fits[0]}x{fits[1]} or smaller would fit" if min(fits) >= 1 else
           f"no --size fits beside the display file ({display_bytes / 2 ** 20:.4g} MiB)")
    raise cli.StageError(
        f"--size {width}x{height} ({width * height:.3g} pixels) would need about "
        f"{need / 2 ** 30:.3g} GiB, over the budget of {budget / 2 ** 30:.3g} GiB: {fix}, "
        "or raise --max-memory")


# ---------------------------------------------------------------- exposure

KEY = 0.18              # the grey the log-average luminance is shown at (Reinhard et al. 2002)
FLOOR = 1e-4            # the meter's epsilon, as a fraction of the white level
EV_RANGE = (-4.0, 10.0)  # the stops over the white level a metered exposure keeps within
ADAPT_S = 1.0           # the smoothing's time constant, seconds of the path
METER_WIDTH = 64        # pixels across the meter's image (its height keeps the aspect)
HIGHLIGHTS = 0.02       # at most this share of the covered pixels clips in any channel


def metered_exposure(image: np.ndarray, covered: np.ndarray, white: float) -> float | None:
    """The exposure (stops over W) that shows an image's log-average luminance at KEY.

    The log-average is exp(mean log(Y + FLOOR W)) of the luminance Y of the
    pixels `covered` ((h, w) bool) by a surface: what lies beyond the model
    (nothing drawn) is no part of the scene. The epsilon is a fixed
    fraction of the white level W, so that a scene made k times brighter
    (W with it) meters k times brighter, to the same picture. Within
    EV_RANGE, so that a black view (no light in it) is not brightened
    without bound; None where no pixel is covered.

    Highlights are protected as a camera's highlight-weighted meter does:
    the exposure is lowered, where needed, until at most HIGHLIGHTS of the
    covered pixels would clip in their brightest channel, so that a view
    of strongly coloured surfaces (an export whose layer colours are pure
    primaries), whose luminance is low for their brightest channel, is not
    drawn as flat clipped colour. Scale-free like the rest: a k times
    brighter scene meters the same picture.
    """
    pixels = image[covered].astype(np.float64)
    y = pixels @ LUMINANCE_RGB
    if not y.size:
        return None
    ev = np.log2(KEY / np.exp(np.mean(np.log(y / white + FLOOR))))
    top = float(np.quantile(pixels.max(axis=1), 1.0 - HIGHLIGHTS, method="higher"))
    if top > 0.0:
        ev = min(ev, float(np.log2(white / top)))
    return float(np.clip(ev, *EV_RANGE))


class AutoExposure:
    """A camera-like exposure along a path: metered on each frame, smoothed in time.

    The meter reads a small coarse-level image of each frame (METER_WIDTH
    pixels across, the frame's pose, cell and circuit levels; the model's
    surfaces only, not the sky beyond them, which is exposed as an interior
    photograph exposes a window):
    `metered_exposure` turns it into a reading m_f, stops over the white
    level. An exponential moving average over the path's frames in order,
    time constant ADAPT_S, smooths it, so that the exposure adapts in
    about a second and does not flicker: e_f = e_(f-1) + a (m_f - e_(f-1)),
    a = 1 - exp(-(t_f - t_(f-1)) / ADAPT_S), e_0 = m_0. A frame without a
    reading (no surface in view) keeps e_(f-1) (e_0 = 0, the white level's,
    where frame 0 has none). Readings lie in EV_RANGE, so consecutive
    frames differ by at most a times its width. `at(f)` meters every frame
    up to f that it has not yet, so that a frame's exposure is the same
    whatever range of frames is drawn. It is rounded to 1e-4 stop: the
    number the frame log records, with which render --exposure draws the
    same image.
    """

    def __init__(self, viewer: Viewer, walk: path_format.Path, states: list[refine.FrameState]):
        self.viewer, self.walk, self.states = viewer, walk, states
        width, height = viewer.settings.width, viewer.settings.height
        self.size = (METER_WIDTH, max(1, round(METER_WIDTH * height / width)))
        self.done = -1
        self.smoothed = 0.0

    def reading(self, f: int) -> float | None:
        """The meter's exposure of frame f alone (None: no surface in view)."""
        state = self.states[f]
        cam = camera_at(self.viewer.df, self.walk, state.t, *self.size)
        polygons = self.viewer.visible(cam, self.viewer.df.locate(cam.eye))
        buffers = self.viewer.rasterise("coarse", state.levels, cam, polygons)[0]
        return metered_exposure(buffers.colour, buffers.ids >= 0, self.viewer.white)

    def at(self, f: int) -> float:
        """The smoothed exposure of frame f (a frame at or after the last asked for)."""
        if f < self.done:
            raise ValueError(f"frame {f}: the exposure is metered in order (at {self.done})")
        for g in range(self.done + 1, f + 1):
            reading = self.reading(g)
            if g == 0:
                self.smoothed = 0.0 if reading is None else reading
            elif reading is not None:
                dt = self.states[g].t - self.states[g - 1].t
                self.smoothed += (1.0 - np.exp(-dt / ADAPT_S)) * (reading - self.smoothed)
            self.done = g
        return round(self.smoothed, 4) + 0.0      # never -0.0


# ---------------------------------------------------------------- the map view

def map_camera(df: display_format.DisplayFile, eye_z: float, width: int, height: int
               ) -> camera.Camera:
    """A camera above the middle of the bounds, looking down, north up, seeing all of them."""
    lo, hi = df.bounds
    centre = 0.5 * (lo + hi)
    fov = 40.0
    half = max(0.5 * (hi[0] - lo[0]) * height / width, 0.5 * (hi[1] - lo[1]), 1e-9) * 1.05
    height_above = half / np.tan(np.radians(fov / 2.0))
    eye = np.array([centre[0], centre[1], eye_z + height_above])
    target = np.array([centre[0], centre[1], eye_z])
    near = 0.01 * height_above
    far = height_above + (eye_z - lo[2]) + np.linalg.norm(hi - lo)
    return camera.Camera.from_pose(eye, target, [0.0, 1.0, 0.0], fov, width, height, near, far)


def map_view(viewer: Viewer, frame: Frame, track: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) float32 linear: the plan from above at the frame's eye height."""
    df, state = viewer.df, frame.state
    eye = frame.camera.eye
    width, height = frame.camera.width, frame.camera.height
    cam = map_camera(df, eye[2], width, height)
    below = viewer.all_polygons[viewer.hierarchy.bounds[:, 0, 2] <= eye[2]]
    mesh = viewer.hierarchy.coarse
    image = raster.draw(cam.clip_from_world, mesh.vertices,
                        viewer.colours("coarse", state.levels), mesh.triangles,
                        mesh.draw_list(below), width, height, True).colour
    white = viewer.white
    # Cells at the eye's height, outlined where the cut plane meets them
    for c, box in enumerate(df.cell_boxes):
        if box[0, 2] <= eye[2] <= box[1, 2]:
            (x0, y0, _), (x1, y1, _) = box
            corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
            ring = df.to_world(np.c_[np.array(corners, float), np.full(5, eye[2])])
            rgb = (1.0, 1.0, 0.0) if c == frame.cell else (0.45, 0.45, 0.45)
            raster.draw_polyline(image, cam.project(ring)[:, :2], np.array(rgb) * white)
    if track is not None and len(track) > 1:
        raster.draw_polyline(image, cam.project(track)[:, :2], np.array([0.0, 1.0, 1.0]) * white)
    # The viewer: a dot at the eye, a line along the gaze
    gaze = frame.camera.camera_from_world[2, :3] * -1.0
    reach = 0.05 * float(np.linalg.norm(df.bounds[1] - df.bounds[0]))
    ends = cam.project(np.array([eye, eye + reach * gaze]))[:, :2]
    raster.draw_polyline(image, ends, np.array([1.0, 1.0, 1.0]) * white)
    raster.draw_dot(image, ends[0], 3, np.array([1.0, 0.0, 0.0]) * white)
    return image


# ---------------------------------------------------------------- images

def to_srgb8(image: np.ndarray, exposure: float, white: float) -> np.ndarray:
    """(h, w, 3) uint8: min(c 2^EV / W, 1) through the sRGB curve."""
    x = np.clip(image.astype(np.float64) * (2.0 ** exposure) / white, 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.rint(255.0 * srgb).astype(np.uint8)
