"""Greg Ward's 1990 test room: its reference, and every renderer's error at its points.

The room (samples/wardroom/generate.py) is a closed grey box lit by one
small source; its lighting is measured at 30 points on the ceiling and the
floor (wardroom.points). Three renderers light it:

- ours: the radiosity program's .1.patch, read at each point as the
  display shows it (`values_at`: the vertex colours interpolated over the
  patch that holds the point) and as the patch itself holds it;
- Radiance: rtrace -I at the points (walklib/lighting/radiance_scene.py);
- Mitsuba 3: the reference itself, made here (`make_reference`) at enough
  samples that its noise, measured from two independent halves, is well
  under the errors it judges, and kept with the sample as
  samples/wardroom/reference.jsonl.

Errors are of irradiance, relative to the reference at each point: the
maximum and the RMS over the points (`point_errors`).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from formats import jsonl, patch, poly, sc
from walklib import cli
from walklib.lighting import patches, reference
from walklib.measure import radiosity as measure_radiosity
from walklib.measure import timing

TABLE = "wardroom-reference"


def load(stem: str):
    """(poly, sc, circuit) of the model STEM and its measuring points (STEM.points)."""
    model = measure_radiosity.load(stem)
    with open(stem + ".points", "rb") as f:
        sites = reference.read_points(f.read(), stem + ".points")
    return model, sites


def make_reference(stem: str, spp: int, seed: int, jobs: int, command: str) -> bytes:
    """The reference table of STEM's points: Mitsuba's irradiance in two halves.

    spp : samples per point in all (each half spp / 2); jobs 2 measures the
    halves at once. The header records how it was made (command, spp,
    seed, the inputs' digests) and its noise: per point the standard error
    of the mean of the halves estimated as |A - B| / 2, relative to the
    value, as an RMS and a maximum over the points, beside the largest
    relative standard error that the per-sample variance gives.
    """
    model, sites = load(stem)
    pf, scf, cf = model
    cid = next(c.id for c in cf.circuits if cf.emitters_of(c.id))
    first, second, wall = measure_radiosity.reference_halves(model, sites, cid, spp, seed, jobs)
    a, b = (np.array([r["irradiance"] for r in h]) for h in (first, second))
    value = 0.5 * (a + b)
    # The mean of two halves has the standard error of either over sqrt 2
    stderr = np.sqrt(np.array([r["irradiance_stderr"] for r in first]) ** 2 +
                     np.array([r["irradiance_stderr"] for r in second]) ** 2) / 2.0
    halves = np.abs(a - b).max(axis=1) / 2.0 / value.max(axis=1)
    import mitsuba
    inputs = [cli.read_input(stem + ext) for ext in (".poly", ".sc", ".circuit", ".points")]
    header = {"table": TABLE, "units": pf.units,
              "meters_per_unit": jsonl.UNITS_M.get(pf.units, 1.0),
              "inputs": [i.provenance() for i in inputs],
              "renderer": {"name": "mitsuba", "version": mitsuba.__version__,
                           "variant": "scalar_rgb", "integrator": "path", "max_depth": -1,
                           "estimator": "next-event estimation plus cosine-weighted paths "
                                        "(walklib/lighting/mitsuba_scene.py)"},
              "command": command, "spp": int(2 * max(2, spp // 2)), "halves": 2,
              "seed": seed, "half_seeds": [seed, seed + 7919],
              "circuit": cf.circuits[cid].name, "wall_s": round(wall, 1),
              "noise": {"halves_rms": float(np.sqrt(np.mean(halves ** 2))),
                        "halves_max": float(halves.max()),
                        "stderr_max": float((stderr / value).max())}}
    records = [{"point": i, "position": s.position, "normal": s.normal,
                "irradiance": value[i], "irradiance_stderr": stderr[i],
                "halves": [a[i], b[i]]} for i, s in enumerate(sites)]
    return jsonl.dumps(header, records)


@dataclass
class Reference:
    """A reference table read back.

    sites : the measuring points; irradiance, stderr : (m, 3) float, lx
    header : the table's header (how it was made, its noise)
    """

    sites: list
    irradiance: np.ndarray
    stderr: np.ndarray
    header: dict


def read_reference(path: str) -> Reference:
    """The reference table at PATH (a `wardroom-reference` table)."""
    import orjson
    with open(path, "rb") as f:
        lines = [orjson.loads(x) for x in f.read().splitlines() if x.strip()]
    if not lines or lines[0].get("table") != TABLE:
        raise cli.StageError(f"{path}: not a {TABLE} table")
    rows = lines[1:]
    sites = [reference.Site(np.array(r["position"], float), np.array(r["normal"], float))
             for r in rows]
    return Reference(sites, np.array([r["irradiance"] for r in rows], float),
                     np.array([r["irradiance_stderr"] for r in rows], float), lines[0])


def _locate(p2: np.ndarray, q: np.ndarray) -> tuple[float, float] | None:
    """Where 2D point p2 lies in the quad or triangle q ((4, 2), a triangle repeating its
    last corner): (u, v) of the bilinear map q0 (1-u)(1-v) + q1 u (1-v) + q2 u v + q3 (1-u) v,
    or None outside it. Newton's method from the centre."""
    u = v = 0.5
    for _ in range(30):
        f = (q[0] * (1 - u) * (1 - v) + q[1] * u * (1 - v) + q[2] * u * v + q[3] * (1 - u) * v
             - p2)
        du = -q[0] * (1 - v) + q[1] * (1 - v) + q[2] * v - q[3] * v
        dv = -q[0] * (1 - u) - q[1] * u + q[2] * u + q[3] * (1 - u)
        jac = np.column_stack([du, dv])
        if abs(np.linalg.det(jac)) < 1e-300:
            break
        step = np.linalg.solve(jac, f)
        u, v = u - step[0], v - step[1]
        if np.abs(step).max() < 1e-13:
            break
    tol = 1e-9
    if -tol <= u <= 1 + tol and -tol <= v <= 1 + tol:
        return min(max(u, 0.0), 1.0), min(max(v, 0.0), 1.0)
    return None


def values_at(pfile: patch.PatchFile, pf: poly.PolyFile, scf: sc.ScFile, sites: list,
              circuit: int | None = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Our radiosity at free points: (display (m, 3), patch (m, 3)) lm/m^2, and the
    reflectance (m, 3) of the side under each point; circuit None gives every
    circuit's, (m, k, 3).

    Each point is found on the polygon whose plane holds it (within 1e-6 of
    the model's size) and faces its normal, in the patch that holds it:
    `display` is the patch's vertex colours interpolated bilinearly (a
    triangle as a quad with its last corner twice), what the refined
    display shows; `patch` is the patch's own value.
    """
    by_id = {p.id: p for p in pf.polygons}
    surfaces = scf.by_name()
    size = float(np.linalg.norm(np.ptp(pf.all_vertices(), axis=0))) or 1.0
    shape = (len(sites), len(pfile.circuits), 3) if circuit is None else (len(sites), 3)
    pick = slice(None) if circuit is None else circuit
    display, own = np.full(shape, np.nan), np.full(shape, np.nan)
    rho = np.zeros((len(sites), 3))
    for i, s in enumerate(sites):
        for rec in pfile.polygons:
            polygon = by_id[rec.polygon]
            facing = float(polygon.normal @ s.normal)
            if abs(abs(facing) - 1.0) > 1e-6:
                continue
            if abs(float(polygon.normal @ (s.position - polygon.vertices[0]))) > 1e-6 * size:
                continue
            side = "front" if facing > 0 else "back"
            # Project on the plane's two largest axes
            axes = np.argsort(-np.abs(polygon.normal))[1:]
            p2 = s.position[axes]
            flat = rec.vertices[:, axes]
            slack = 1e-9 * size
            for k, ids in enumerate(rec.patches):
                corners = list(ids) + [ids[-1]] * (4 - len(ids))
                q = flat[corners]
                if (p2 < q.min(axis=0) - slack).any() or (p2 > q.max(axis=0) + slack).any():
                    continue
                uv = _locate(p2, q)
                if uv is None:
                    continue
                u, v = uv
                w = np.array([(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v])
                colours = rec.vertex_colors[side][corners][:, pick]
                display[i] = np.tensordot(w, colours, 1)
                own[i] = rec.radiosity[side][k, pick]
                surface = surfaces[polygon.surface]
                rho[i] = surface.reflectance if side == "front" else surface.back_reflectance
                break
            if np.isfinite(display[i].flat[0]):
                break
        if not np.isfinite(display[i].flat[0]):
            raise cli.StageError(f"point {i} at {s.position.tolist()}: on no patch")
    return display, own, rho


def point_errors(values: np.ndarray, ref: np.ndarray) -> dict:
    """Relative errors of (m, 3) values against the (m, 3) reference: per point (the
    largest over the channels), their maximum and RMS."""
    per_point = np.max(np.abs(values - ref) / ref, axis=1)
    return {"per_point": per_point, "max": float(per_point.max()),
            "rms": float(math.sqrt(np.mean(per_point ** 2)))}


def reference_path(stem: str) -> str:
    """Where the sample keeps the reference of model STEM: reference.jsonl beside it."""
    return os.path.join(os.path.dirname(stem), "reference.jsonl")


def grid_sites(model, size_m: float) -> list:
    """Sites at the centres of a size_m grid on the front of every polygon that is not
    an emitter: the whole room, as a renderer that lights every surface sees it."""
    pf, scf, cf = model
    size = size_m / jsonl.UNITS_M.get(pf.units, 1.0)
    emitting = {i for e in cf.emitters for i in (e.polygons or [])}
    diced = patches.dice_model(pf, size)
    sites = []
    for p, d in zip(pf.polygons, diced):
        if p.id in emitting:
            continue
        for ids in d.patches:
            sites.append(reference.Site(d.vertices[ids].mean(axis=0), np.asarray(p.normal)))
    return sites


def ours(stem: str, ref: Reference, accuracy: str, seed: int, out: str) -> dict:
    """The radiosity program at one preset, timed as a command, read at the points.

    Returns wall and CPU seconds, peak MB, the errors at the points (display:
    the vertex colours interpolated; patch: the patch's own value) and the
    run's own error estimate (solver.error)."""
    pf, scf, _ = measure_radiosity.load(stem)
    path = os.path.join(out, f"ward.{accuracy}.{seed}.1.patch")
    argv = timing.stage_argv("radiosity", stem + ".poly", stem + ".sc", stem + ".circuit",
                             "--accuracy", accuracy, "--seed", str(seed), "-o", path)
    done = timing.run(argv)
    if done.status != 0:
        raise cli.StageError(f"radiosity --accuracy {accuracy} failed: {done.stderr.strip()}")
    pfile = patch.read(path)
    display, own, rho = values_at(pfile, pf, scf, ref.sites)
    shown = point_errors(display / rho, ref.irradiance)
    flat = point_errors(own / rho, ref.irradiance)
    err = (pfile.solver or {}).get("error", {})
    return {"renderer": "radiosity (ours)", "setting": f"--accuracy {accuracy}",
            "seconds": done.seconds, "cpu": done.cpu_seconds, "mb": done.megabytes,
            "max": shown["max"], "rms": shown["rms"], "patch_max": flat["max"],
            "patch_rms": flat["rms"], "estimate_rms": err.get("all_rms", math.nan),
            "estimate_p95": err.get("all_p95", math.nan),
            "patches": sum(len(r.patches) for r in pfile.polygons)}


def radiance(model, ref: Reference, options: str, grid: list) -> dict:
    """rtrace -I with `options` at the whole room's grid, then at the points, in one run:
    its wall time and the errors at the points."""
    from walklib.lighting import radiance_scene
    pf, scf, cf = model
    cid = next(c.id for c in cf.circuits if cf.emitters_of(c.id))
    scene = radiance_scene.RadianceScene(pf, scf, cf, cid)
    sites = grid + ref.sites
    values, seconds, cpu = scene.irradiance(np.array([s.position for s in sites]),
                                            np.array([s.normal for s in sites]),
                                            options.split())
    e = point_errors(values[len(grid):], ref.irradiance)
    cache = "-aa 0 " not in options + " "
    return {"renderer": "Radiance 6 rtrace -I" + (", irradiance cache" if cache else
                                                   ", Monte Carlo"),
            "setting": options, "seconds": seconds,
            "cpu": cpu, "max": e["max"], "rms": e["rms"]}


def mitsuba(model, ref: Reference, spp: int, seed: int, grid_points: int) -> dict:
    """Mitsuba 3 (the reference's estimator) at spp samples a point, at the points only;
    its time also scaled to the whole room's grid of grid_points points."""
    pf, scf, cf = model
    cid = next(c.id for c in cf.circuits if cf.emitters_of(c.id))
    t0, cpu0 = time.perf_counter(), time.process_time()
    records, _ = reference.measure(pf, scf, cf, ref.sites, [cid], spp, seed, -1, "scalar_rgb",
                                   cli.Messages("ward", quiet=True))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    e = point_errors(np.array([r["irradiance"] for r in records]), ref.irradiance)
    scale = grid_points / len(ref.sites)
    return {"renderer": "Mitsuba 3 (scalar_rgb)", "setting": f"{spp} spp",
            "seconds": seconds * scale, "cpu": cpu * scale, "max": e["max"], "rms": e["rms"]}


def bench(stem: str, out: str, presets: list[str], radiance_settings: list[str],
          mitsuba_spp: list[int], grid_m: float, seed: int) -> str:
    """OUT/ward.md and ward.png: ours at each preset, Radiance at each setting and
    Mitsuba at each sample count, error against time at the same points, in one run;
    returns the Markdown.

    Our time is the radiosity command's (start-up included) for the whole room;
    Radiance's is rtrace's for the whole room's grid (grid_m) and then the points;
    Mitsuba's, measured at the points, is scaled to that grid.
    """
    from matplotlib.figure import Figure
    from walklib.measure.output import save, table
    ref = read_reference(reference_path(stem))
    model = measure_radiosity.load(stem)
    grid = grid_sites(model, grid_m) if radiance_settings or mitsuba_spp else []
    rows = [ours(stem, ref, p, seed, out) for p in presets]
    rows += [radiance(model, ref, o, grid) for o in radiance_settings]
    rows += [mitsuba(model, ref, n, seed + 104729, len(grid)) for n in mitsuba_spp]
    noise = ref.header.get("noise", {})
    text = (f"# Greg Ward's test room: error against time ({len(ref.sites)} points on the "
            "ceiling and the floor)\n\n"
            f"Reference: Mitsuba 3 at {ref.header.get('spp')} samples a point "
            f"(samples/wardroom/reference.jsonl), its noise {noise.get('halves_rms', 0):.2%} "
            f"RMS and {noise.get('halves_max', 0):.2%} at most, measured from two "
            "independent halves. Errors are of irradiance relative to the reference at each "
            "point, the maximum and the RMS over the points. Ours: the display's value "
            "(vertex colours interpolated over the patch holding the point), the patch's own "
            "value beside it, and the run's own estimate of its error (RMS and 95th "
            "percentile over the whole model's patches); its time is the radiosity "
            "command's for the whole room (wall and CPU time: the plot shows CPU time, which "
            "other work on a shared machine disturbs less). Radiance: rtrace -I over the "
            f"room's {len(grid)}-point "
            f"grid ({grid_m:g} m), then the points, in one run. Mitsuba: measured at the "
            "points, its time scaled to the same grid.\n\n")
    head = ["renderer", "setting", "wall s", "max error", "rms error", "patch max",
            "patch rms", "estimated rms", "estimated p95", "cpu s", "peak MB"]
    body = []
    for r in rows:
        body.append([r["renderer"], r["setting"], r["seconds"], r["max"], r["rms"],
                     r.get("patch_max", "-"), r.get("patch_rms", "-"),
                     r.get("estimate_rms", "-"), r.get("estimate_p95", "-"),
                     r.get("cpu", "-"), r.get("mb", "-")])
    text += table(head, body)
    fig = Figure(figsize=(11, 4.5))
    ax, trust = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    for name, marker in (("radiosity (ours)", "o-"),
                         ("Radiance 6 rtrace -I, irradiance cache", "s-"),
                         ("Radiance 6 rtrace -I, Monte Carlo", "D-"),
                         ("Mitsuba 3 (scalar_rgb)", "^-")):
        mine = [r for r in rows if r["renderer"] == name]
        if mine:
            ax.loglog([r["cpu"] for r in mine], [max(r["max"], 1e-4) for r in mine],
                      marker, label=f"{name}: max")
            ax.loglog([r["cpu"] for r in mine], [max(r["rms"], 1e-4) for r in mine],
                      marker.replace("-", ":"), label=f"{name}: rms", alpha=0.6)
    ax.axhline(0.02, color="grey", lw=0.8, ls="--")
    ax.axhline(max(noise.get("halves_rms", 0), 1e-4), color="grey", lw=0.8, ls=":",
               label="reference noise")
    ax.set_xlabel("CPU time (s), whole room")
    ax.set_ylabel("relative error at the points")
    ax.legend(fontsize=7)
    # Can the estimate be trusted? Ours: the run's own estimate against what it made
    estimated = [r for r in rows if r["renderer"] == "radiosity (ours)"
                 and math.isfinite(r.get("estimate_rms", math.nan))]
    for r in estimated:
        for measured, marker, label in ((r["patch_rms"], "o", "patch values"),
                                        (r["rms"], "s", "display values")):
            trust.loglog(measured, r["estimate_rms"], marker, color="C0" if marker == "o"
                         else "C1", label=label if r is estimated[0] else None)
        trust.annotate(r["setting"], (r["patch_rms"], r["estimate_rms"]), fontsize=7,
                       xytext=(4, 2), textcoords="offset points")
    if estimated:
        lo = min(min(r["patch_rms"], r["rms"], r["estimate_rms"]) for r in estimated) / 2
        hi = max(max(r["patch_rms"], r["rms"], r["estimate_rms"]) for r in estimated) * 2
        trust.loglog([lo, hi], [lo, hi], color="grey", lw=0.8, ls="--", label="estimate = error")
        trust.legend(fontsize=7)
    trust.set_xlabel("measured RMS error at the points (against the reference)")
    trust.set_ylabel("the run's own estimated RMS error")
    trust.set_title("radiosity's error estimate against its error", fontsize=9)
    save(out, "ward", text + "\n![ward](ward.png)\n", fig)
    return text
