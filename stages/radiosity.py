"""NAME
    radiosity - light a model by progressive shooting, one solution per light circuit

SYNOPSIS
    radiosity MODEL.poly MODEL.sc MODEL.circuit [--pvs MODEL.cell] [options] > MODEL.1.patch
    radiosity --merge A.1.patch B.1.patch ... > MODEL.1.patch

DESCRIPTION
    radiosity dices every polygon of the .poly into patches of about
    --patch-size a side (rectangles into grids of quadrilaterals, other
    polygons into the grid's whole cells plus clipped triangles and
    quadrilaterals; patches share their vertices within their polygon),
    then solves the light of every circuit of the .circuit at once by
    progressive refinement: the patch sides with the most unshot power
    shoot it, round after round, by casting rays from jittered points on
    the patch in jittered cosine-weighted directions. Each ray carries the
    same power, 1/--rays of its circuit's emission, so that a shot casts
    as many rays as its unshot power calls for. Each patch keeps a vector
    of radiosities (lm/m^2), one RGB per circuit, on both its sides.

    Accuracy. --accuracy draft, default or fine sets the options that
    trade time for error (walklib/lighting/accuracy.py): the patch size,
    --grade, --rays, --residual, --gather, --gather-direct, --refine and
    --refine-tol; an option
    given on the command line overrides its part of the preset. On Greg
    Ward's test room (samples/wardroom, make bench-ward) default puts every
    point within 2% of the Mitsuba reference in a few seconds, fine within
    0.5% (the README's table has the measurements). The vertex colours that
    the display interpolates are gathered where each vertex stands
    (--gather N rays; 0 averages the patches round it instead): the direct
    light of the area emitters exactly but for its visibility, which
    --gather-direct shadow rays sample, and the rest by reading the shot
    patches that cosine-weighted rays meet (walklib/lighting/gather.py).
    Circuits with point, spot or daylight emitters keep the averaged
    colours. A vertex in a penumbra (some of its shadow rays blocked, some
    not) is sampled again with 64 times the shadow rays. --grade halves the
    patches within that distance of every polygon's edge, where light
    changes fastest. --refine N splits the display's patches where a
    shadow edge crosses them (walklib/lighting/refine.py): a patch whose
    corners' direct light differs is tested at its edges' midpoints and
    centre, and split in four where interpolating its corners misses the
    direct light there by more than --refine-tol in both of two
    independent halves, up to N times; the split patches keep their shot
    patch's value and their vertices are gathered as every vertex is. The
    test uses every circuit's area emitters, so shards (--circuits) refine
    the same mesh and merge. On the Ward room divided by partitions
    (samples/wardroom/partitions.py, make bench-shadows) the default puts
    every point within 3 to 4% of the Mitsuba reference beside a partition
    (25% unrefined) and within 13% beside a doorway (260% unrefined; fine:
    5%). Draft and default refine models of up to 20,000 patches (the
    test's cost grows with the model and its emitters: on the office
    sample, 37,000 patches and 20 circuits, --refine 3 took its radiosity
    from about 90 to 250 s of CPU); --refine N refines any model. On a
    model so large that the draft or default patch size would
    make more patches than the preset allows (20,000 and 40,000), the
    patch size grows until it does not and stderr says so; the error
    estimate says what that costs.

    Visibility. --pvs MODEL.cell (the Makefile passes it) gives the cells
    and conservative PVSs of `cells`: the direct light at a point weighs
    only the emitters whose polygons its cell can see (the PVS lists every
    polygon seen from anywhere in the cell, so the others cannot light it
    directly), which turns the gathering's and the refinement's cost from
    points x emitters into points x the emitters each room sees
    (walklib/lighting/reach.py). A point in no cell keeps every emitter. A
    sampled or hybrid .cell may miss an emitter: it is warned of and not
    used. The result is the same light within the noise of the shadow
    rays, not the same bytes as without --pvs.

    Error estimate. By default (--estimate on) the model is solved twice,
    with independent samples and half the rays each, and the file holds the
    mean of the two; their difference, the interpolated colours against
    light gathered at the patches' centres and the ambient term give an
    estimate of the error of what the display shows, per circuit and over
    all (walklib/lighting/estimate.py; the header's solver.error,
    schemas/patch.md), on stderr and in the header.

    Both sides of every polygon are solved, so the orientation of
    reflecting two-sided polygons does not matter; only area emitters must
    face the way they shine (they emit from their front, or from their
    back where the .circuit says "side": "back", as dxf2circuit --orient
    records for emitters drawn facing out of their room). The back of a
    one-sided surface (two_sided false in the .sc) takes no part in the
    lighting: it absorbs all light (it still blocks rays, as the Mitsuba
    reference treats it). Point and spot emitters
    and IES distributions shoot their direct light first. Glass
    (transmittance > 0 in the .sc) reflects like any patch and passes the
    rest of each ray on, attenuated. Where a polygon stands on another (a
    wall on a floor that runs on under it), the line of contact splits the
    lower one before dicing, so no patch reaches under a wall into the next
    room and light does not leak there; contacts that span less than a
    patch (the feet of seats and fixtures) do not split.

    Daylight (the sky and sun emitters of dxf2circuit --daylight) comes in
    through the aperture polygons its emitters list: about --rays probe
    rays per emitter leave jittered points on both sides of the aperture
    patches outward, and those that escape the model bring the light of
    the sky, the ground or the sun back in along them, through the pane
    (walklib/lighting/daylight.py says how and why); then the SKY and SUN
    circuits shoot like any other, and mix linearly with the electric ones.

    The solver stops when every circuit's unshot fraction is at most
    --residual (or at --max-shots or --max-rays), and reports the residual
    per circuit on stderr and in the header; the time it took goes to
    stderr only, so that the file stays the same from run to run. --ambient
    on (every preset's) adds Cohen's ambient term for the unshot rest to
    the patches at output, and so to what the vertices gather.
    Circuits without emitters, and distant lights, are not simulated: their
    values are zero and stderr says so. A circuit whose light all escapes
    the model (none of it comes back from a surface) is warned of by name,
    and a run in which no circuit lights anything (no circuits at all, none
    with emitters, or all their light escaping) gets one warning that names
    the cause: its patches would display black.

    Before dicing, radiosity estimates the patches and the memory the run
    will need, from the polygons alone: per polygon, area / s^2 +
    perimeter / (2 s) + 1 patches at patch size s (the grid's whole cells,
    the cells its boundary cuts, at least one), its area counted as area +
    min(g x perimeter, 3 x area) at --grade g (the cells near its edges
    halved); within 15% of the patches diced on the samples. The peak is
    about 600 MB + patches x (1000 + 1200 x circuits) bytes: an upper bound
    fitted to the peak resident size of 5 runs of the samples at the
    default accuracy (13,000 to 38,000 patches, 1 to 13 circuits; 0 to 40%
    over each). Over --max-memory (by default half the memory available:
    the least of MemAvailable, the control group's limit and ulimit -v)
    it stops with status 1 and one line that names the estimate, the
    likely cause (a model over 300 m tall: its units read wrongly,
    millimetres as metres, say; else the patch size for its area of
    surface) and what fixes it: dxf2poly --units, the --patch-size that
    would fit, --max-memory, or fewer circuits a run (--circuits). stderr
    gives the estimate of every run.

    Shards: --circuits or --circuit-range solve a part of the circuits
    (the system is linear, so circuits solve apart); --merge joins shard
    files of the same model into one. Joining is a mode of radiosity, not
    a program of its own, because the merged file is the very file one
    run of every circuit writes: shards and merge share this page, the
    .1.patch format and the check that the shards were diced alike, as
    cells --merge joins the shards of cells. The output is deterministic
    for a --seed. Rounds shoot every side with at least --batch times the
    largest unshot power in one ray casting call. --jobs N dices the
    polygons in N processes; the file is the same for any N. stderr gives
    the wall time of each phase (dicing, shooting, gathering, estimating,
    packaging).

OPTIONS

FILES
    MODEL.1.patch is JSON Lines, format walkthrough.patch, level 1
    (schemas/patch.md). Inputs: schemas/poly.md, schemas/sc.md,
    schemas/circuit.md, schemas/cell.md.

EXAMPLES
    radiosity --jobs 2 --pvs hall.cell hall.poly hall.sc hall.circuit > hall.1.patch
    radiosity --accuracy fine wardroom.poly wardroom.sc wardroom.circuit -o wardroom.1.patch
    radiosity office.poly office.sc office.circuit --patch-size 0.5m --residual 0.02 > office.1.patch
    radiosity m.poly m.sc m.circuit --circuits C01,C02 -o a.1.patch
    radiosity m.poly m.sc m.circuit --circuit-range 2:5 -o b.1.patch
    radiosity --merge a.1.patch b.1.patch > m.1.patch

SEE ALSO
    coarsen(1), unlit(1), mkdisplay(1), walkinfo(1), schemas/patch.md
"""
from __future__ import annotations

import resource
import time

from formats import cell, circuit, jsonl, patch, poly, sc
from walklib import cli
from walklib.lighting import reach
from walklib.lighting.accuracy import PRESETS, capped_size
from walklib.lighting.patches import (check_memory, graded_area, light_warnings, merge,
                                      parse_length, polygon_measures, radiosity,
                                      select_circuits)

PROG = "radiosity"
# The default preset's patch size (the paper's 21 in was for its machine's budget)
DEFAULT_PATCH = PRESETS["default"].patch_size

OPTIONS = [
    cli.Opt("inputs", nargs="*", metavar="FILE",
            help="MODEL.poly MODEL.sc MODEL.circuit; with --merge, the shard .1.patch files."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .1.patch file ('-' is stdout)."),
    cli.Opt("--accuracy", default="default", choices=tuple(PRESETS), metavar="PRESET",
            help="The preset of the options below: draft, default or fine "
                 "(walklib/lighting/accuracy.py); an option given overrides its part."),
    cli.Opt("--patch-size", metavar="LENGTH",
            help="Target patch edge: a number in model units, or with a unit "
                 "(21in, 0.5m, 2ft). Preset: 30in, 14in, 8in."),
    cli.Opt("--grade", metavar="LENGTH",
            help="Halve the patches within this distance of each polygon's edge "
                 "(0: none). Preset: 0.5m."),
    cli.Opt("--residual", type=float, metavar="FRACTION",
            help="Stop when every circuit's unshot power is at most this fraction of "
                 "its emission. Preset: 0.01, 0.002, 0.001."),
    cli.Opt("--rays", type=float, metavar="N",
            help="Rays that shoot one circuit's whole emission: each ray carries 1/N of "
                 "it. Preset: 2e5, 1e6, 4e6."),
    cli.Opt("--gather", type=int, metavar="N",
            help="Gather the last bounce at every vertex with N rays (0: average the "
                 "patches round it instead). Preset: 256, 1024, 4096."),
    cli.Opt("--gather-direct", type=int, metavar="N", dest="gather_direct",
            help="Shadow rays a vertex to the area emitters when gathering. "
                 "Preset: 16, 64, 256."),
    cli.Opt("--refine", type=int, metavar="N",
            help="Split the patches where the interpolated light misses the light "
                 "gathered inside them, up to N times (0: never; needs --gather). "
                 "Preset: 2, 3, 4."),
    cli.Opt("--refine-tol", type=float, metavar="FRACTION", dest="refine_tol",
            help="Split where the interpolation misses by more than this fraction of "
                 "the light there (beyond its noise). Preset: 0.04, 0.02, 0.01."),
    cli.Opt("--estimate", choices=("on", "off"), metavar="on|off",
            help="Solve in two independent halves and estimate the error from them "
                 "(on), or solve once (off). Preset: on."),
    cli.Opt("--max-shots", type=int, default=0, metavar="N",
            help="Stop after N shots (0: no limit)."),
    cli.Opt("--max-rays", type=float, default=0, metavar="N",
            help="Stop after about N rays (0: no limit)."),
    cli.Opt("--batch", type=float, default=0.25, metavar="FRACTION",
            help="Each round shoots every side with at least this fraction of the "
                 "largest unshot power (1: one shooter a round)."),
    cli.Opt("--ambient", choices=("on", "off"), metavar="on|off",
            help="Add the ambient term for the unshot power (Cohen 88) to the patches "
                 "at output (and to what the vertices gather). Preset: on."),
    cli.Opt("--circuits", metavar="NAME,NAME",
            help="Solve only these circuits (a shard)."),
    cli.Opt("--circuit-range", metavar="A:B",
            help="Solve only circuits with ids A <= id < B (a shard)."),
    cli.Opt("--merge", action="store_true",
            help="Join shard .1.patch files of one model into one."),
    cli.Opt("--pvs", metavar="MODEL.cell",
            help="The model's conservative cells (cells): each point's direct light "
                 "weighs only the emitters its cell can see."),
    cli.Opt("--seed", type=int, default=1, help="Seed of the ray sampling."),
    cli.Opt("--engine", default="embree", choices=("embree", "reference"),
            help="Ray casting: Embree, or the plain numpy reference (small scenes)."),
    cli.Opt("--jobs", type=int, default=1, metavar="N",
            help="Dice the polygons in N processes (the output is the same for any N)."),
    cli.Opt("--max-memory", default="auto", metavar="SIZE",
            help="Stop before dicing when the run would need more memory than this "
                 "(512M, 4G, ...); auto: half the memory available."),
]


def _work(args, msgs) -> None:
    inputs = [cli.read_input(n) for n in args.inputs]
    if args.merge:
        if not inputs:
            raise cli.StageError("--merge needs the shard .1.patch files", cli.EXIT_USAGE)
        files = [cli.read_format(patch, i) for i in inputs]
        merged = merge(files, [i.name for i in inputs],
                       cli.provenance_entry(PROG, args.argv, inputs))
        cli.write_output(args.output, patch.dump_lines(merged))
        return
    if len(inputs) != 3:
        raise cli.StageError("expected MODEL.poly MODEL.sc MODEL.circuit", cli.EXIT_USAGE)
    if args.jobs < 1:
        raise cli.StageError(f"--jobs {args.jobs}: must be at least 1", cli.EXIT_USAGE)
    pf, scf, cf = (cli.read_format(m, i) for m, i in zip((poly, sc, circuit), inputs))
    reach_of = None
    if args.pvs:
        cell_input = cli.read_input(args.pvs)
        inputs.append(cell_input)
        cells = cli.read_format(cell, cell_input)
        cli.let_go(cell_input)
        try:
            reach_of = reach.Reach(cells, pf)
        except reach.ReachError as exc:
            raise cli.StageError(f"--pvs {args.pvs}: {exc}", cli.EXIT_USAGE) from None
        del cells
        if reach_of.method != "conservative":
            msgs.warn(f"--pvs {args.pvs}: its PVS is {reach_of.method}, which can miss an "
                      "emitter; every emitter is weighed at every point (cells without "
                      "--method makes the conservative one)")
            reach_of = None
    chosen = select_circuits(cf, args.circuits, args.circuit_range)
    preset = PRESETS[args.accuracy]
    size_text = args.patch_size or preset.patch_size
    size = parse_length(size_text, pf.units)
    grade = _grade(args.grade or preset.grade, pf.units)
    if args.patch_size is None:
        wanted = size
        area, perimeter = polygon_measures(pf)
        size = capped_size(graded_area(area, perimeter, grade), perimeter, size,
                           preset.max_patches)
        if size > wanted:
            size_text = f"{size * jsonl.UNITS_M.get(pf.units, 1.0):.3g}m"
            msgs.info(f"--accuracy {args.accuracy}: patch size {size_text} rather than "
                      f"{preset.patch_size}, for at most {preset.max_patches:.3g} patches "
                      "(--patch-size sets it)")
    gather_rays = preset.gather if args.gather is None else args.gather
    gather_direct = preset.gather_direct if args.gather_direct is None else args.gather_direct
    if gather_rays < 0 or gather_direct < 0:
        raise cli.StageError("--gather and --gather-direct must be at least 0", cli.EXIT_USAGE)
    refine_depth = preset.refine if args.refine is None else args.refine
    refine_tol = preset.refine_tol if args.refine_tol is None else args.refine_tol
    if refine_depth < 0 or not refine_tol > 0:
        raise cli.StageError("--refine must be at least 0 and --refine-tol above 0",
                             cli.EXIT_USAGE)
    ambient = preset.ambient if args.ambient is None else args.ambient == "on"
    halves = preset.halves if args.estimate is None else args.estimate == "on"
    budget = cli.memory_budget(args.max_memory)
    patches, need = check_memory(pf, size, len(chosen), budget, size_text, grade)
    msgs.info(f"about {patches:.3g} patches, {need / 2 ** 30:.2g} GiB expected "
              f"(budget {budget / 2 ** 30:.3g} GiB)")
    if args.refine is None and refine_depth > 0 and patches > preset.max_refine_patches:
        refine_depth = 0
        msgs.info(f"--accuracy {args.accuracy}: no refinement at shadow edges on about "
                  f"{patches:.3g} patches (more than {preset.max_refine_patches:.3g}; "
                  "--refine N asks for it)")
    provenance = cli.chain_provenance([pf.provenance, scf.provenance, cf.provenance],
                                      cli.provenance_entry(PROG, args.argv, inputs))
    started = time.perf_counter()
    pfile, sol = radiosity(pf, scf, cf, patch_size=size, chosen=chosen,
                           residual=preset.residual if args.residual is None else args.residual,
                           rays=preset.rays if args.rays is None else args.rays,
                           max_shots=args.max_shots, max_rays=int(args.max_rays),
                           batch=args.batch, ambient=ambient, seed=args.seed,
                           engine=args.engine, provenance=provenance, msgs=msgs,
                           jobs=args.jobs, gather_rays=gather_rays,
                           gather_direct=gather_direct, grade=grade, halves=halves,
                           refine_depth=refine_depth, refine_tol=refine_tol,
                           reach=reach_of)
    seconds = time.perf_counter() - started
    msgs.info(f"{len(pf.polygons)} polygons, {pfile.counts['patches']} patches, "
              f"{len(chosen)} circuits; {sol.shots} shots, {sol.rays} rays in "
              f"{sol.rounds} rounds; solved in {seconds:.1f} s "
              f"({sol.rays / max(seconds, 1e-9):.3g} rays/s)")
    phase = sol.stats.get("phase_s", {})
    if phase:
        msgs.info(f"phases: dicing {phase['dice']:.2f} s, refining {phase['refine']:.2f} s, "
                  f"shooting {phase['shoot']:.2f} s "
                  f"({sol.rays / max(phase['shoot'], 1e-9):.3g} rays/s), gathering "
                  f"{phase['gather']:.2f} s, estimating {phase['estimate']:.2f} s, "
                  f"packaging {phase['package']:.2f} s")
    refined = sol.stats.get("refine")
    if refined and refined["tested"]:
        msgs.info(f"refined: {sum(refined['split'])} of {sum(refined['tested'])} candidate "
                  f"patches split over {len(refined['split'])} levels "
                  f"({', '.join(map(str, refined['split']))}), {sum(refined['added'])} "
                  "vertices added")
    err = sol.stats.get("error")
    for k, (c, r) in enumerate(zip(chosen, sol.residual)):
        line = f"  circuit {c.name}: residual {r:.4g}"
        if err:
            line += (f"; estimated error {100 * err['rms'][k]:.2g}% rms, "
                     f"{100 * err['p95'][k]:.2g}% at the 95th percentile (noise "
                     f"{100 * err['noise'][k]:.2g}%, interpolation "
                     f"{100 * err['interpolation'][k]:.2g}%, residual "
                     f"{100 * err['residual'][k]:.2g}%)")
        msgs.info(line)
    if err:
        msgs.info(f"estimated error over all circuits: {100 * err['all_rms']:.2g}% rms, "
                  f"{100 * err['all_p95']:.2g}% at the 95th percentile")
    for warning in light_warnings(inputs[2].name, cf, chosen, sol.stats):
        msgs.warn(warning)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    msgs.info(f"peak memory {peak:.0f} MiB")
    cli.write_output(args.output, patch.dump_lines(pfile))


def _grade(text: str, units: str) -> float:
    """--grade in model units: 0 (or 0m, 0in) for none, else a length."""
    try:
        if float(text.rstrip("abcdefghijklmnopqrstuvwxyz")) == 0:
            return 0.0
    except ValueError:
        pass
    return parse_length(text, units)


def main(argv=None) -> int:
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
