"""The radiosity of a model, one solution per light circuit, as a .1.patch file.

`radiosity` is the paper's lighting step end to end: every polygon diced
into patches (walklib/lighting/dice.py, cut first along its lines of
contact), the patches' areas and reflectances and the circuits' emitters
gathered for the solver, the circuits shot at once by progressive
refinement (walklib/lighting/shoot.py), and the patch values resampled to
vertex colours and packaged per polygon. `merge` joins .1.patch files
solved for disjoint circuits of one model (the system is linear, so
circuits solve apart) into the file one run of them all writes.
`check_memory` is the guard that runs first: the patches and the memory
a run would need, estimated from the polygons alone, against a budget.
"""
from __future__ import annotations

import math
import multiprocessing
import re
import time

import numpy as np

from formats import circuit, jsonl, patch, poly, sc
from walklib import cli
from walklib.dxf.units import MAX_HEIGHT
from walklib.geom.polygon import polygon_areas
from walklib.lighting import (daylight, dice, emitters, estimate, gather, refine,
                              resample, shoot)
from walklib.lighting.accuracy import capped_size
from walklib.lighting.shoot import luminance_per_circuit


def parse_length(text: str, units: str) -> float:
    """A patch size (--patch-size) in model units: '21in', '0.5m', or a bare number."""
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*([a-z]*)\s*", str(text))
    try:
        value = float(m.group(1)) if m else math.nan
    except ValueError:
        value = math.nan
    unit = m.group(2) if m else ""
    if not math.isfinite(value) or value <= 0 or (unit and unit not in jsonl.UNITS_M):
        raise cli.StageError(f"--patch-size {text!r}: expected a positive length such as "
                             "21in, 0.5m or 2 (model units)", cli.EXIT_USAGE)
    if not unit:
        return value
    return value * jsonl.UNITS_M[unit] / jsonl.UNITS_M.get(units, 1.0)


def select_circuits(cf: circuit.CircuitFile, names: str | None,
                    id_range: str | None) -> list[circuit.Circuit]:
    """The circuits of this shard (all by default), in id order."""
    chosen = list(cf.circuits)
    if names:
        wanted = [n.strip() for n in names.split(",") if n.strip()]
        known = {c.name for c in cf.circuits}
        unknown = [n for n in wanted if n not in known]
        if unknown:
            raise cli.StageError(f"--circuits: no circuit named {', '.join(unknown)} "
                                 "in the .circuit", cli.EXIT_USAGE)
        chosen = [c for c in chosen if c.name in wanted]
    if id_range:
        m = re.fullmatch(r"(\d*):(\d*)", id_range)
        if not m:
            raise cli.StageError(f"--circuit-range {id_range!r}: expected A:B", cli.EXIT_USAGE)
        lo = int(m.group(1) or 0)
        hi = int(m.group(2) or len(cf.circuits))
        chosen = [c for c in chosen if lo <= c.id < hi]
    return chosen


# Peak memory of a run (bytes): a fixed part (the interpreter, numba, Embree, the
# rays of a round, the gathering's batches) and, per patch, its geometry and
# solver arrays and, per patch and circuit, its radiosities in both halves,
# unshot power, gathered and written colours. An upper bound fitted to the
# peak resident size (/usr/bin/time) of 5 runs of the samples at the default
# --accuracy (13,000 to 38,000 patches, 1 to 13 circuits): 0 to 40% over each.
MEMORY_FIXED = 600e6
MEMORY_PER_PATCH = 1000.0
MEMORY_PER_PATCH_CIRCUIT = 1200.0


def polygon_measures(pf: poly.PolyFile) -> tuple[np.ndarray, np.ndarray]:
    """(n,) areas and (n,) perimeters of the polygons, in model units."""
    vertices = [p.vertices for p in pf.polygons]
    if not vertices:
        return np.zeros(0), np.zeros(0)
    flat = np.concatenate(vertices)
    counts = np.array([len(v) for v in vertices])
    starts = np.cumsum(counts) - counts
    following = np.arange(len(flat)) + 1
    following[starts + counts - 1] = starts
    perimeter = np.add.reduceat(np.linalg.norm(flat[following] - flat, axis=1), starts)
    return polygon_areas(vertices), perimeter


def graded_area(area: np.ndarray, perimeter: np.ndarray, grade: float) -> np.ndarray:
    """(n,) what each polygon's area counts for in the patch estimate at a --grade.

    Grading halves the rows and columns of cells within `grade` of a
    polygon's edge: a band about grade x perimeter in area diced four times
    as finely, at most the whole polygon: area + min(grade perimeter, 3 area).
    """
    return area + np.minimum(grade * perimeter, 3.0 * area)


def patch_estimate(area: np.ndarray, perimeter: np.ndarray, size: float,
                   grade: float = 0.0) -> float:
    """The patches polygons of these areas and perimeters dice into at patch size `size`.

    Each polygon: area / size^2 (the grid's whole cells; its graded_area
    where the cells near its edges are halved) + perimeter / (2 size) (the
    cells its boundary cuts, clipped into pieces) + 1 (every polygon gives
    at least one patch). Contact lines split a little more. On the samples
    the sum is within 15% of the patches diced, 10% with grading. It takes
    no dicing, so it is cheap whatever the answer.
    """
    return float(np.sum(graded_area(area, perimeter, grade)) / size ** 2
                 + np.sum(perimeter) / (2.0 * size) + len(area))


def memory_estimate(patches: float, circuits: int) -> float:
    """The peak bytes of a run with this many patches and circuits (the fitted model)."""
    return MEMORY_FIXED + patches * (MEMORY_PER_PATCH + MEMORY_PER_PATCH_CIRCUIT * circuits)


def check_memory(pf: poly.PolyFile, size: float, circuits: int, budget: int,
                 size_text: str, grade: float = 0.0) -> tuple[float, float]:
    """(patches, bytes) the run would need; over `budget` bytes, a StageError.

    Its one line names the estimate, the likely cause (a model over
    MAX_HEIGHT tall: units read wrongly, such as millimetres as metres;
    else the patch size for the model's surface) and the options that
    fix it: the patch size that would fit (accuracy.capped_size, the
    estimate solved for the size), --max-memory, and --circuits (the
    memory per patch grows with the circuits of one run).
    """
    area, perimeter = polygon_measures(pf)
    patches = patch_estimate(area, perimeter, size, grade)
    need = memory_estimate(patches, circuits)
    if need <= budget:
        return patches, need
    metres = jsonl.UNITS_M.get(pf.units, 1.0)
    tall = float(np.ptp(np.concatenate([p.vertices[:, 2] for p in pf.polygons]))) * metres
    if tall > MAX_HEIGHT:
        cause = (f"the model is {tall:.4g} m tall: are its units right? "
                 f"(it is in {pf.units}; dxf2poly --units sets them)")
    else:
        cause = f"{area.sum() * metres ** 2:.4g} m^2 of surface in patches of {size * metres:.3g} m"
    room = (budget - MEMORY_FIXED) / (MEMORY_PER_PATCH + MEMORY_PER_PATCH_CIRCUIT * circuits)
    if room > len(area) and area.sum() > 0:
        fits = capped_size(graded_area(area, perimeter, grade), perimeter, size, room)
        fix = f"--patch-size {_round_up(fits * metres):g}m or more would fit"
    else:
        fix = "no --patch-size fits"
    raise cli.StageError(
        f"about {patches:.3g} patches at --patch-size {size_text} ({circuits} circuits) "
        f"would need about {need / 2 ** 30:.3g} GiB, over the budget of "
        f"{budget / 2 ** 30:.3g} GiB: {cause}; {fix}, or raise --max-memory, or solve "
        "fewer circuits a run (--circuits)")


def _round_up(x: float) -> float:
    """x rounded up to two significant digits."""
    step = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / step - 1e-9) * step


# What the dicing workers of --jobs share (set before they are forked)
_DICING: dict = {}


def _dice_range(bounds: tuple[int, int]) -> list[dice.Diced]:
    """The patches of polygons bounds[0] <= i < bounds[1] of the shared model."""
    polygons, size, cuts = _DICING["polygons"], _DICING["size"], _DICING["cuts"]
    return [dice.dice_polygon(polygons[i].vertices, polygons[i].normal, size, cuts[i],
                              _DICING["grade"]) for i in range(*bounds)]


def dice_model(pf: poly.PolyFile, size: float, jobs: int = 1,
               msgs: cli.Messages | None = None, grade: float = 0.0) -> list[dice.Diced]:
    """Every polygon's patches, cut first along its lines of contact (grade: the
    cells within that distance of a polygon's edge halved, dice.dice_polygon).

    jobs > 1 dices runs of polygons in that many forked processes; the
    patches are the same whatever the number.
    """
    msgs = msgs or cli.Messages("radiosity", quiet=True)
    cuts = dice.contact_segments([p.vertices for p in pf.polygons],
                                 [p.normal for p in pf.polygons])
    n = len(pf.polygons)
    step = max(1, min(256, -(-n // max(1, 8 * jobs))))
    runs = [(a, min(n, a + step)) for a in range(0, n, step)]
    _DICING.update(polygons=pf.polygons, size=size, cuts=cuts, grade=grade)
    try:
        if jobs > 1 and len(runs) > 1:
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                parts = list(msgs.progress(pool.imap(_dice_range, runs), len(runs), "dicing"))
        else:
            parts = [_dice_range(r) for r in msgs.progress(runs, len(runs), "dicing")]
    finally:
        _DICING.clear()
    return [d for part in parts for d in part]


def build_patches(pf: poly.PolyFile, scf: sc.ScFile, diced: list[dice.Diced]):
    """The solver's flat patches and, per patch, its polygon's index.

    Returns (shoot.Patches, owner (n,) int).
    """
    surfaces = scf.by_name()
    m2_per_unit2 = jsonl.UNITS_M.get(pf.units, 1.0) ** 2
    corners, owner, rho, tau = [], [], [], []
    for index, (p, d) in enumerate(zip(pf.polygons, diced)):
        s = surfaces.get(p.surface)
        if s is None:
            raise cli.StageError(f"polygon {p.id}: surface {p.surface!r} is not in the .sc "
                                 f"({(p.source or {}).get('type', '?')} "
                                 f"{(p.source or {}).get('handle', '?')})")
        if all(len(ids) == 4 for ids in d.patches):
            at = np.asarray(d.patches, dtype=np.int64).reshape(-1, 4)
        else:
            at = np.array([ids + [ids[-1]] * (4 - len(ids)) for ids in d.patches],
                          dtype=np.int64).reshape(-1, 4)
        corners.append(d.vertices[at])
        owner.append(np.full(len(d.patches), index))
        # The back of a one-sided surface takes no part in the lighting: black
        back = s.back_reflectance if s.two_sided else [0.0, 0.0, 0.0]
        rho.append(np.tile([s.reflectance, back], (len(d.patches), 1, 1)))
        tau.append(np.tile(s.transmittance, (len(d.patches), 1)))
    corners = np.concatenate(corners).reshape(-1, 4, 3) if corners else np.zeros((0, 4, 3))
    owner = np.concatenate(owner) if owner else np.zeros(0, np.int64)
    normals = np.array([p.normal for p in pf.polygons]).reshape(-1, 3)[owner]
    area = corner_areas(corners) * m2_per_unit2
    rho = np.concatenate(rho).transpose(1, 0, 2) if rho else np.zeros((2, 0, 3))
    tau = np.concatenate(tau) if tau else np.zeros((0, 3))
    return shoot.Patches(corners, normals, area, rho, tau), owner


def emission_of(pf: poly.PolyFile, cf: circuit.CircuitFile, chosen: list[circuit.Circuit],
                patches: shoot.Patches, owner: np.ndarray, rays: float, msgs, *,
                seed: int = 1, engine: str = "embree", stream: int = 0,
                area_only: bool = False):
    """The power each patch side emits and the point-like lights, per chosen circuit.

    An area emitter emits from the side of its polygons that the .circuit
    names (the front unless it says "side": "back"), shared by patch area.
    Daylight (sky and sun emitters) comes in as lights whose rays start
    outside their apertures (walklib/lighting/daylight.py), sampled with
    `seed`; stream > 0 samples the point-like emitters' directions
    independently of stream 0 (the second half of a two-half solution).
    area_only leaves out the point-like and daylight emitters (their lights: []).
    Returns (emission (2, n, k, 3) float lm, lights list of shoot.PointLight).
    """
    slot = {c.id: k for k, c in enumerate(chosen)}
    index_of = {p.id: i for i, p in enumerate(pf.polygons)}
    emission = np.zeros((2, len(patches), len(chosen), 3))
    point_like = []
    sunlit = []
    flux = np.zeros(len(chosen))
    for e in cf.emitters:
        if e.circuit not in slot:
            continue
        if e.type in daylight.KINDS:
            if not area_only:
                sunlit.append(e)
            continue
        if e.lumens <= 0 or (area_only and e.type != "area"):
            continue
        power = emitters.rgb_power(e.lumens, e.color)
        if e.type == "area":
            missing = [i for i in e.polygons or [] if i not in index_of]
            if missing:
                raise cli.StageError(f"emitter {e.id} ({e.fixture}): polygon {missing[0]} "
                                     "is not in the .poly")
            mine = np.isin(owner, [index_of[i] for i in e.polygons or []])
            total = patches.area[mine].sum()
            if total <= 0:
                msgs.count("area emitters without area (not simulated)")
                continue
            side = 1 if e.side == "back" else 0
            emission[side, mine, slot[e.circuit]] += (patches.area[mine] / total)[:, None] * power
        elif e.type in emitters.POINT_KINDS and e.position is not None:
            point_like.append((e, power))
        else:
            msgs.count(f"{e.type} emitters not simulated")
            continue
        flux[slot[e.circuit]] += e.lumens
    # Sample each point-like emitter with rays in proportion to its share
    rng = np.random.default_rng([0x5EED, stream] if stream else 0x5EED)
    meters_per_unit = jsonl.UNITS_M.get(pf.units, 1.0)
    lights = []
    for e, power in point_like:
        count = max(64, int(math.ceil(rays * e.lumens / flux[slot[e.circuit]])))
        dirs, weights = emitters.directions(e, count, rng)
        lights.append(shoot.PointLight(emitters.origins(e, count, meters_per_unit), dirs,
                                       weights, slot[e.circuit], power))
    if sunlit:
        lights += daylight_lights(sunlit, slot, index_of, patches, owner, rays, seed, engine,
                                  msgs)
    return emission, lights


def daylight_lights(sunlit: list[circuit.Emitter], slot: dict, index_of: dict,
                    patches: shoot.Patches, owner: np.ndarray, rays: float, seed: int,
                    engine: str, msgs) -> list[shoot.PointLight]:
    """The light of each sky and sun emitter through its aperture polygons, about
    `rays` probe rays each."""
    caster = shoot.Caster(patches, engine)
    lights = []
    for e in sunlit:
        missing = [i for i in e.polygons or [] if i not in index_of]
        if missing:
            raise cli.StageError(f"emitter {e.id} ({e.fixture}): aperture polygon "
                                 f"{missing[0]} is not in the .poly")
        apertures = np.flatnonzero(np.isin(owner, [index_of[i] for i in e.polygons or []]))
        rng = np.random.default_rng([seed, e.id])
        light, stats = daylight.aperture_light(e, slot[e.circuit], patches, apertures, rays,
                                               rng, caster, engine)
        msgs.info(f"{e.fixture}: {len(e.polygons or [])} apertures, {stats['probes']} probes, "
                  f"{stats['rays']} come in with {stats['lumens']:.6g} lm")
        if light is not None:
            lights.append(light)
    return lights


def corner_areas(corners: np.ndarray) -> np.ndarray:
    """(n,) areas of planar quads (n, 4, 3), a triangle repeating its last corner:
    half the cross product of the diagonals."""
    diagonals = np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
    return 0.5 * np.linalg.norm(diagonals, axis=1)


def radiosity(pf: poly.PolyFile, scf: sc.ScFile, cf: circuit.CircuitFile, *,
              patch_size: float, chosen: list[circuit.Circuit] | None = None,
              residual: float = 0.01, rays: float = 2e5, max_shots: int = 0,
              max_rays: int = 0, batch: float = 0.25, ambient: bool = False, seed: int = 1,
              engine: str = "embree", provenance: list | None = None, msgs=None,
              jobs: int = 1, gather_rays: int = 0, gather_direct: int = 64,
              grade: float = 0.0, halves: bool = False, refine_depth: int = 0,
              refine_tol: float = 0.02, reach=None):
    """Dice, shoot and package the solution: (patch.PatchFile, shoot.Solution).

    gather_rays > 0 gathers the last bounce at the vertices (walklib/lighting/gather.py)
    with that many indirect and gather_direct direct rays a vertex; 0 averages the
    patches round each vertex (walklib/lighting/resample.py). grade halves the
    cells within that distance (model units) of the polygons' edges
    (walklib/lighting/dice.py). halves solves twice
    with independent samples, half the rays each (seeds seed and seed + HALF_SEED),
    writes their mean and estimates its error (walklib/lighting/estimate.py):
    the header's solver.error and sol.stats["error"]. refine_depth > 0 (with
    gathering) splits the patches where the interpolated light misses the light
    gathered at their centres by more than refine_tol, up to that many times
    (walklib/lighting/refine.py). reach (walklib/lighting/reach.py: the
    cells' conservative PVSs) has each point's direct light weigh only the
    emitters its cell can see.
    """
    msgs = msgs or cli.Messages("radiosity", quiet=True)
    chosen = list(cf.circuits) if chosen is None else chosen
    t0 = time.perf_counter()
    diced = dice_model(pf, patch_size, jobs, msgs, grade)
    patches, owner = build_patches(pf, scf, diced)
    tr = time.perf_counter()
    # The mesh the display shows: the shot patches, split where the direct
    # light of every circuit's area emitters needs it (walklib/lighting/refine.py)
    if refine_depth > 0 and gather_rays > 0:
        every, _ = emission_of(pf, cf, list(cf.circuits), patches, owner, 0,
                               cli.Messages("radiosity", quiet=True), area_only=True)
        mesh = refine.refine(diced, patches, every, direct=gather_direct, tol=refine_tol,
                             depth=refine_depth, budget=max(4000, len(patches) // 10),
                             engine=engine, reach=reach, owner=owner)
        del every
    else:
        mesh = refine.identity(diced, patches)
    shown = mesh.diced
    refine_s = time.perf_counter() - tr
    parts = 2 if halves else 1
    bar = _Progress(msgs)
    t1 = time.perf_counter()
    solved = []
    gather_s = 0.0
    for half in range(parts):
        seed_h = seed + HALF_SEED * half
        emission, lights = emission_of(pf, cf, chosen, patches, owner, rays / parts, msgs,
                                       seed=seed_h, engine=engine, stream=half)
        if half == 0:
            lit = luminance_per_circuit(emission, lights)
            for k, c in enumerate(chosen):
                if lit[k] <= 0:
                    msgs.info(f"circuit {c.name} has no emitters here: not solved (zeros)")
        sol = shoot.solve(patches, emission, lights, rays_per_circuit=rays / parts,
                          residual=residual, max_shots=max_shots, max_rays=int(max_rays / parts),
                          batch=batch, seed=seed_h, engine=engine,
                          progress=lambda f, h=half: bar.update((h + f) / parts))
        values = sol.radiosity
        amb = ambient_term(patches, sol.radiosity, sol.unshot) if ambient else None
        if amb is not None:
            values = values + amb
        # Both sides resampled at once: (n, 2, k, 3) per patch
        colours = resample.resample_many([len(d.vertices) for d in shown],
                                         [d.patches for d in shown],
                                         values.transpose(1, 0, 2, 3)[mesh.parent], mesh.area)
        tg = time.perf_counter()
        if gather_rays > 0:
            sol.stats["gather"] = gather.gather_colours(
                colours, shown, patches, emission, lights, values,
                rays=max(1, gather_rays // parts), direct=max(1, gather_direct // parts),
                seed=seed_h, engine=engine, parent=mesh.parent, reach=reach, owner=owner)
        gather_s += time.perf_counter() - tg
        solved.append((sol, values, amb, colours))
    bar.close()
    t2 = time.perf_counter()
    if halves:
        # The halves' difference is all the estimate needs of them: the second
        # half goes once it is taken and the mean is made in the first's arrays
        noise = estimate.vertex_noise(solved[0][3], solved[1][3])
        sol, values, amb, colours = _mean_of_halves(solved)
        del solved
        sol.stats["error"] = estimate.estimate(
            shown, patches, emission, lights, values, amb, noise, colours,
            rays=gather_rays, direct=gather_direct, seed=seed, engine=engine,
            parent=mesh.parent, area=mesh.area, reach=reach, owner=owner)
        del noise
    if mesh.stats["tested"]:
        sol.stats["refine"] = mesh.stats
    t3 = time.perf_counter()
    sol.stats["emitted"] = lit
    sol.stats["reflected"] = reflected_per_circuit(patches, emission, sol)
    # Package the patches per polygon with their vertex colours
    starts = np.concatenate([[0], np.cumsum([len(d.patches) for d in shown])])
    records = []
    for i, (p, d) in enumerate(zip(pf.polygons, shown)):
        rows = mesh.parent[starts[i]:starts[i + 1]]
        sides = {"front": values[0, rows], "back": values[1, rows]}
        vc = {"front": colours[i][:, 0], "back": colours[i][:, 1]}
        records.append(patch.PatchPolygon(p.id, d.vertices, d.patches, sides, vc))
    records.sort(key=lambda r: r.polygon)
    solver = {"shots": sol.shots, "seed": seed,
              "residual": [float(r) for r in sol.residual],
              "rays": sol.rays, "rounds": sol.rounds, "ambient": bool(ambient)}
    if gather_rays > 0:
        solver.update(gather_rays=int(gather_rays), gather_direct=int(gather_direct))
    if grade > 0:
        solver["grade"] = float(grade)
    if halves:
        solver["error"] = error_header(sol.stats["error"])
    if refine_depth > 0 and gather_rays > 0:
        solver.update(refine=int(refine_depth), refine_tol=float(refine_tol))
    counts = {"patches": int(starts[-1]), "polygons": len(pf.polygons)}
    pfile = patch.PatchFile(pf.units, 1, [{"id": c.id, "name": c.name} for c in chosen],
                            patch_size, ["front", "back"], records, provenance or [],
                            solver, counts)
    # Wall time of each phase (for the summary; not written to the file)
    sol.stats["phase_s"] = {"dice": t1 - t0 - refine_s, "refine": refine_s,
                            "shoot": t2 - t1 - gather_s, "gather": gather_s,
                            "estimate": t3 - t2, "package": time.perf_counter() - t3}
    return pfile, sol


# The second half of a two-half solution is seeded this far from the first
HALF_SEED = 7919


def _mean_of_halves(solved: list[tuple]) -> tuple:
    """(solution, values, ambient, colours) of two halves: their means; the
    solution's shots, rays and rounds the sums of both, its history the first's.

    The means are made in place, in the first half's arrays (the same
    numbers as 0.5 * (a + b)), and the second half's are let go: `solved`
    is emptied.
    """
    (a, va, aa, ca), (b, vb, ab, cb) = solved
    solved.clear()
    done: set[int] = set()

    def mean(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # values may be the radiosity itself (no ambient): one array, averaged once
        if id(x) not in done:
            done.add(id(x))
            np.add(x, y, out=x)
            x *= 0.5
        return x

    sol = shoot.Solution(mean(a.radiosity, b.radiosity), mean(a.unshot, b.unshot),
                         0.5 * (a.residual + b.residual), a.shots + b.shots, a.rays + b.rays,
                         a.rounds + b.rounds, {"history": a.stats["history"]})
    if "gather" in a.stats:
        sol.stats["gather"] = {key: a.stats["gather"][key] + b.stats["gather"][key]
                               for key in a.stats["gather"]}
    amb = None if aa is None else mean(aa, ab)
    values = mean(va, vb)
    for x, y in zip(ca, cb):
        mean(x, y)
    return sol, values, amb, ca


def error_header(err: dict) -> dict:
    """The header's solver.error: the estimate's numbers, rounded to 4 digits."""
    def r(x):
        return float(f"{x:.4g}")
    return {"rms": [r(x) for x in err["rms"]], "p95": [r(x) for x in err["p95"]],
            "noise": [r(x) for x in err["noise"]],
            "interpolation": [r(x) for x in err["interpolation"]],
            "residual": [r(x) for x in err["residual"]],
            "all_rms": r(err["all_rms"]), "all_p95": r(err["all_p95"])}


# A circuit whose surfaces reflect less than this share of what it emits lights nothing
DARK = 1e-6


def reflected_per_circuit(patches: shoot.Patches, emission: np.ndarray,
                          sol: shoot.Solution) -> np.ndarray:
    """(k,) luminance (lm) that the model's surfaces reflect of each circuit's light.

    Zero when all of a circuit's light escapes the model or meets only
    black sides: then it lights nothing.
    """
    power = sol.radiosity * patches.area[None, :, None, None] - emission
    return np.maximum(shoot.luminance(power).sum(axis=(0, 1)), 0.0)


def light_warnings(source: str, cf: circuit.CircuitFile, chosen: list[circuit.Circuit],
                   stats: dict) -> list[str]:
    """Warnings for a solution that leaves the model dark, naming the cause.

    source : the .circuit's name. One warning when no circuit lights
    anything (no circuits, none with emitters radiosity simulates, or all
    their light escapes), else one per circuit whose light all escapes.
    """
    emitted, reflected = stats["emitted"], stats["reflected"]
    escapes = [c.name for k, c in enumerate(chosen)
               if emitted[k] > 0 and reflected[k] <= DARK * emitted[k]]
    facing = ("an area emitter shines from its front only: dxf2circuit --orient auto turns "
              "those that face out of the building")
    if not cf.circuits:
        return [f"no circuit lights anything: {source} has no circuits (the drawing marks no "
                "fixtures and dxf2circuit laid no luminaires: see its --generate)"]
    if not any(emitted > 0):
        return [f"no circuit lights anything: the circuits of {source} here have no emitters "
                "that radiosity simulates"]
    if len(escapes) == int(np.count_nonzero(emitted > 0)):
        return [f"no circuit lights anything: all the light of every circuit escapes the "
                f"model ({facing})"]
    return [f"circuit {name} lights nothing: all of its light escapes the model ({facing})"
            for name in escapes]


def ambient_term(patches: shoot.Patches, radiosity: np.ndarray,
                 unshot: np.ndarray) -> np.ndarray:
    """(2, n, k, 3) Cohen's ambient radiosity for the unshot power.

    Per circuit, the unshot power U is spread over the sides that light has
    reached (area A_lit, mean reflectance rho_lit) and every later
    interreflection: each such side gets rho * U / (A_lit (1 - rho_lit)).
    """
    lit = np.any(radiosity > 0, axis=3)                          # (2, n, k)
    area = lit * patches.area[None, :, None]
    area_lit = area.sum(axis=(0, 1))                             # (k,)
    rho_lit = np.einsum("snk,snc->kc", area, patches.rho) / np.maximum(area_lit, 1e-300)[:, None]
    ambient = unshot.sum(axis=(0, 1)) / np.maximum(area_lit, 1e-300)[:, None] / (1 - rho_lit)
    return lit[..., None] * patches.rho[:, :, None, :] * ambient[None, None]


def merge(files: list[patch.PatchFile], names: list[str],
          own: dict | None = None) -> patch.PatchFile:
    """One .1.patch from shards of the same model with disjoint circuits.

    own : this run's provenance entry, appended to the shards' joined provenance
    """
    first = files[0]
    ids = [c["id"] for f in files for c in f.circuits]
    if len(set(ids)) != len(ids):
        raise cli.StageError("--merge: the shards share circuits "
                             f"({', '.join(names)}); each circuit must come from one shard")
    for f, name in zip(files[1:], names[1:]):
        same = (len(f.polygons) == len(first.polygons) and all(
            a.polygon == b.polygon and a.patches == b.patches and
            np.array_equal(a.vertices, b.vertices) for a, b in zip(f.polygons, first.polygons)))
        if not same or f.units != first.units:
            raise cli.StageError(f"{name}: its patches differ from {names[0]}'s "
                                 "(not a shard of the same model and patch size)")
    order = np.argsort(ids, kind="stable")
    circuits = [c for f in files for c in f.circuits]
    residual = [r for f in files for r in (f.solver or {}).get("residual", [0.0] * len(f.circuits))]

    def joined(key: str, i: int) -> dict:
        return {s: np.concatenate([getattr(f.polygons[i], key)[s] for f in files], axis=1)[:, order]
                for s in first.sides}

    polygons = [patch.PatchPolygon(p.polygon, p.vertices, p.patches, joined("radiosity", i),
                                   joined("vertex_colors", i))
                for i, p in enumerate(first.polygons)]
    solver = {"shots": sum((f.solver or {}).get("shots", 0) for f in files),
              "seed": (first.solver or {}).get("seed", 0),
              "residual": [residual[i] for i in order],
              "rays": sum((f.solver or {}).get("rays", 0) for f in files)}
    if all("rounds" in (f.solver or {}) for f in files):
        solver["rounds"] = sum(f.solver["rounds"] for f in files)
    # The settings every shard shares, and the error estimates joined per circuit
    for key in ("ambient", "gather_rays", "gather_direct", "grade", "refine", "refine_tol"):
        if all(key in (f.solver or {}) for f in files):
            solver[key] = first.solver[key]
    if all("error" in (f.solver or {}) for f in files):
        per = {key: [x for f in files
                     for x in f.solver["error"].get(key, [0.0] * len(f.circuits))]
               for key in ("rms", "p95", "noise", "interpolation", "residual")}
        solver["error"] = error_header({
            **{key: [v[i] for i in order] for key, v in per.items()},
            "all_rms": float(np.sqrt(np.mean(np.square(per["rms"])))),
            "all_p95": float(max(per["p95"], default=0.0))})
    provenance = cli.chain_provenance([f.provenance for f in files], own or {})
    if own is None:
        provenance.pop()
    return patch.PatchFile(first.units, 1, [circuits[i] for i in order], first.patch_size,
                           first.sides, polygons, provenance, solver, first.counts)


class _Progress:
    """The solver's progress as a bar on stderr (TTY only)."""

    def __init__(self, msgs, steps: int = 100):
        self.steps = steps
        self.done = 0
        self.bar = iter(msgs.progress(range(steps), total=steps, label="shooting"))

    def update(self, fraction: float) -> None:
        while self.done < int(fraction * self.steps):
            next(self.bar, None)
            self.done += 1

    def close(self) -> None:
        self.update(1.0)
        next(self.bar, None)
