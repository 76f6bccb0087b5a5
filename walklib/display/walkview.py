"""The live walkthrough: a local web server for the viewer page in web/.

The page (web/index.html, web/walkview.js) is built on three.js, which
`make web` installs from npm into web/node_modules; the server hands out
the page, three.js's module files, the model as a .glb (walklib.display.gltf)
and, when there is a viewer path, its frames. Nothing is fetched from
elsewhere at run time.

A path is sampled here, once per canvas size, by the same code render uses:
each frame's camera (`viewer.camera_at`: the pose, and a near plane kept
clear of the eye's cell walls) and its state in the adaptive refinement
(`refine.schedule`: circuit levels, level, blend and anti-aliasing
samples), so that the page shows a path's frame with render's very camera,
levels and refinement step.

Routes: / (the page), /walkview.js, /walkview.css, /three/... (three.js's
build/ and examples/jsm/ folders), /model.glb, /path.json?width=W&height=H
(404 without a path). The server listens on one loopback address only.
"""
from __future__ import annotations

import mimetypes
import os
import socket
import threading
import urllib.parse
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import orjson

from formats import display as display_format
from formats import path as path_format
from walklib.display import refine
from walklib.display.viewer import camera_at

WEB = os.path.join(os.path.dirname(os.path.abspath(__file__)), "web")
THREE = os.path.join(WEB, "node_modules", "three")
PAGE_FILES = {"/": "index.html", "/index.html": "index.html", "/walkview.js": "walkview.js",
              "/walkview.css": "walkview.css"}
THREE_FOLDERS = ("build", os.path.join("examples", "jsm"))
LOOPBACK = ("127.0.0.1", "::1", "localhost")
MAX_SIZE = 8192
TYPES = {".js": "text/javascript", ".html": "text/html; charset=utf-8", ".css": "text/css",
         ".json": "application/json", ".glb": "model/gltf-binary"}


def three_missing() -> str | None:
    """Why the page cannot be served (three.js not installed), or None."""
    if os.path.isfile(os.path.join(THREE, "build", "three.module.js")):
        return None
    return f"{THREE}: three.js is not installed (run `make web`)"


def path_frames(df: display_format.DisplayFile, walk: path_format.Path, width: int,
                height: int, blend_frames: int = refine.BLEND_FRAMES) -> dict:
    """The path as the page plays it: per frame t, eye, gaze, view and projection
    matrices (4 x 4, column-major, as WebGL takes them), circuit levels, level, blend and
    anti-aliasing samples."""
    times = walk.frames()
    states = refine.schedule(walk, times, df.circuits, blend_frames)
    frames = []
    for state in states:
        cam = camera_at(df, walk, state.t, width, height)
        frames.append({"t": state.t, "eye": cam.eye.tolist(),
                       "gaze": (-cam.camera_from_world[2, :3]).tolist(),
                       "view": cam.camera_from_world.T.ravel().tolist(),
                       "projection": cam.clip_from_camera.T.ravel().tolist(),
                       "levels": list(state.levels), "level": state.level,
                       "blend": state.blend, "samples": state.samples})
    return {"name": walk.name, "fps": walk.fps, "width": width, "height": height,
            "frames": frames}


class Site:
    """What the server hands out: the model, its display file and an optional path."""

    def __init__(self, glb: bytes, df: display_format.DisplayFile,
                 walk: path_format.Path | None = None, log=None):
        self.glb, self.df, self.walk, self.log = glb, df, walk, log
        self._frames: dict[tuple[int, int], bytes] = {}
        self._lock = threading.Lock()

    def frames(self, width: int, height: int) -> bytes:
        """/path.json for one canvas size, made once."""
        with self._lock:
            key = (width, height)
            if key not in self._frames:
                self._frames[key] = orjson.dumps(path_frames(self.df, self.walk, width, height),
                                                 option=orjson.OPT_SERIALIZE_NUMPY)
            return self._frames[key]

    def static(self, route: str) -> str | None:
        """The file behind a page or three.js route, or None (never outside its folder)."""
        if route in PAGE_FILES:
            return os.path.join(WEB, PAGE_FILES[route])
        if not route.startswith("/three/"):
            return None
        relative = os.path.normpath(urllib.parse.unquote(route[len("/three/"):]))
        if relative.startswith("..") or os.path.isabs(relative):
            return None
        if not any(relative.startswith(folder + os.sep) for folder in THREE_FOLDERS):
            return None
        name = os.path.join(THREE, relative)
        return name if os.path.isfile(name) else None


def _size(query: dict, key: str) -> int:
    value = int(query.get(key, ["640"])[0])
    if not 1 <= value <= MAX_SIZE:
        raise ValueError(key)
    return value


def handler_for(site: Site) -> type[BaseHTTPRequestHandler]:
    """The request handler class serving `site`."""

    class Handler(BaseHTTPRequestHandler):
        server_version = "walkview"

        def log_message(self, fmt, *args):   # one line per request only when asked
            if site.log:
                site.log(fmt % args)

        def _send(self, body: bytes, content_type: str, status=HTTPStatus.OK) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            if self.command != "HEAD":
                self.wfile.write(body)

        def _fail(self, status: HTTPStatus, text: str) -> None:
            self._send(text.encode() + b"\n", "text/plain; charset=utf-8", status)

        def do_GET(self):
            url = urllib.parse.urlsplit(self.path)
            route = url.path
            if route == "/model.glb":
                return self._send(site.glb, TYPES[".glb"])
            if route == "/path.json":
                if site.walk is None:
                    return self._fail(HTTPStatus.NOT_FOUND, "no viewer path")
                query = urllib.parse.parse_qs(url.query)
                try:
                    width, height = _size(query, "width"), _size(query, "height")
                except ValueError:
                    return self._fail(HTTPStatus.BAD_REQUEST,
                                      f"width and height must be 1 to {MAX_SIZE}")
                return self._send(site.frames(width, height), TYPES[".json"])
            name = site.static(route)
            if name is None:
                return self._fail(HTTPStatus.NOT_FOUND, f"{route}: not found")
            with open(name, "rb") as f:
                body = f.read()
            kind = TYPES.get(os.path.splitext(name)[1]) or mimetypes.guess_type(name)[0]
            self._send(body, kind or "application/octet-stream")

        do_HEAD = do_GET

    return Handler


def make_server(site: Site, port: int = 0, host: str = "127.0.0.1") -> ThreadingHTTPServer:
    """A server for `site` on host:port (port 0: any free one), loopback addresses only."""
    if host not in LOOPBACK:
        raise ValueError(f"{host}: walkview listens on the loopback only ({', '.join(LOOPBACK)})")

    class Server(ThreadingHTTPServer):
        address_family = socket.AF_INET6 if ":" in host else socket.AF_INET
        daemon_threads = True

    return Server((host, port), handler_for(site))


def url_of(server: ThreadingHTTPServer) -> str:
    """The page's address on a running server."""
    host, port = server.server_address[:2]
    return f"http://{f'[{host}]' if ':' in host else host}:{port}/"

