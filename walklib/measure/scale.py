"""How each stage's time and memory grow with the model: the chain run stage
by stage on generated buildings of growing size, each stage as a program of
its own (walklib.measure.timing: wall seconds, peak resident memory of that
process), and the growth fitted as a power of the polygon count.

Two kinds of building, sized by the polygons asked for:
    synthetic   samples/synthetic's grid of rooms (generate.py --faces N:
                floors, ceilings, walls with doorways, furniture blocks, one
                ceiling fixture a room, one circuit a row of rooms)
    office      samples/office made larger (generate.py --storeys S --bays B:
                a double-loaded corridor a storey, a stair through all of
                them, six circuits a storey), with its surface map, luminaire
                schedule and the Makefile's partition threshold
The chain is the Makefile's plain one (dxf2poly, dxf2sc, dxf2circuit,
dxf2template, partition, cells, radiosity, coarsen, mkdisplay) and a short
render: a few frames of a viewer path, drawn at 320 x 240.
"""
from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field

import numpy as np

from formats import jsonl
from walklib.measure.timing import run, stage_argv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILDINGS = ("synthetic", "office")
# Polygons a bay and storey of the office (7,250 for the sample's 3 x 12)
OFFICE_PER_BAY = 200.0


@dataclass
class Measured:
    stage: str
    seconds: float | None = None      # None: not run (an earlier stage failed or timed out)
    megabytes: float | None = None
    status: int | None = None
    note: str = ""
    cpu: float | None = None          # CPU seconds (user + system) of the stage's process


@dataclass
class Size:
    faces: int                        # asked of the generator
    polygons: int = 0                 # in the .poly
    stages: list[Measured] = field(default_factory=list)

    def seconds(self, stage: str) -> float | None:
        return next((m.seconds for m in self.stages if m.stage == stage and m.status == 0), None)

    def cpu(self, stage: str) -> float | None:
        return next((m.cpu for m in self.stages if m.stage == stage and m.status == 0), None)

    def megabytes(self, stage: str) -> float | None:
        return next((m.megabytes for m in self.stages if m.stage == stage and m.status == 0),
                    None)


def path_in_first_room(stem: str, frames: int) -> None:
    """A viewer path across the grid's first room (metres), `frames` frames at 4 a second."""
    header = jsonl.make_header("walkthrough.path", "1.0", "m",
                               [{"program": "walklib.measure.scale", "version": "0",
                                 "args": [], "inputs": []}], name="scale", fps=4.0)
    end = max(frames - 1, 1) / 4.0
    records = [{"kind": "key", "t": 0.0, "eye": [0.8, 0.8, 1.6], "look_at": [3.2, 3.2, 1.4],
                "fov": 60.0},
               {"kind": "key", "t": end, "eye": [3.2, 0.8, 1.6], "look_at": [0.8, 3.2, 1.4],
                "fov": 60.0}]
    with open(stem + ".path", "wb") as f:
        f.write(jsonl.dumps(header, records))


def office_size(polygons: int) -> tuple[int, int]:
    """(storeys, bays) of an office of about `polygons` polygons: wings about
    six bays longer for each storey more, as a building grows both ways."""
    wings = max(1, round(math.sqrt(polygons / (OFFICE_PER_BAY * 12 * 2))))
    storeys = max(3, round(polygons / (OFFICE_PER_BAY * 12 * wings)))
    return storeys, 12 * wings


def generator(building: str, folder: str, polygons: int) -> list[str]:
    script = os.path.join(ROOT, "samples", building, "generate.py")
    if building == "office":
        storeys, bays = office_size(polygons)
        return [sys.executable, script, folder, "--storeys", str(storeys), "--bays", str(bays)]
    return [sys.executable, script, folder, "--faces", str(polygons)]


def steps(stem: str, jobs: int, building: str = "synthetic",
          frames: int = 8) -> list[tuple[str, list[str], str]]:
    """(stage, argv, output) of the chain, in order, as the Makefile runs it."""
    s = stem
    office = building == "office"
    smap = ["--map", s + ".scmap"] if office else []
    lum = ["--schedule", s + ".lum"] if office else []
    threshold = ["--threshold", "0.5"] if office else []
    return [
        ("dxf2poly", stage_argv("dxf2poly", *smap, s + ".dxf", "-o", s + ".poly"), s + ".poly"),
        ("dxf2sc", stage_argv("dxf2sc", *smap, s + ".dxf", s + ".poly", "-o", s + ".sc"),
         s + ".sc"),
        ("dxf2circuit", stage_argv("dxf2circuit", *lum, s + ".dxf", s + ".poly", s + ".sc",
                                   "-o", s + ".circuit"), s + ".circuit"),
        ("dxf2template", stage_argv("dxf2template", "--circuit", s + ".circuit", s + ".dxf",
                                    s + ".poly", "-o", s + ".template"), s + ".template"),
        ("partition", stage_argv("partition", "--sc", s + ".sc", *threshold, s + ".poly",
                                 "-o", s + ".partition"), s + ".partition"),
        ("cells", stage_argv("cells", "--sc", s + ".sc", "--jobs", str(jobs), s + ".partition",
                             s + ".poly", "-o", s + ".cell"), s + ".cell"),
        ("radiosity", stage_argv("radiosity", "--jobs", str(jobs), "--pvs", s + ".cell",
                                 s + ".poly", s + ".sc",
                                 s + ".circuit", "-o", s + ".1.patch"), s + ".1.patch"),
        ("coarsen", stage_argv("coarsen", "--poly", s + ".poly", s + ".1.patch",
                               "-o", s + ".0.patch"), s + ".0.patch"),
        ("mkdisplay", stage_argv("mkdisplay", s + ".0.patch", s + ".1.patch", s + ".partition",
                                 s + ".cell", s + ".template", "-o", s + ".display"),
         s + ".display"),
        ("render", stage_argv("render", "--size", "320x240", "--frames", f"0:{frames}",
                              s + ".display", s + ".path", "-o", s + ".frames"), s + ".frames"),
    ]


STAGES = [name for name, _, _ in steps("x", 1)]


def measure(faces: int, folder: str, jobs: int, timeout: float | None, frames: int,
            log=sys.stderr, building: str = "synthetic") -> Size:
    """Generate a building of about `faces` polygons in `folder` and run the chain
    on it, stage by stage; a stage that fails or uses more than `timeout`
    seconds of CPU stops the chain there (the later stages are not run)."""
    os.makedirs(folder, exist_ok=True)
    stem = os.path.join(folder, building)
    size = Size(faces)
    gen = run(generator(building, folder, faces))
    if gen.status != 0:
        size.stages.append(Measured("generate", gen.seconds, gen.megabytes, gen.status,
                                    gen.stderr.strip()[-200:]))
        return size
    if building == "synthetic":     # the office's generator writes its own path
        path_in_first_room(stem, frames)
    # The front end's parse cache, fresh for each building: dxf2poly parses,
    # the three programs after it load the drawing (walklib/dxf/cache.py)
    os.environ.setdefault("WALK_CACHE", os.path.join(folder, "cache"))
    failed = False
    for stage, argv, output in steps(stem, jobs, building, frames):
        if failed:
            size.stages.append(Measured(stage, note="not run"))
            continue
        if timeout:     # a limit on the stage's CPU time, not on its wall time
            argv = ["bash", "-c", 'ulimit -t "$0" && exec "$@"', str(math.ceil(timeout)), *argv]
        done = run(argv)
        note = ""
        if done.status != 0:
            failed = True
            lines = done.stderr.strip().splitlines()
            note = (f"over {timeout:g} s of CPU, stopped" if done.status in (-24, -9, 152, 137)
                    else (lines[-1] if lines else f"exit {done.status}"))
        size.stages.append(Measured(stage, done.seconds, done.megabytes, done.status, note,
                                    done.cpu_seconds))
        if stage == "dxf2poly" and done.status == 0:
            with open(output, "rb") as f:
                size.polygons = sum(1 for _ in f) - 1
        print(f"bench_scale: {building} {faces}: {stage} {done.seconds:.1f} s "
              f"({done.cpu_seconds:.1f} s CPU), "
              f"{done.megabytes:.0f} MiB{', ' + note if note else ''}", file=log, flush=True)
    return size


def exponent(ns: list[float], ys: list[float]) -> float | None:
    """The slope of log y against log n (least squares), or None under two points."""
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys)
           if n and y is not None and y > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def table(sizes: list[Size]) -> str:
    """Markdown: one row per stage, wall time (CPU time) and peak memory at each
    size, and the exponents fitted to CPU time and memory."""
    head = "| stage | " + " | ".join(f"{s.polygons:,} polygons" for s in sizes)
    head += " | time exponent | memory exponent |\n|---|" + "---:|" * (len(sizes) + 2)
    rows = [head]
    ns = [s.polygons for s in sizes]
    for stage in STAGES:
        cells = []
        for s in sizes:
            m = next((m for m in s.stages if m.stage == stage), None)
            if m is None or m.seconds is None:
                cells.append("not run")
            elif m.status != 0:
                cpu = f", {m.cpu:.1f} CPU" if m.cpu is not None else ""
                mem = f", {m.megabytes:,.0f} MiB" if m.megabytes is not None else ""
                cells.append(f"{m.note} ({m.seconds:.1f} s{cpu}{mem})")
            else:
                cpu = f" ({m.cpu:.1f} CPU)" if m.cpu is not None else ""
                cells.append(f"{m.seconds:.1f} s{cpu}, {m.megabytes:,.0f} MiB")
        t = exponent(ns, [s.cpu(stage) if s.cpu(stage) is not None else s.seconds(stage)
                          for s in sizes])
        mem = exponent(ns, [s.megabytes(stage) for s in sizes])
        rows.append(f"| {stage} | " + " | ".join(cells) +
                    f" | {'' if t is None else f'{t:.2f}'} | {'' if mem is None else f'{mem:.2f}'} |")
    done = [[m for m in s.stages if m.seconds is not None and m.status == 0] for s in sizes]
    wall = [sum(m.seconds for m in d) for d in done]
    cpu = [sum(m.cpu or 0.0 for m in d) for d in done]
    whole = all(len(d) == len(STAGES) for d in done)    # no size stopped early
    k = exponent(ns, cpu) if whole else None
    rows.append(f"| {'whole chain' if whole else 'stages that ran'} | "
                + " | ".join(f"{w:.1f} s ({c:.1f} CPU)" for w, c in zip(wall, cpu))
                + f" | {'' if k is None else f'{k:.2f}'} | |")
    return "\n".join(rows) + "\n"


def plot(results: dict[str, list[Size]]):
    """A log-log figure, a row per building: wall time and peak memory of each
    stage against polygons, each stage's fitted exponent in the legend."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(11, 4.5 * len(results)))
    axes = fig.subplots(len(results), 2, squeeze=False)
    for (building, sizes), (ax_t, ax_m) in zip(results.items(), axes):
        ns = [s.polygons for s in sizes]
        for stage in STAGES:
            for ax, values in ((ax_t, [s.cpu(stage) for s in sizes]),
                               (ax_m, [s.megabytes(stage) for s in sizes])):
                pts = [(n, v) for n, v in zip(ns, values) if v is not None and v > 0]
                if not pts:
                    continue
                k = exponent(ns, values)
                label = stage + (f" (n^{k:.2f})" if k is not None else "")
                ax.plot(*zip(*pts), marker="o", label=label)
        for ax, what in ((ax_t, "CPU time (s)"), (ax_m, "peak memory (MiB)")):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("polygons")
            ax.set_ylabel(what)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        ax_t.set_title(f"{building}: CPU time per stage (one process a stage)", fontsize=9)
        ax_m.set_title(f"{building}: peak memory per stage", fontsize=9)
    fig.tight_layout()
    return fig


def dump(results: dict[str, list[Size]]) -> str:
    """The measurements as JSON (scale.json), to join runs or plot them again."""
    return json.dumps({b: [asdict(s) for s in sizes] for b, sizes in results.items()},
                      indent=1) + "\n"


def load(texts: list[str]) -> dict[str, list[Size]]:
    """Measurements of several runs (dump's JSON) joined: per building, the
    sizes in order of polygons (a size measured twice: the later run's)."""
    joined: dict[str, dict[int, Size]] = {}
    for text in texts:
        for building, sizes in json.loads(text).items():
            for raw in sizes:
                size = Size(raw["faces"], raw["polygons"],
                            [Measured(**m) for m in raw["stages"]])
                joined.setdefault(building, {})[size.faces] = size
    return {b: sorted(by.values(), key=lambda s: s.polygons) for b, by in joined.items()}
