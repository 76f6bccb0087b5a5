"""Greg Ward's test room divided by full-height partitions: shadow boundaries.

    python samples/wardroom/partitions.py [OUTDIR]

writes, for each scene below, OUTDIR/NAME.dxf, .path, .lum, .scmap and
.points (OUTDIR defaults to this folder). Each is the Ward room of
generate.py (10 x 6 x 3 m, ceiling 0.7, walls 0.5, floor 0.3, one 0.5 m
square 1000 lm Lambertian source in the ceiling's centre) with partitions
0.15 m thick standing from the floor to the ceiling (reflectance 0.5, layer
A-PART), which cast sharp-edged shadows on the floor and the walls:

    ward-fin    a partition from the wall y = 0 to y = 4 at x = 7: the floor
                and the end wall behind it are in its shadow, the gap beside
                it lit
    ward-stub   a free-standing partition 2 m long at x = 3 (y 2 to 4): a
                shadow wedge on the floor widening to the wall x = 0
    ward-door   a wall across the room at x = 6 with a doorway 1 m wide and
                2.1 m high: the far room is lit only by what comes through
                it, and the light through the door is a bright patch on its
                floor

The floor and the ceiling are cut around the partitions' footprints (no
polygon passes under a partition); the room's walls are whole, the
partitions butting into them. The measuring points (NAME.points, the
format of refrender --points) are the centres of a 1 m grid on every
surface that is not the source (both sides of every partition included),
then dense rows across the shadow edges (every 5 cm, 1 m long, on the
floor and on the walls the shadows fall on), where a mesh that cannot
follow a shadow boundary fails. NAME.reference.jsonl beside this file is
their irradiance measured with Mitsuba 3 (`make samples/wardroom/NAME.reference.jsonl`;
its header says how).
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

import numpy as np

from samples import dxfkit
from samples.dxfkit import Stop, rect
from samples.wardroom import generate as ward

PROGRAM = "samples/wardroom/partitions.py"
THICK = 0.15
DOOR_HEIGHT = 2.1
GRID = 1.0                   # the whole-room grid, m
ROW_STEP = 0.05              # the rows across the shadow edges, m
ROW_LENGTH = 1.0


@dataclass(frozen=True)
class Scene:
    """One divided room: its partitions as boxes (x0, y0, x1, y1, z0, z1), the
    rows of points across its shadow edges (start, end, normal), its tour."""

    name: str
    summary: str
    boxes: tuple
    rows: tuple
    stops: tuple = field(default=())


def _row_across(p, q, normal):
    return (tuple(p), tuple(q), tuple(normal))


def _scenes() -> dict[str, Scene]:
    L, W, H = ward.LENGTH, ward.WIDTH, ward.HEIGHT
    up, facing_minus_x, facing_plus_x = (0, 0, 1), (-1, 0, 0), (1, 0, 0)
    x = 7.0
    fin = Scene(
        "ward-fin", "a partition from the wall to 2 m short of the other",
        boxes=((x, 0.0, x + THICK, 4.0, 0.0, H),),
        # The end's shadow on the floor runs from (x + THICK, 4) away from the
        # source; on the end wall x = L it is the vertical line near y = 5.5
        rows=(_row_across((8.5, 4.2, 0), (8.5, 5.2, 0), up),
              _row_across((9.5, 4.7, 0), (9.5, 5.7, 0), up),
              _row_across((L, 4.9, 1.5), (L, 5.9, 1.5), facing_minus_x),
              _row_across((7.6, 2.0, 0), (8.6, 2.0, 0), up)),
        stops=(Stop((2.0, 5.0, ward.EYE), (9.0, 2.0, 1.0), 3.0),
               Stop((8.5, 5.2, ward.EYE), (9.0, 1.0, 0.5), 2.0)))
    stub = Scene(
        "ward-stub", "a free-standing partition in the room",
        boxes=((3.0 - THICK, 2.0, 3.0, 4.0, 0.0, H),),
        rows=(_row_across((1.5, 0.75, 0), (1.5, 1.75, 0), up),
              _row_across((1.5, 4.25, 0), (1.5, 5.25, 0), up),
              _row_across((0.5, 0.25, 0), (0.5, 1.25, 0), up),
              _row_across((0.0, 0.1, 1.5), (0.0, 1.1, 1.5), facing_plus_x)),
        stops=(Stop((1.0, 1.0, ward.EYE), (2.0, 3.0, 0.5), 3.0),
               Stop((6.0, 3.0, ward.EYE), (0.5, 3.0, 1.0), 2.0)))
    d0, d1 = 2.5, 3.5
    x = 6.0
    door = Scene(
        "ward-door", "a wall across the room with a doorway",
        boxes=((x, 0.0, x + THICK, d0, 0.0, H), (x, d1, x + THICK, W, 0.0, H),
               (x, d0, x + THICK, d1, DOOR_HEIGHT, H)),
        # The patch of light through the door on the far room's floor
        rows=(_row_across((7.0, 2.2, 0), (7.0, 3.2, 0), up),
              _row_across((7.5, 3.0, 0), (8.5, 3.0, 0), up),
              _row_across((8.2, 3.0, 0), (9.2, 3.0, 0), up),
              _row_across((6.4, 2.0, 0), (6.4, 3.0, 0), up)),
        stops=(Stop((2.0, 3.0, ward.EYE), (8.0, 3.0, 0.5), 3.0),
               Stop((8.5, 1.5, ward.EYE), (6.5, 3.0, 0.5), 2.0)))
    return {s.name: s for s in (fin, stub, door)}


SCENES = _scenes()


def _uncovered(x0, y0, x1, y1, holes) -> list[tuple]:
    """The rectangle (x0, y0, x1, y1) less axis-aligned holes, as rectangles: the
    grid of every hole's edges, each row's free cells joined along x."""
    xs = sorted({x0, x1, *(min(max(v, x0), x1) for h in holes for v in (h[0], h[2]))})
    ys = sorted({y0, y1, *(min(max(v, y0), y1) for h in holes for v in (h[1], h[3]))})
    out = []
    for ya, yb in zip(ys, ys[1:]):
        run = None
        for xa, xb in zip(xs, xs[1:]):
            cx, cy = 0.5 * (xa + xb), 0.5 * (ya + yb)
            covered = any(h[0] < cx < h[2] and h[1] < cy < h[3] for h in holes)
            if covered:
                if run:
                    out.append(run)
                run = None
            else:
                run = (run[0], ya, xb, yb) if run else (xa, ya, xb, yb)
        if run:
            out.append(run)
    return out


def _draw_box(msp, box, boxes) -> None:
    """A partition's faces that can be seen: none against the floor, the ceiling or
    the room's walls, and of an end against another box only what that box leaves."""
    L, W, H = ward.LENGTH, ward.WIDTH, ward.HEIGHT
    x0, y0, x1, y1, z0, z1 = box
    quads = dict(zip(("bottom", "top", "south", "east", "north", "west"),
                     dxfkit.box_quads(x0, y0, z0, x1, y1, z1)))
    skip = {"bottom"} if z0 <= 0.0 else set()
    if z1 >= H:
        skip.add("top")
    if y0 <= 0.0:
        skip.add("south")
    if y1 >= W:
        skip.add("north")
    if x0 <= 0.0:
        skip.add("west")
    if x1 >= L:
        skip.add("east")
    for side, y in (("south", y0), ("north", y1)):
        if side in skip:
            continue
        against = [b for b in boxes if b is not box and b[0] == x0 and b[2] == x1
                   and (b[3] == y if side == "south" else b[1] == y)]
        if not against:
            continue
        skip.add(side)
        # The end's parts above and below what the neighbours cover
        cuts = sorted({z0, z1, *(min(max(v, z0), z1) for b in against for v in b[4:6])})
        for za, zb in zip(cuts, cuts[1:]):
            mid = 0.5 * (za + zb)
            if any(b[4] < mid < b[5] for b in against):
                continue
            q = dxfkit.box_quads(x0, y0, za, x1, y1, zb)
            msp.face(dict(zip(("bottom", "top", "south", "east", "north", "west"), q))[side],
                     "A-PART")
    for side, q in quads.items():
        if side not in skip:
            msp.face(q, "A-PART")


def draw(kit: dxfkit.Kit, scene: Scene) -> None:
    """The Ward room with the scene's partitions: floor and ceiling cut round them."""
    L, W, H = ward.LENGTH, ward.WIDTH, ward.HEIGHT
    msp = kit.model
    on_floor = [b[:4] for b in scene.boxes if b[4] <= 0.0]
    under_ceiling = [b[:4] for b in scene.boxes if b[5] >= H]
    for r in _uncovered(0.0, 0.0, L, W, on_floor):
        msp.face(rect(*r, 0.0, up=True), "A-FLOR")
    for r in _uncovered(0.0, 0.0, L, W, under_ceiling + [ward.source_box()]):
        msp.face(rect(*r, H, up=False), "A-CLNG")
    outline = [(0.0, 0.0), (0.0, W), (L, W), (L, 0.0), (0.0, 0.0)]
    msp.extrude(outline, 0.0, H, "A-WALL")
    for box in scene.boxes:
        _draw_box(msp, box, scene.boxes)
    h = ward.SOURCE / 2
    block = kit.block("WARD-SOURCE", attdefs=("CIRCUIT", "TYPE"))
    block.face(rect(-h, -h, h, h, 0.0, up=False), "E-LITE-LENS")
    kit.close("WARD-SOURCE", block)
    dxfkit.fixture(msp, "WARD-SOURCE", (L / 2, W / 2, H), "C01", "ward-source")


def _grid_on(corners: np.ndarray, normal) -> list[tuple]:
    """Centres of a GRID m grid on the rectangle with these 4 corners (in order)."""
    a, b, d = corners[0], corners[1], corners[3]
    u, v = b - a, d - a
    nu = max(1, int(round(np.linalg.norm(u) / GRID)))
    nv = max(1, int(round(np.linalg.norm(v) / GRID)))
    out = []
    for j in range(nv):
        for i in range(nu):
            p = a + u * (i + 0.5) / nu + v * (j + 0.5) / nv
            out.append((*(round(float(c), 6) for c in p), *normal))
    return out


def points(scene: Scene) -> list[tuple]:
    """The scene's measuring points (x, y, z, nx, ny, nz): the 1 m grid on every
    drawn surface but the source, then the rows across the shadow edges."""
    kit = dxfkit.Kit("m")
    draw(kit, scene)
    out = []
    for e in kit.model.layout.query("3DFACE"):
        if e.dxf.layer == "E-LITE-LENS":
            continue
        corners = np.array([e.dxf.vtx0, e.dxf.vtx1, e.dxf.vtx2, e.dxf.vtx3], float)
        n = np.cross(corners[1] - corners[0], corners[3] - corners[0])
        n = n / np.linalg.norm(n)
        out += _grid_on(corners, tuple(float(round(c, 6)) + 0.0 for c in n))
    L, W, H = ward.LENGTH, ward.WIDTH, ward.HEIGHT
    # The room's walls, each with the normal facing into the room
    walls = [(((0, 0, 0), (0, W, 0), (0, W, H), (0, 0, H)), (1.0, 0.0, 0.0)),
             (((0, W, 0), (L, W, 0), (L, W, H), (0, W, H)), (0.0, -1.0, 0.0)),
             (((L, W, 0), (L, 0, 0), (L, 0, H), (L, W, H)), (-1.0, 0.0, 0.0)),
             (((L, 0, 0), (0, 0, 0), (0, 0, H), (L, 0, H)), (0.0, 1.0, 0.0))]
    for w, n in walls:
        c = np.array(w, float)
        for p in _grid_on(c, n):
            if not any(b[0] - 1e-9 <= p[0] <= b[2] + 1e-9 and b[1] - 1e-9 <= p[1] <= b[3] + 1e-9
                       and b[4] <= p[2] <= b[5] for b in scene.boxes):
                out.append(p)
    for p, q, n in scene.rows:
        p, q = np.array(p, float), np.array(q, float)
        steps = int(round(np.linalg.norm(q - p) / ROW_STEP))
        for k in range(steps + 1):
            at = p + (q - p) * k / steps
            out.append((*(round(float(c), 6) for c in at), *(float(v) for v in n)))
    return out


def write_points(scene: Scene, path: str) -> None:
    lines = [f"# {scene.name}: the Ward room with {scene.summary}",
             f"# written by {PROGRAM}: a {GRID:g} m grid on every surface, then rows across "
             "the shadow edges; x y z nx ny nz (m)"]
    lines += [" ".join(f"{v:g}" for v in p) for p in points(scene)]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def generate_scene(outdir: str, scene: Scene) -> str:
    kit = dxfkit.Kit("m")
    draw(kit, scene)
    base = os.path.join(outdir, scene.name)
    dxfkit.save(kit.doc, base + ".dxf")
    dxfkit.write_path(base + ".path", PROGRAM, "m", dxfkit.tour(list(scene.stops), speed=1.0))
    dxfkit.write_lum(
        base + ".lum", PROGRAM,
        types=[{"type": "ward-source", "lumens": ward.LUMENS, "color": [1.0, 1.0, 1.0],
                "distribution": {"kind": "diffuse"}}],
        circuits=[{"name": "C01", "level": 1.0, "label": "Ceiling source"}])
    grey = [{"layer": layer, "reflectance": [rho] * 3} for layer, rho in
            {**ward.REFLECTANCE, "A-PART": 0.5}.items()]
    dxfkit.write_scmap(base + ".scmap", PROGRAM,
                       [{"layer": "E-LITE-LENS", "reflectance": [0.0, 0.0, 0.0],
                         "emitter": True}] + grey)
    write_points(scene, base + ".points")
    return dxfkit.summary(scene.name, kit.model,
                          f"{scene.summary}, {len(points(scene))} measuring points")


def generate(outdir: str) -> list[str]:
    """Write every scene into outdir; return their summary lines."""
    return [generate_scene(outdir, s) for s in SCENES.values()]


if __name__ == "__main__":
    for line in generate(dxfkit.output_dir(os.path.dirname(os.path.abspath(__file__)))):
        print(line, file=sys.stderr)
