"""NAME
    dxf2circuit - find the light fixtures of a model and group them into circuits

SYNOPSIS
    dxf2circuit MODEL.dxf MODEL.poly MODEL.sc [--schedule FILE.lum]
                [--generate auto|on|off] [--illuminance LX] [--orient auto|off]
                [--daylight auto|on|off] [--sky SKY] [--site LAT,LON] [--date DATE]
                [--time TIME] [--flux-tolerance FRACTION] [--photometry-root DIR]
                [-o MODEL.circuit]

DESCRIPTION
    dxf2circuit writes the light circuits of a model (.circuit): the
    independent sets of lights that the radiosity stage solves one by one
    and the viewer dims by linear combination. Each circuit has an id, a
    name, a label and a default level; each emitter belongs to one circuit
    and has a kind (area, point, spot, distant), the fixture it comes from,
    its luminous flux, colour and distribution.

    A light fixture is an INSERT carrying the ATTRIBs CIRCUIT (circuit name)
    and TYPE (a type of the --schedule); in a model where nothing marks
    fixtures, the schedule's assign rules make the INSERTs whose layer and
    block names match their globs fixtures of a circuit and type. MINSERT
    cells are fixtures one by one. Inside a fixture:

    - the polygons of the .poly whose insert path lies under the fixture's
      and whose surface the .sc marks as an emitter (by default layers
      *LENS* and E-LITE-EMIT*) form one area emitter (for a type with a
      photometric file, a point emitter 1 mm out from their centroid,
      aiming along the insert's -Z, that sends the file's distribution
      with its 0 degree horizontal angle along the insert's X: the
      .circuit's length_axis);
    - each LIGHT entity of its block (point or spot) is a point or spot
      emitter, placed in the world by the insert;
    - a fixture with neither is a point emitter at the insert's origin
      aiming along the insert's -Z.

    The fixture type's lumens are shared equally by the fixture's emitters
    (an area emitter's lumens are shared by its polygons' areas later). A
    spot LIGHT keeps its own hotspot and falloff unless its type has an
    IES distribution. LIGHT entities outside fixtures (model space or plain
    blocks: distant, point, spot) are emitters on the circuit of the first
    matching assign rule, else on a circuit named after their layer.
    Emitter polygons outside any fixture are one area emitter each, on a
    circuit named after their layer, with lumens = luminance-weighted
    emission x area (or the default when the .sc gives no emission).

    The schedule's surface rules ("match": "surfaces") make polygons area
    emitters that no fixture claims: those whose layer, surface name, DXF
    colour, zone or part of a room (ceiling, floor, wall) match the rule.
    The polygons one rule matches on one layer (on one room, for a rule
    that names a zone or a part) are one fixture of the rule's type: its
    lumens are shared by their areas.

    Generated luminaires. Exports from energy models mark no fixtures.
    What light the model gets is decided once and printed (the plan):
    with --generate auto, a model with no fixtures, LIGHT entities, surface
    rules' emitters or emitter surfaces gets generated luminaires; --generate
    on adds them to whatever the drawing has, off never. The rooms are the
    model's zone layers (one layer per thermal zone, as EnergyPlus and ESP-r
    write them), else its ceiling regions (horizontal polygons with a floor
    below within a storey). Each room gets a grid of downlights just below
    its ceiling, spaced at most 1.2 times their height over the work plane
    (--work-plane above the floor), on a circuit named after the room, with
    the flux that lights the work plane to --illuminance on average by the
    lumen method: N F = E A / (UF MF), the utilisation factor UF computed
    from the room's shape and reflectances, the maintenance factor MF given
    by --maintenance (walklib/lighting/luminaires.py says how). The
    .circuit carries the maintained flux, so that radiosity shows the
    target; the summary gives rooms, luminaires and lumens, initial and
    maintained.

    Emitter orientation. An area emitter shines from one side. Exports
    from energy models draw every surface facing out of its zone, so a
    ceiling marked as an emitter faces the plenum or the sky. With --orient
    auto (the paper's first repair program, walklib/lighting/orient.py), an
    emitter that bounds a room (not the lens of a drawn fixture) shines
    into that room, and any emitter whose front's rays almost all leave the
    model while its back's do not shines from its back; stderr counts the
    emitters turned. The .circuit records the side ("side": "back" on the
    emitter; no field for the front) rather than flipping the polygons: the
    .poly is dxf2poly's and every stage after it shares it (partition,
    cells, the display's back-face culling), so it stays as drawn and
    diffable against the DXF; which side emits is a property of the light,
    which this file describes, and radiosity lights both sides of every
    reflecting polygon anyway.

    Daylight. A model with windows or openings to the outside can be lit
    by the sky and the sun: a SKY and a SUN circuit (walklib/lighting/
    daylight.py), each with one emitter that lists the apertures daylight
    comes in through (the polygons of transmitting surfaces that see the
    sky: glazing, and unglazed openings kept as faces of a surface with
    transmittance 1 and reflectance 0). With --daylight auto they are
    added only where the drawing has no electric light of its own
    (generated luminaires do not count), so that a model with circuits
    keeps exactly the .circuit it had; --daylight on adds them to any
    model with apertures, off never. The decision and why go to stderr.
    --sky is the CIE standard overcast sky (overcast, the default), the
    CIE standard clear sky (clear, ISO 15469 type 12), any CIE standard
    general sky (cie:N, N = 1..15) or a uniform sky (uniform, for
    validation). --sky-illuminance is its diffuse horizontal illuminance
    on an unobstructed plane: by default 10 klx for the overcast and
    uniform skies and CIE types 1-5, else the IES clear-sky value
    0.8 + 15.5 sqrt(sin altitude) klx. The sun's position comes from the
    site and the time by NREL's SPA (pvlib): the site is --site (written
    --site=-33.9,151.2 where the latitude is south), else the
    DXF's GEODATA object (geographic coordinates), else its $LATITUDE and
    $LONGITUDE (AutoCAD writes its default, San Francisco, into drawings
    never located), else Greenwich; --north (degrees from +Y to true
    north, counter-clockwise) else GEODATA's north direction or
    $NORTHDIRECTION, else +Y. --date and --time (default 2025-03-21 12:00)
    are civil time at the offset --time gives (12:00+01:00, 10:00Z), else
    at the longitude's nominal zone (round(lon / 15) h; no daylight
    saving). --sun-illuminance is its direct normal illuminance, by default
    the IES clear-sky value 127.5 klx (1 + 0.034 cos(2 pi (J - 2) / 365))
    exp(-0.21 m), m the air mass. The SUN circuit starts at level 1 under
    a sky that shows the sun (CIE types 6-15) and 0 under the others (the
    viewer can raise it); at night there is none, and a clear sky is
    refused. The ground, a horizontal plane of reflectance --ground (0.2)
    lit by each circuit's own source, sends light in from below the
    horizon.

    A type or circuit missing from the schedule is counted and gets the
    defaults (1000 lm, white, diffuse; level 1). A circuit of the schedule
    with no emitters is kept with a warning. A model with no lights and no
    rooms to light gets a .circuit with no circuits and a note on stderr.
    Circuits are sorted by name (ids 0..k-1); emitters by circuit, fixture
    and kind (ids 0..m-1). The summary on stderr gives circuits,
    emitters per circuit and lumens.

    Photometry. A schedule type may name a photometric file: IES LM-63
    (.ies; the 1986, 1991, 1995, 2002 and 2019 versions, photometric types
    A, B and C, TILT=NONE, INCLUDE or a TILT file) or EULUMDAT (.ldt). Each
    is read and its table copied into the .circuit (walklib/lighting/
    photometry.py says how its angles are laid about the emitter's
    direction); its luminous opening (a rectangle or a circle) is the size
    radiosity spreads the emitter's rays over, and a TILT table scales the
    emitter by the factor at its aim. The files are resolved in the
    schedule's folder and must lie inside it (or a --photometry-root),
    be regular files and small; a file that cannot be read as its format
    says is refused with its line and field. Each table's flux is
    integrated and compared with what the file declares (an LM-63 file its
    lamps' lumens x multiplier, an EULUMDAT file its lamps' flux x LOR);
    the summary gives both per type, and a type whose table gives more
    than its lamps (LM-63) or differs from its luminaire flux (EULUMDAT)
    by more than --flux-tolerance is refused. The type's lumens set what
    the emitter sends and the table its shape; a type that gives no lumens
    sends the file's own flux (the table's candela times the multiplier,
    as for absolute photometry, times an LM-63 file's ballast factor and
    ballast-lamp factor: schemas/ies.md says the precedence). The table
    turns with the fixture insert: an insert rotated about its Z (or
    placed by its extrusion) turns the C0 plane with it.

OPTIONS

FILES
    MODEL.circuit is JSON Lines, format walkthrough.circuit
    (schemas/circuit.md). The schedule is a walkthrough.lum
    (schemas/lum.md); its photometric files are IES LM-63 (schemas/ies.md)
    or EULUMDAT (schemas/ldt.md).

EXAMPLES
    dxf2circuit office.dxf office.poly office.sc --schedule office.lum > office.circuit
    dxf2circuit eplus.dxf eplus.poly eplus.sc --illuminance 300 -o eplus.circuit
    dxf2circuit m.dxf m.poly m.sc --daylight on --sky clear --site 52.5,13.4 --time 15:00+02:00
    walkinfo office.circuit

SEE ALSO
    dxf2poly(1), dxf2sc(1), radiosity(1), walkinfo(1), schemas/circuit.md,
    schemas/lum.md, schemas/ies.md
"""
from __future__ import annotations

import math

from formats import circuit, lum, poly, sc
from walklib import cli
from walklib.dxf import cache as dxfcache, dxfscene
from walklib.lighting import daylight, luminaires
from walklib.lighting.fixtures import FLUX_TOLERANCE, Lighting, find_circuits, read_ies_types

PROG = "dxf2circuit"

OPTIONS = [
    cli.Opt("dxf", metavar="MODEL.dxf", help="The DXF model (fixtures and LIGHT entities)."),
    cli.Opt("poly", metavar="MODEL.poly", help="The polygons of the model, from dxf2poly."),
    cli.Opt("sc", metavar="MODEL.sc", help="The surface attributes, from dxf2sc."),
    cli.Opt("--schedule", metavar="FILE.lum",
            help="Luminaire schedule: fixture types, assign rules, circuit levels."),
    cli.Opt("--generate", default="auto", choices=("auto", "on", "off"), metavar="auto|on|off",
            help="Lay generated luminaires in the rooms: auto (when the model has no "
                 "light), on (as well as the drawing's), off."),
    cli.Opt("--illuminance", type=float, default=luminaires.TARGET_LX, metavar="LX",
            help="Generated luminaires: the average illuminance on the work plane (lx)."),
    cli.Opt("--work-plane", type=float, default=luminaires.WORK_PLANE_M, metavar="M",
            help="Generated luminaires: the work plane's height above the floor (m)."),
    cli.Opt("--maintenance", type=float, default=luminaires.MAINTENANCE_FACTOR, metavar="MF",
            help="Generated luminaires: the maintenance factor (maintained over initial "
                 "flux, 0..1]."),
    cli.Opt("--orient", default="auto", choices=("auto", "off"), metavar="auto|off",
            help="Turn area emitters to face the room they light (auto), or keep them "
                 "as drawn (off)."),
    cli.Opt("--daylight", default="auto", choices=("auto", "on", "off"), metavar="auto|on|off",
            help="Add the SKY and SUN circuits: auto (when the drawing has no electric "
                 "light), on (where the model has apertures), off."),
    cli.Opt("--sky", default="overcast", metavar="SKY",
            help="Daylight: overcast, clear, cie:N (N = 1..15) or uniform."),
    cli.Opt("--sky-illuminance", type=float, metavar="LX",
            help="Daylight: the sky's diffuse horizontal illuminance (lx; default by sky)."),
    cli.Opt("--sun-illuminance", type=float, metavar="LX",
            help="Daylight: the sun's direct normal illuminance (lx; default IES clear sky)."),
    cli.Opt("--site", metavar="LAT,LON",
            help="Daylight: the site in degrees, north and east positive (default: the "
                 "DXF's)."),
    cli.Opt("--date", default=daylight.DEFAULT_DATE, metavar="YYYY-MM-DD",
            help="Daylight: the date of the sun's position."),
    cli.Opt("--time", default=daylight.DEFAULT_TIME, metavar="HH:MM[+HH:MM]",
            help="Daylight: civil time, at this UTC offset or the longitude's zone."),
    cli.Opt("--north", type=float, metavar="DEG",
            help="Daylight: degrees from the model's +Y to true north, counter-clockwise "
                 "(default: the DXF's, else 0)."),
    cli.Opt("--ground", type=float, default=daylight.DEFAULT_GROUND, metavar="RHO",
            help="Daylight: the ground's reflectance."),
    cli.Opt("--flux-tolerance", type=float, default=FLUX_TOLERANCE, metavar="FRACTION",
            help="Photometry: how far a table's integrated flux may stray from what its "
                 "file declares (0.05 is 5 %)."),
    cli.Opt("--photometry-root", action="append", metavar="DIR",
            help="Photometry: a further folder the schedule's photometric files may come "
                 "from (repeatable; the schedule's own folder always may)."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the .circuit file ('-' is stdout)."),
    dxfscene.MAX_FACES_OPT,
]


def _work(args, msgs: cli.Messages):
    if not 0.0 < args.maintenance <= 1.0 or args.illuminance <= 0 or args.work_plane < 0:
        raise cli.StageError("--maintenance must lie in (0, 1], --illuminance be positive and "
                             "--work-plane not negative", cli.EXIT_USAGE)
    inputs = [cli.read_input(args.dxf), cli.read_input(args.poly), cli.read_input(args.sc)]
    lum_in = cli.read_input(args.schedule) if args.schedule else None
    doc = dxfscene.open_dxf(args.dxf, msgs, args.max_faces,
                            cache=dxfcache.folder())
    pf = cli.read_format(poly, inputs[1])
    scf = cli.read_format(sc, inputs[2])
    schedule = cli.read_format(lum, lum_in) if lum_in else None
    if lum_in:
        inputs.append(lum_in)
    if not 0.0 <= args.flux_tolerance < math.inf:
        raise cli.StageError("--flux-tolerance must be a fraction of at least 0",
                             cli.EXIT_USAGE)
    distributions = read_ies_types(schedule, inputs, msgs, args.photometry_root or (),
                                   args.flux_tolerance) if schedule else {}
    own = cli.provenance_entry(PROG, args.argv, inputs)
    provenance = cli.chain_provenance([pf.provenance, scf.provenance], own)
    lighting = Lighting(args.generate, args.illuminance, args.work_plane, args.maintenance,
                        args.orient)
    result = find_circuits(doc, pf, scf, schedule, distributions, msgs, provenance, lighting)
    result = daylight.add_daylight(result, pf, scf, doc, daylight.DaylightOptions(
        args.daylight, args.sky, args.sky_illuminance, args.sun_illuminance, args.site,
        args.date, args.time, args.north, args.ground), msgs)
    cli.write_output(args.output, circuit.dumps(result))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
