"""NAME
    openings - cut doors and windows drawn as faces out of the walls they lie on

SYNOPSIS
    openings [--hole | --keep] [--glass keep|hole] [--layer GLOB] [--aci N]
             [--surface GLOB] [--no-defaults] [--no-insets] [--setback METRES] [MODEL.poly] [-o REPAIRED.poly]

DESCRIPTION
    CAD exports often draw a door or a window as a face over an uncut wall:
    lying on it (EnergyPlus does for its windows, and for a door in a
    partition drawn by both zones, from each side), or set back into it,
    parallel to it (windows with reveals). openings finds those opening
    faces and cuts each out of its wall, so that the wall has a hole whose
    outline is the opening's.

    A polygon is an opening when its layer (the source layer, or the layer
    part of its surface name) matches a --layer glob, its colour (the
    :aciN suffix of its surface name) is a --aci index, or its surface name
    matches a --surface glob; matching ignores case. Built in, unless
    --no-defaults: the NCS layers A-DOOR*, A-GLAZ*, A-OPENING*, A-WIND*,
    the EnergyPlus colours 143 (window) and 45 (door), and the names of
    other exporters: a layer or surface name containing DOOR, WINDOW,
    GLASS, GLAZ or OPENING, unless it also contains FRAME, SILL, JAMB,
    LINTEL, MULLION, TRIM, OUTDOOR or INDOOR (a window frame is no
    window). ESP-r's colours (5 window, 34 door) are common colours of
    other things too, so they are not built in; such openings are found by
    how they lie instead: a surface whose faces are all vertical insets,
    each inside a wall face of another surface in the wall's plane and
    smaller than it, is an opening surface (a colour that also draws a
    wall, a floor or a ceiling of its own is not). The surfaces found so
    are listed on stderr; --no-insets turns this off, and --aci names
    colours outright.

    An opening lies on its wall when it overlaps polygons of its own plane
    (facing either way: a partition drawn from both sides is cut on both
    faces); each of them is cut. With --hole (the default) the opening
    face is then removed: the opening is empty, a doorway for visibility
    (cells see each other through it) that lets light through. Glazing is
    the exception (--glass keep, the default): a face named as glass
    (layers A-GLAZ*, A-WIND*, the EnergyPlus window colour 143, a name
    containing WINDOW, GLASS or GLAZ and not DOOR) or an inset that does
    not reach the bottom of its wall (a window, not a door) stays as its
    own surface in the cut wall, so that its .sc attributes (transmittance)
    let daylight in and the view meets a pane, not the void outside;
    --glass hole removes it as well. With --keep every opening face stays
    as its own surface (a closed door, glass with its own attributes) and
    only the wall is cut.

    An opening that overlaps nothing in its plane is set back when a
    parallel plane lies within --setback of it on one side or the other
    and that plane's polygons together cover its outline projected onto
    it: the nearest such plane on each side is its wall. The outline is
    projected onto the wall and cut there, and reveal faces close the gap:
    one quadrilateral for each edge of the opening, from the edge of the
    wall's hole to the opening's edge, with the surface of the wall it
    continues (the one at the middle of its edge; of two coincident faces,
    the one with the opening behind it) and "parents" naming that wall
    and the opening. A reveal faces as
    its wall does, so that wall and reveals are one consistently oriented
    surface: behind a wall (an EnergyPlus window set into its zone, a
    window between a wall's two faces) the reveals face into the
    opening. The building stays closed:
    no light leaks and no view passes round the opening. A wall drawn as
    two faces with the opening between them has a plane on both sides:
    both faces are cut and reveals run from each to the opening. The
    set-back face itself stays where it is, in --hole mode too (it is
    glass set back in its reveal); an opening coincident with one already
    set back (drawn from both sides) shares its hole and reveals.

    An opening that finds no wall either way is kept as it is and, with
    --hole, listed.

    A .poly holds simple polygons only, so a wall with a hole is written as
    several: the wall less its openings is cut by lines parallel to the
    wall's longest edge through every vertex of its holes (a rectangular
    wall with one window becomes four pieces: below, above, left and right
    of it). A wall whose opening reaches its edge (a door at the floor)
    stays one concave polygon. Every piece names the wall in "parents",
    keeps its surface, normal and source, and reuses the exact vertices of
    the wall and the opening (or its projection) where it meets them, so
    that reveals share their edges with the hole. Ids are renumbered
    0..n-1. The cuts add vertices on the wall's outline; run retess(1)
    afterwards to carry them into the neighbouring polygons.

    Coplanarity uses the tolerance of retess(1): --tolerance times the
    model's bounding-box diagonal, at least a micrometre; parallel planes
    are those whose normals agree to it. Each change is one line on stderr
    naming the polygon ids, then a line of counts (openings found, on
    their wall, set back and projected, unhosted, reveal faces added),
    then a summary; the header's "counts" holds the changes by kind.

    Run openings before dedupe(1): an opening face lying on its wall is
    also a coplanar overlap, which dedupe would resolve by its own rule.

OPTIONS

FILES
    MODEL.poly and REPAIRED.poly are walkthrough.poly files
    (schemas/poly.md).

EXAMPLES
    openings model.poly -o model.open.poly
    openings --keep --layer 'GLASS*' model.poly > model.open.poly
    openings --aci 5 --aci 34 espr.poly -o espr.open.poly
    dxf2poly --units m eplusout.dxf | openings | dedupe | retess > office.poly

SEE ALSO
    retess(1), dedupe(1), dxf2poly(1), dxf2sc(1), schemas/poly.md
"""
from __future__ import annotations

from walklib import cli, repair
from walklib.repair.openings import DEFAULT_ACI, DEFAULT_LAYERS, DEFAULT_SETBACK_M, cut_openings

PROG = "openings"

OPTIONS = [
    cli.Opt("input", metavar="MODEL.poly", default="-", nargs="?",
            help="The polygons to repair; - reads stdin."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the repaired .poly file; - is stdout."),
    cli.Opt("--hole", action="store_true",
            help="Remove each opening face that lies on its wall: the opening becomes empty "
                 "(the default; set-back faces stay)."),
    cli.Opt("--keep", action="store_true",
            help="Keep each opening face as its own surface; cut only the wall."),
    cli.Opt("--layer", action="append", metavar="GLOB",
            help="Layers whose faces are openings (repeatable; added to the built-in "
                 "NCS layers " + ", ".join(DEFAULT_LAYERS) + ")."),
    cli.Opt("--aci", action="append", type=int, metavar="N",
            help="AutoCAD colour indices of openings (repeatable; added to the built-in "
                 "EnergyPlus colours " + ", ".join(map(str, DEFAULT_ACI)) + ")."),
    cli.Opt("--surface", action="append", metavar="GLOB",
            help="Surface names of openings (repeatable)."),
    cli.Opt("--no-defaults", action="store_true",
            help="Use only the patterns given, not the built-in layers, colours and names."),
    cli.Opt("--glass", choices=["keep", "hole"], default="keep",
            help="Glazing openings on their wall: keep the pane as its own surface in the cut "
                 "wall (the default), or remove it like a door (hole)."),
    cli.Opt("--no-insets", action="store_true",
            help="Do not take surfaces whose faces all lie as insets inside walls of other "
                 "surfaces as openings (found by default; --no-defaults turns it off too)."),
    cli.Opt("--setback", type=float, default=DEFAULT_SETBACK_M, metavar="METRES",
            help="How far a parallel opening may lie from its wall (about a wall's "
                 "thickness; 0 finds openings on their wall only)."),
    cli.Opt("--tolerance", type=float, default=1e-6, metavar="FRACTION",
            help="Coplanarity tolerance as a fraction of the model's bounding-box diagonal."),
]


def _work(args, msgs: cli.Messages):
    if args.hole and args.keep:
        raise cli.StageError("--hole and --keep exclude each other", cli.EXIT_USAGE)
    if not args.setback >= 0:
        raise cli.StageError(f"--setback {args.setback}: not a length of 0 or more",
                             cli.EXIT_USAGE)
    repair.run_filter(PROG, args, msgs, lambda pf, provenance: cut_openings(
        pf, args.keep, args.layer, args.aci, args.surface, not args.no_defaults,
        args.tolerance, provenance, args.setback,
        not (args.no_insets or args.no_defaults), args.glass))


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
