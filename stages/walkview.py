"""NAME
    walkview - walk a lit model live in a web browser

SYNOPSIS
    walkview MODEL[.display|.glb] [--path WALK.path] [--port N] [--host ADDR]

DESCRIPTION
    walkview is the paper's interactive viewer in a browser. It serves, on
    this machine's loopback address only, a page built on three.js
    (installed from npm by `make web`; nothing is fetched from elsewhere
    while it runs) and prints one line on stdout, the page's URL. It serves
    until interrupted (Ctrl-C).

    MODEL is a stem: MODEL.display is read, and MODEL.glb (from mkgltf)
    is served when it was made from that very display file; otherwise the
    display is converted in memory, as mkgltf would, and a stale MODEL.glb
    is warned of. The viewer path is WALK.path, or MODEL.path when it
    exists.

    On the page:

    - walk with WASD or the arrow keys (shift runs) and look with the
      mouse (click the view to capture it, Esc frees it, or drag), at eye
      height (1.6 m) above the floor under the eye, walking up steps of up
      to 0.45 m and not through the model's polygons;
    - only the potentially visible set of the cell holding the eye is
      drawn (the cell is found from the partition, as render finds it);
      the panel shows the cell, the polygons and triangles drawn and the
      frame time; "PVS culling" off draws the whole model;
    - one dimmer per circuit (daylight circuits included), recombined on
      the GPU from the per-circuit colours, the paper's linear combination,
      and the template's level presets;
    - adaptive refinement as the paper does it: the coarse polygons while
      moving; standing still, the radiosity patches blended in over 50
      frames, then anti-aliasing, one jittered sample a frame accumulated
      as render's are (up to 64), then no drawing until something changes
      (render's diagonal choice and subdivision of patches are not done);
    - a map inset with the cells at the eye's height (the eye's cell in
      yellow) and the eye (red) with its gaze;
    - "play path" plays the viewer path frame by frame, with render's
      cameras, circuit levels and refinement schedule; a key takes over.

    The page's window.walk object lets scripts drive it (tests do): pose,
    path frames, captures and frame-time benchmarks (drawn frames alone,
    and frames shown in the page).

    Without a GPU (Chromium's software WebGL, SwiftShader), start the
    browser with --disable-gpu-compositing: the page is then composited in
    software, about 15 ms a frame less than through SwiftShader.

OPTIONS

FILES
    MODEL.display (schemas/display.md), MODEL.glb (mkgltf(1)), WALK.path
    (schemas/path.md); the page's files are walklib/display/web/ and
    three.js its node_modules/three.

EXAMPLES
    walkview samples/office/office
    walkview --port 9000 office.display --path tour.path
    make samples/office/office.glb && walkview samples/office/office

SEE ALSO
    mkgltf(1), render(1), mkdisplay(1), schemas/display.md, schemas/path.md
"""
from __future__ import annotations

import os

from formats import display, path
from walklib import __version__, cli
from walklib.display import gltf, walkview

PROG = "walkview"
EXTENSIONS = (".display", ".glb")


def _port(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 65535:
        raise ValueError(text)
    return value


_port.__name__ = "port"

OPTIONS = [
    cli.Opt("model", metavar="MODEL", help="The model: MODEL, MODEL.display or MODEL.glb."),
    cli.Opt("--path", metavar="WALK.path", help="The viewer path (default: MODEL.path if it exists)."),
    cli.Opt("--port", type=_port, default=8018, metavar="N",
            help="The port to listen on (0: any free one)."),
    cli.Opt("--host", default="127.0.0.1", choices=walkview.LOOPBACK,
            help="The loopback address to listen on."),
    cli.Opt("--log-requests", action="store_true", dest="log_requests",
            help="Print one line on stderr for each request."),
]


def _model(args, msgs: cli.Messages):
    """(display file, .glb bytes, path or None) for MODEL."""
    stem, ext = os.path.splitext(args.model)
    if ext not in EXTENSIONS:
        stem = args.model
    source = cli.read_input(stem + ".display")
    df = cli.read_format(display, source)
    glb = None
    if os.path.exists(stem + ".glb"):
        data = cli.read_input(stem + ".glb").data
        try:
            fresh = gltf.made_from(gltf.loads(data)[0], source.sha256)
        except gltf.GlbError as exc:
            raise cli.StageError(f"{stem}.glb: {exc}") from None
        if fresh:
            glb = data
        else:
            msgs.warn(f"{stem}.glb was not made from {source.name}: serving a fresh "
                      f"conversion (make {stem}.glb writes it)")
    if glb is None:
        provenance = cli.chain_provenance([df.provenance],
                                          cli.provenance_entry(PROG, args.argv, [source]))
        glb = gltf.to_glb(df, provenance, f"walkthrough {PROG} {__version__}")
    walk_name = args.path or (stem + ".path" if os.path.exists(stem + ".path") else None)
    walk = None
    if walk_name:
        walk = cli.read_format(path, cli.read_input(walk_name))
        if walk.units != df.units:
            raise cli.StageError(f"{walk_name}: units {walk.units!r} differ from the display's "
                                 f"{df.units!r} ({source.name})")
    return df, glb, walk


def _work(args, msgs: cli.Messages) -> None:
    missing = walkview.three_missing()
    if missing:
        raise cli.StageError(missing, cli.EXIT_IO)
    df, glb, walk = _model(args, msgs)
    site = walkview.Site(glb, df, walk, log=msgs.info if args.log_requests else None)
    try:
        server = walkview.make_server(site, args.port, args.host)
    except OSError as exc:
        raise cli.StageError(f"{args.host}:{args.port}: cannot listen: {exc.strerror}",
                             cli.EXIT_IO) from None
    with server:
        cli.write_output("-", walkview.url_of(server).encode() + b"\n")
        msgs.info(f"serving {args.model} ({len(glb)} bytes of glTF"
                  + (f", path {walk.name}" if walk else ", no path") + "); Ctrl-C stops")
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            msgs.info("stopped")


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
