"""NAME
    render - draw the frames of a viewer path through a display file

SYNOPSIS
    render MODEL.display WALK.path [-o DIR|PATTERN] [--format png|exr]
           [--size WxH] [--fps N] [--frames A:B] [--exposure auto|EV]
           [--backfaces on|off] [--sky MODEL.circuit] [--map FILE] [--log FILE]
           [--no-pvs]

DESCRIPTION
    render plays WALK.path through MODEL.display, as the paper's viewer
    does (walklib/display/viewer.py), and writes one image per frame. For
    each frame:

    1. the pose, the circuit levels and the refinement step come from the
       path (its keys, stops, level changes and refine rules);
    2. the cell holding the eye is found by descending the partition tree,
       and only that cell's display list (its potentially visible set) is
       drawn, less the polygons whose boxes lie outside the view frustum;
       with the eye outside every cell, or with --no-pvs, the whole model is
       drawn (frames with the eye outside are counted in the summary);
    3. vertex colours are the dot product of the circuit levels with each
       vertex's per-circuit colours, recomputed only when the levels change;
    4. the triangles go through a z-buffer rasteriser with Gouraud-
       interpolated vertex colours (walklib/display/raster.py: near-plane clipping,
       the top-left fill rule, optional back-face culling);
    5. where a view meets no polygon it looks out of the model: with
       --sky MODEL.circuit (the .circuit the display was lit from) it sees
       the sky and the ground of the model's daylight circuits (SKY, SUN)
       at their levels, the sky's luminance L in each direction drawn as
       the exitance pi L (walklib/display/outside.py; the sun's disc is not
       drawn); otherwise, and for a model without daylight, black. The
       exposure meter reads the model's surfaces only, as an interior
       photograph is exposed: a sky brighter than the room is drawn white.

    Adaptive refinement (walklib/display/refine.py): while the viewer moves, the
    coarse polygons are drawn. When it stands still the radiosity patches
    are blended in over --blend-frames frames; then each quadrilateral patch
    is cut along the diagonal joining its two vertices closest in colour
    and patches whose bilinear centre differs from the triangulated one by
    more than --subdivide fraction of the white level are cut into four,
    recursively; then jittered images are accumulated with Gaussian filter
    weights, one sample more each frame, until no pixel changes by more
    than --aa-tolerance of the white level. Moving again drops straight back
    to the coarse level. Work done at a stop is kept: a frame that would
    draw the same image draws nothing.

    Images. PNG frames are sRGB, 8 bits: a linear colour c (lm/m^2) is shown
    as min(c * 2^EV / W, 1) through the sRGB curve, where W, the white
    level, is the 99th percentile of the brightest channel of the display's
    vertices at its default circuit levels and EV the exposure in stops.
    --exposure EV fixes it for every frame. By default (--exposure auto) it
    comes from the scene, as a camera's meter sets it: each frame is also
    drawn small (64 pixels across, coarse level, its own pose and circuit
    levels), and the log-average luminance of the pixels that show a
    surface, Lavg = W exp(mean log(Y / W + 0.0001)), is shown at the key
    value 0.18 (Reinhard et al. 2002): EV = log2(0.18 W / Lavg), lowered
    where needed so that at most 2% of those pixels clip in their brightest
    channel (highlights kept, as a camera's highlight-weighted meter keeps
    them: strongly coloured surfaces are not drawn as flat clipped colour),
    kept within -4 to 10. Along the path that reading is smoothed by an
    exponential moving average with a time constant of 1 s of path time,
    over the frames in order from the first, so that the exposure adapts
    in about a second as the eye goes from a dark room to a bright one or
    the lights change, and does not flicker: consecutive frames differ by
    at most 14 (1 - exp(-1 / (fps x 1 s))) stops, under half a stop at 30
    frames a second. A view with no surface in it keeps the exposure before it.
    A frame's exposure is the same whatever --frames range is drawn (the
    meter reads the frames before the range too); the frame log records
    it, rounded to 1e-4 stop, and --exposure with that number draws the
    same image. A flat preview (mkdisplay --flat) is exposed the same way.
    The map view takes its frame's exposure (a single map, the first
    frame's). EXR frames are linear 32-bit floats in lm/m^2, unexposed,
    with the metadata attributes frame, time, cell (-1 outside every cell),
    worldtocamera and worldtoscreen (4 x 4 matrices, row-vector convention
    as in OpenEXR: p' = p M), and a fixed DateTime, so that the same inputs
    give byte-identical frames.

    A frame range (--frames A:B draws frames A to B-1) gives the same images
    as the whole run would, so a cluster can split a path into ranges.

    Before drawing, render estimates its peak memory: about 210 MB + 6.5
    bytes per byte of the display file + 150 bytes per pixel of --size
    (fitted to the peak resident size of one anti-aliased frame of the
    samples, 320x240 to 4000x3000; within 25%, never under). Over
    --max-memory (by default half the memory available: the least of
    MemAvailable, the control group's limit and ulimit -v) it stops with
    status 1 and one line that names the estimate and the largest --size
    of the same shape that fits.

    A display that no light reaches is drawn all the same, black, with a
    warning that names the cause: no circuits (the drawing marks no
    fixtures), or every vertex black in every circuit; a circuit that
    lights nothing is warned of by name.

OPTIONS

FILES
    MODEL.display is a walkthrough.display (schemas/display.md); WALK.path
    a walkthrough.path (schemas/path.md). Frames are written to
    DIR/NAME.%04d.EXT (NAME the path's name) or to PATTERN, whose extension
    (.png or .exr) then sets the format; the frames (and the map views) are
    written into a hidden staging folder beside them and renamed into place
    only when the whole sequence is drawn, so an interrupted or failed run
    leaves no partial sequence that make could take for finished. The --log file is JSON Lines, one record per frame drawn: frame,
    t (s), cell (null outside every cell), polygons and triangles submitted,
    level (0 coarse, 1 patches), blend (weight of the patches), samples
    (anti-aliasing samples accumulated), exposure (the PNG exposure EV in
    stops over the white level: the fixed --exposure, or the metered one),
    ms (time to draw the frame; the one field that varies from run to
    run).
    The --map file (PNG or EXR; a pattern with % gives one map per frame)
    is the perspective plan view of the paper's Plate 3: the building from
    above, cut at the eye's height, back faces culled, cells at the eye's
    height outlined (the eye's cell in yellow), the eye in red, its gaze in
    white and, for a single map, the path's eye track in cyan.

EXAMPLES
    render office.display office.path -o frames/
    render office.display office.path --frames 0:300 --format exr -o frames/
    render office.display office.path -o 'frames/walk.%04d.png' --log walk.log
    render --map plan.png --frames 0:1 office.display office.path -o frames/

SEE ALSO
    mkdisplay(1), walkinfo(1), schemas/display.md, schemas/path.md
"""
from __future__ import annotations

import os
import re
import tempfile

import numpy as np
import OpenImageIO as oiio

from formats import circuit as circuit_format
from formats import display as display_format
from formats import jsonl
from formats import path as path_format
from walklib import cli
from walklib.display import refine
from walklib.display.outside import Outside
from walklib.display.viewer import (Frame, Settings, Viewer, check_memory, darkness,
                                    map_view, render_walk, to_srgb8)

PROG = "render"


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)x(\d+)", text)
    if not m or int(m[1]) < 1 or int(m[2]) < 1:
        raise ValueError(text)
    return int(m[1]), int(m[2])


def _range(text: str) -> tuple[int | None, int | None]:
    m = re.fullmatch(r"(\d*):(\d*)", text)
    if not m:
        raise ValueError(text)
    return (int(m[1]) if m[1] else None, int(m[2]) if m[2] else None)


def _exposure(text: str) -> float | None:
    """--exposure: 'auto' (None: metered from the scene) or a number of stops."""
    if text == "auto":
        return None
    value = float(text)
    if not np.isfinite(value):
        raise ValueError(text)
    return value


_size.__name__ = "size WxH"
_range.__name__ = "frame range A:B"
_exposure.__name__ = "exposure (auto or a number of stops)"

OPTIONS = [
    cli.Opt("display", metavar="MODEL.display", help="The display file, from mkdisplay."),
    cli.Opt("path", metavar="WALK.path", help="The viewer path."),
    cli.Opt("-o", "--output", default="frames", metavar="DIR|PATTERN",
            help="A directory for NAME.%04d.EXT, or a file pattern with %d or %04d."),
    cli.Opt("--format", default="png", choices=("png", "exr"),
            help="Image format when --output is a directory."),
    cli.Opt("--size", default="640x480", type=_size, metavar="WxH", help="Image size in pixels."),
    cli.Opt("--fps", type=float, metavar="N", help="Frames per second (default: the path's)."),
    cli.Opt("--frames", type=_range, metavar="A:B",
            help="Draw frames A to B-1 only (either side may be left out)."),
    cli.Opt("--exposure", type=_exposure, default="auto", metavar="auto|EV",
            help="PNG exposure in stops over the white level, or auto: metered from "
                 "the scene, frame by frame, and smoothed along the path."),
    cli.Opt("--backfaces", default="off", choices=("on", "off"), metavar="on|off",
            help="Draw back faces (on) or cull them (off)."),
    cli.Opt("--sky", metavar="MODEL.circuit",
            help="Draw the daylight circuits' sky and ground where a view meets no polygon "
                 "(the model's .circuit; without it, or without daylight, that is black)."),
    cli.Opt("--map", metavar="FILE", help="Write the map view (plan from above) to FILE."),
    cli.Opt("--log", metavar="FILE", help="Write the per-frame log (JSON Lines) to FILE."),
    cli.Opt("--no-pvs", action="store_true", dest="no_pvs",
            help="Draw the whole model in every frame (for comparison)."),
    cli.Opt("--blend-frames", type=int, default=refine.BLEND_FRAMES, metavar="N",
            help="Frames over which the patches are blended in at a stop."),
    cli.Opt("--subdivide", type=float, default=0.02, metavar="F",
            help="Subdivide patches whose bilinear and triangulated centres differ by "
                 "more than F times the white level."),
    cli.Opt("--aa-tolerance", type=float, default=0.004, metavar="F",
            help="Anti-aliasing stops when no pixel changes by more than F times the "
                 "white level."),
    cli.Opt("--aa-max", type=int, default=64, metavar="N",
            help="Most anti-aliasing samples per stop."),
    cli.Opt("--max-memory", default="auto", metavar="SIZE",
            help="Stop before drawing when the display and frames of this --size would "
                 "need more memory than this (512M, 4G, ...); auto: half the memory "
                 "available."),
]


def write_image(name: str, image: np.ndarray, exposure: float, white: float,
                metadata: dict | None = None) -> None:
    """Write a linear image as PNG (tone-mapped sRGB) or EXR (linear, with metadata), whole."""
    ext = os.path.splitext(name)[1].lower()
    height, width = image.shape[:2]
    if ext == ".png":
        pixels, spec = to_srgb8(image, exposure, white), oiio.ImageSpec(width, height, 3, "uint8")
        spec.attribute("oiio:ColorSpace", "sRGB")
    elif ext == ".exr":
        pixels, spec = np.ascontiguousarray(image, np.float32), oiio.ImageSpec(width, height, 3, "float")
        spec.attribute("compression", "zip")
        # A fixed date, or the writer stamps the clock and the bytes change run to run
        spec.attribute("DateTime", "2000:01:01 00:00:00")
        for key, value in (metadata or {}).items():
            if isinstance(value, np.ndarray):
                spec.attribute(key, oiio.TypeDesc("matrix"), tuple(float(v) for v in value.ravel()))
            elif isinstance(value, float):
                spec.attribute(key, oiio.TypeDesc("float"), value)
            else:
                spec.attribute(key, oiio.TypeDesc("int"), int(value))
    else:
        raise cli.StageError(f"{name}: unknown image type {ext!r} (use .png or .exr)", cli.EXIT_USAGE)
    directory = os.path.dirname(os.path.abspath(name))
    fd, tmp = tempfile.mkstemp(prefix=".", suffix=ext, dir=directory)
    os.close(fd)
    out = oiio.ImageOutput.create(tmp)
    if out is None or not out.open(tmp, spec) or not out.write_image(pixels) or not out.close():
        os.unlink(tmp)
        raise cli.StageError(f"{name}: cannot write: {oiio.geterror()}", cli.EXIT_IO)
    cli.publish(tmp, name)


def exr_metadata(frame: Frame) -> dict:
    cam = frame.camera
    return {"frame": frame.state.frame, "time": frame.state.t,
            "cell": -1 if frame.cell is None else frame.cell,
            "worldtocamera": cam.camera_from_world.T, "worldtoscreen": cam.clip_from_world.T}


def output_pattern(output: str, name: str, fmt: str) -> str:
    """The printf pattern of the frame files (its directory made if missing)."""
    pattern = output if "%" in output else os.path.join(output, f"{name}.%04d.{fmt}")
    try:
        pattern % 0
    except (TypeError, ValueError):
        raise cli.StageError(f"{output}: not a frame pattern (use one %d or %04d)",
                             cli.EXIT_USAGE) from None
    os.makedirs(os.path.dirname(os.path.abspath(pattern)), exist_ok=True)
    return pattern


def _work(args, msgs: cli.Messages) -> None:
    source = cli.read_input(args.display)
    width, height = args.size
    check_memory(len(source.data), width, height, cli.memory_budget(args.max_memory))
    df = cli.read_format(display_format, source)
    walk = cli.read_format(path_format, cli.read_input(args.path))
    if walk.units != df.units:
        raise cli.StageError(f"{args.path}: units {walk.units!r} differ from the display's "
                             f"{df.units!r} ({args.display})")
    if args.fps is not None and args.fps <= 0 or args.blend_frames < 0 or args.aa_max < 1:
        raise cli.StageError("--fps, --blend-frames and --aa-max must be positive", cli.EXIT_USAGE)
    settings = Settings(width, height, args.backfaces == "off", not args.no_pvs,
                        args.blend_frames, args.subdivide, args.aa_tolerance, args.aa_max,
                        args.exposure)
    pattern = output_pattern(args.output, walk.name, args.format)
    for warning in darkness(df, args.display):
        msgs.warn(warning)
    outside = None
    if args.sky:
        cf = cli.read_format(circuit_format, cli.read_input(args.sky))
        if cf.units != df.units:
            raise cli.StageError(f"{args.sky}: units {cf.units!r} differ from the display's "
                                 f"{df.units!r} ({args.display})")
        outside = Outside.of(cf, df)
        if outside is None:
            msgs.info(f"outside: black ({args.sky} has no daylight circuit of the display's)")
        else:
            names = sorted({df.circuits[i]["name"] for i, _ in outside.terms})
            msgs.info("outside: the sky and ground of circuits " + ", ".join(names))
    viewer = Viewer(df, settings, outside)
    log, first = [], None
    with cli.StagedFiles(".render-") as staged:   # the frames appear all at once, or none
        for frame in render_walk(df, walk, settings, args.fps, args.frames, msgs, viewer):
            write_image(staged.path(pattern % frame.state.frame), frame.image, frame.exposure,
                        viewer.white, exr_metadata(frame))
            if args.map and "%" in args.map:
                write_image(staged.path(args.map % frame.state.frame), map_view(viewer, frame),
                            frame.exposure, viewer.white)
            first = first or frame
            log.append(frame.log)
        if first is None:
            raise cli.StageError(f"{args.path}: --frames selects none of its "
                                 f"{len(walk.frames(args.fps))} frames", cli.EXIT_USAGE)
        if args.map and "%" not in args.map:
            track = np.array([walk.pose_at(t)[0] for t in walk.frames(args.fps)])
            write_image(staged.path(args.map), map_view(viewer, first, track), first.exposure,
                        viewer.white)
        staged.commit()
    if args.log:
        cli.write_output(args.log, b"".join(jsonl.dump_line(r) for r in log))
    ms = np.array([r["ms"] for r in log])
    msgs.info(f"{len(log)} frames, {width}x{height}, {np.mean(ms):.1f} ms a frame on average "
              f"(max {ms.max():.1f})")


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
