"""What accuracy costs in time: one model's walkthrough built and measured in one run.

`build_report` builds the model's chain into OUT/build (each stage timed as
a program: wall seconds and peak memory), then measures, section by section
(SECTIONS):

- the paper's Table 1 for each visibility method, with preprocessing time
  and memory (walklib.measure.table1);
- accuracy against time for each stage that trades one for the other:
  visibility (sample budget -> false-invisible pixels, PVS size, time;
  conservative beside it), radiosity (rays and patch size -> error against
  the Mitsuba reference, time; residual unshot energy against shots),
  display (compact against full colour encoding: error and bytes) and
  rendering (anti-aliasing samples -> difference from the converged image,
  time; coarse frame time with and without the PVS beside the polygon-count
  speedup);
- which effects the scene called for and which it skipped, with the time
  that saved;
- the numerical hard cases run on the model (walklib.measure.hardcases);
- radiosity against Mitsuba 3 at equal error on a peer model.

OUT/report.md is the report, readable on its own; its plots are PNGs beside
it. The budgets are FULL, or QUICK for a smoke run of seconds to a minute.
"""
from __future__ import annotations

import dataclasses
import os
import shlex
import time
from types import SimpleNamespace

from formats import cell, display, partition, path
from walklib import cli
from walklib.display import refine
from walklib.lighting import patches
from walklib.measure import display as display_measure
from walklib.measure import hardcases, radiosity, render, table1, visibility
from walklib.measure.output import table
from walklib.measure.timing import stage_argv, timed
from walklib.visibility import cells

SECTIONS = ["Build", "Table 1", "Visibility", "Radiosity", "Display", "Rendering",
            "Effects called for and skipped", "Numerical hard cases",
            "Radiosity against Mitsuba 3 at equal error"]

# Budgets of the full and the quick run
FULL = SimpleNamespace(budgets=[1024, 4096, 16384, 65536], points=32, size=32,
                       check_fps=5.0, table_samples=8192, shots=[100, 300, 1000, 3000],
                       floor=1e-3,
                       rays=[2e4, 1e5, 5e5],
                       patch_sizes=["60in", "30in"], patches=48, spp=512,
                       chain_rays="2e5", chain_residual="0.01", chain_patch="30in",
                       hard_rays=5e4, hard_residual=0.02, aa=[1, 2, 4, 8, 16], aa_ref=64,
                       peer_spp=[16, 64, 256, 1024], peer_ref_spp=4096, peer_patches=100,
                       frames_every=5)
QUICK = SimpleNamespace(budgets=[64, 256, 1024], points=6, size=12,
                        check_fps=0.5, table_samples=1024, shots=[30, 100, 300], floor=0.05,
                        rays=[1e4, 4e4],
                        patch_sizes=["60in"], patches=12, spp=32,
                        chain_rays="2e4", chain_residual="0.05", chain_patch="60in",
                        hard_rays=1e4, hard_residual=0.05, aa=[1, 2, 4], aa_ref=16,
                        peer_spp=[4, 16], peer_ref_spp=64, peer_patches=6, frames_every=40)


def included(text: str, name: str, out: str) -> str:
    """A measurement's Markdown (its title demoted below the report's) and its plot."""
    text = text.replace("\n# ", "\n#### ")
    if text.startswith("# "):
        text = "#### " + text[2:]
    if os.path.exists(os.path.join(out, name + ".png")):
        text += f"\n![{name}]({name}.png)\n"
    return text


class Chain:
    """The model's chain built into OUT/build, each stage a timed program.

    The stages run in the build folder and name its files by their bare
    names (the model's own files relative to it), so that the provenance
    they record names no temporary folder and holds once walkreport has
    renamed the report's folder into place.
    """

    def __init__(self, stem: str, out: str, budget: SimpleNamespace, partition_flags: str,
                 msgs: cli.Messages):
        self.stem, self.budget, self.msgs = stem, budget, msgs
        self.partition_flags = partition_flags
        self.name = os.path.basename(stem)
        self.dir = os.path.join(out, "build")
        os.makedirs(self.dir, exist_ok=True)
        self.timings: list[list] = []

    def src(self, ext: str) -> str:
        return f"{self.stem}.{ext}"

    def dst(self, ext: str) -> str:
        return os.path.join(self.dir, f"{self.name}.{ext}")

    def stage(self, prog: str, args: list[str], ext: str) -> float:
        seconds, mb = timed(stage_argv(prog, *args), self.dst(ext), cwd=self.dir)
        self.timings.append([prog, f"{self.name}.{ext}", seconds, mb])
        self.msgs.info(f"{prog} -> {self.name}.{ext}: {seconds:.2f} s")
        return seconds

    def build(self) -> None:
        b = self.budget

        def src(ext: str) -> str:      # a model file as the stages in self.dir name it
            path = self.src(ext)
            return path if os.path.isabs(path) else os.path.relpath(path, self.dir)

        def dst(ext: str) -> str:
            return f"{self.name}.{ext}"

        self.stage("partition", [src("poly"), "--sc", src("sc"),
                                 *shlex.split(self.partition_flags)], "partition")
        self.stage("cells", [dst("partition"), src("poly"), "--sc", src("sc")], "cell")
        self.stage("radiosity", [src("poly"), src("sc"), src("circuit"), "--pvs", dst("cell"),
                                 "--rays", b.chain_rays, "--residual", b.chain_residual,
                                 "--patch-size", b.chain_patch], "1.patch")
        self.stage("coarsen", ["--poly", src("poly"), dst("1.patch")], "0.patch")
        self.stage("mkdisplay", [dst("0.patch"), dst("1.patch"), dst("partition"),
                                 dst("cell"), src("template")], "display")

    def seconds(self, prog: str) -> float:
        return next(r[2] for r in self.timings if r[0] == prog)


def visibility_section(ch: Chain, model, out: str, rows: list[dict]) -> str:
    """The budget curve on the chain's partition; the conservative PVS is the
    chain's own .cell, timed as a program. The rows are appended to `rows`."""
    pf, scf, _ = model
    b = ch.budget
    # The path's frames scored at check_fps: enough to follow the walk
    walk = dataclasses.replace(path.read(ch.src("path")), fps=b.check_fps) \
        if os.path.exists(ch.src("path")) else None
    rows += visibility.budget_curve(partition.read(ch.dst("partition")), pf,
                                    cells.opaque_mask(pf, scf, ""), walk, b.budgets, b.points,
                                    b.size, ch.msgs,
                                    (cell.read(ch.dst("cell")), ch.seconds("cells")))
    return included(visibility.write(ch.name, rows, out), f"visibility_{ch.name}", out) + (
        f"\nPixels scored from {b.points} points per cell ({b.size}x{b.size} per cube "
        f"face) and from the path's frames at {b.check_fps:g} frames per second.\n")


def radiosity_section(ch: Chain, model, out: str, seed: int) -> str:
    """Residual against shots and error against time, on this model."""
    b = ch.budget
    cf = model[2]
    if not any(cf.emitters_of(c.id) for c in cf.circuits):
        return (f"The model has {len(cf.circuits)} circuits and no emitters: there is "
                "no light to solve, and radiosity writes zeros without casting a ray.\n")
    text = radiosity.residual_against_shots(model, ch.name, b.patch_sizes[0], b.rays[0],
                                            b.floor, seed, out)
    text = included(text, "radiosity_residual", out)
    error = radiosity.error_against_time(model, ch.name, b.patch_sizes, b.rays, b.patches,
                                         b.spp, seed, out)
    return text + "\n" + included(error, "radiosity_error", out)


def images(ch: Chain, frame: int, out: str) -> str:
    """One refined frame and the map view, drawn by the render program."""
    seconds, _ = timed(stage_argv("render", ch.dst("display"), ch.src("path"),
                                  "--frames", f"{frame}:{frame + 1}", "--size", "480x360",
                                  "-o", os.path.join(out, "frame.%04d.png"),
                                  "--map", os.path.join(out, "map.png")), os.devnull)
    name = f"frame.{frame:04d}.png"
    return (f"Frame {frame} of the path (the end of its first stop: refined and "
            f"anti-aliased; the render program in {seconds:.1f} s) and the map view.\n\n"
            f"![frame]({name}) ![map](map.png)\n")


def rendering_section(ch: Chain, df: display.DisplayFile, walk: path.Path | None,
                      out: str) -> str:
    b = ch.budget
    if walk is None:
        return f"No viewer path ({ch.src('path')}): no frames drawn.\n"
    frame = render.stop_frame(df, walk)
    return (images(ch, frame, out) + "\n#### Anti-aliasing\n\n" +
            render.antialiasing(df, walk, frame, b.aa, b.aa_ref, out) +
            "\n#### Frame time with and without the PVS\n\n" +
            render.pvs_section(df, walk, b.frames_every))


def effects_section(ch: Chain, model, vis_rows: list[dict], df: display.DisplayFile,
                    walk: path.Path | None) -> str:
    """Which effects the scene called for and which it skipped, with the time saved."""
    pf, scf, cf = model
    rows = []
    # Visibility: sealed cells cast no rays
    sampled = [r for r in vis_rows if r["method"] == "sampling"][-1]
    sealed, n_cells = sampled["sealed"], sampled["cells"]
    per_cell = sampled["seconds"] / max(n_cells - sealed, 1)
    rows.append(["visibility sampling", f"{n_cells - sealed} cells with portals",
                 f"{sealed} sealed cells: no rays", sealed * per_cell])
    # Radiosity: circuits without emitters are not solved
    lit = [c for c in cf.circuits if cf.emitters_of(c.id)]
    dark = len(cf.circuits) - len(lit)
    per_circuit = ch.seconds("radiosity") / max(len(lit), 1)
    rows.append(["radiosity", f"{len(lit)} circuits with emitters",
                 f"{dark} circuits without: no solution", dark * per_circuit])
    # Emitter kinds: spot and photometric code only where a fixture needs it
    kinds = sorted({e.type for e in cf.emitters})
    photometric = sum(1 for e in cf.emitters if e.distribution.get("kind") == "ies")
    spots = sum(1 for e in cf.emitters if e.type == "spot")
    rows.append(["emitters", "kinds: " + ", ".join(kinds or ["none"]),
                 ("no spotlight code" if not spots else f"{spots} spotlights shot") + "; " +
                 ("no photometric code" if not photometric else f"{photometric} IES fixtures"),
                 "-"])
    # Rendering: refinement only where the path stops
    if walk is None:
        rows.append(["rendering", "no viewer path", "frames not drawn", "-"])
        return table(["stage", "called for", "skipped", "time saved (s, estimated)"], rows)
    states = refine.schedule(walk, walk.frames(), df.circuits)
    moving = sum(1 for s in states if not s.stopped)
    coarse_ms, patch_ms = render.patch_frame_ms(df, walk)
    rows.append(["rendering", f"{len(states) - moving} frames at stops refined",
                 f"{moving} moving frames stay coarse ({coarse_ms:.1f} ms against "
                 f"{patch_ms:.1f} ms at the patch level)",
                 moving * max(patch_ms - coarse_ms, 0.0) / 1000])
    text = table(["stage", "called for", "skipped", "time saved (s, estimated)"], rows)
    return text + ("\nTime saved is the measured cost of one unit of the work (a sampled "
                   "cell with portals, one solved circuit's share of the radiosity run, "
                   "one patch-level frame less a coarse one) times the units skipped.\n")


def hard_cases_section(ch: Chain, model, seed: int) -> str:
    """The hard cases on the chain's partition, at the chain's patch size."""
    b = ch.budget
    return hardcases.hard_cases(model, partition.read(ch.dst("partition")), ch.partition_flags,
                                patches.parse_length(b.chain_patch, model[0].units),
                                b.hard_rays, b.hard_residual, 4 * max(b.shots), seed, ch.msgs)


def build_report(stem: str, out: str, quick: bool, peer: str | None, seed: int,
                 partition_flags: str, command: str, msgs: cli.Messages) -> str:
    """Run every measurement and write OUT/report.md (and its plots); returns its path.

    peer : the model of the Mitsuba comparison (None: the model itself)
    command : the command line the report says it was made by
    """
    os.makedirs(out, exist_ok=True)
    b = QUICK if quick else FULL
    ch = Chain(stem, out, b, partition_flags, msgs)
    t_start = time.perf_counter()
    ch.build()
    model = radiosity.load(stem)
    df = display.read(ch.dst("display"))
    walk = path.read(ch.src("path")) if os.path.exists(ch.src("path")) else None
    parts: dict[str, str] = {}
    spent: dict[str, float] = {"Build": time.perf_counter() - t_start}

    def section(title: str, work) -> None:
        t0 = time.perf_counter()
        parts[title] = work()
        spent[title] = spent.get(title, 0.0) + time.perf_counter() - t0

    parts["Build"] = (f"Model `{stem}` ({len(model[0].polygons)} polygons, units "
                      f"{model[0].units}, {len(model[2].circuits)} circuits); "
                      f"{'quick' if quick else 'full'} budgets; radiosity "
                      f"--rays {b.chain_rays} --residual {b.chain_residual} "
                      f"--patch-size {b.chain_patch}.\n\n"
                      + table(["stage", "output", "wall s", "peak MB"], ch.timings))

    def table_1() -> str:
        rows = table1.run_model(ch.src("poly"), ch.src("sc"), list(cell.METHODS),
                                b.table_samples, ch.partition_flags,
                                cli.Messages(msgs.prog, quiet=True))
        return (table1.markdown(rows) + f"\nSampling and hybrid with {b.table_samples} rays "
                "per cell; time and memory are those of partition plus cells, run as "
                "programs.\n")

    vis_rows: list[dict] = []
    section("Table 1", table_1)
    section("Visibility", lambda: visibility_section(ch, model, out, vis_rows))
    section("Radiosity", lambda: radiosity_section(ch, model, out, seed))
    section("Display", lambda: display_measure.section(df, 16, seed))
    section("Rendering", lambda: rendering_section(ch, df, walk, out))
    section("Effects called for and skipped",
            lambda: effects_section(ch, model, vis_rows, df, walk))
    section("Numerical hard cases", lambda: hard_cases_section(ch, model, seed))
    section("Radiosity against Mitsuba 3 at equal error",
            lambda: radiosity.peer_at_equal_error(peer or stem, out, b.chain_patch, b.rays,
                                                  b.peer_patches, b.peer_spp, b.peer_ref_spp,
                                                  seed))
    lines = [f"# What accuracy costs in time: {ch.name}", "",
             f"Measured in one run on this machine ({os.cpu_count()} cores) in "
             f"{time.perf_counter() - t_start:.0f} s by `{command}`.", ""]
    for title in SECTIONS:
        lines += [f"## {title}", "", parts[title].rstrip("\n"), ""]
    lines += ["## Time per section", "", table(["section", "wall s"], list(spent.items()))]
    target = os.path.join(out, "report.md")
    with open(target, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return target
