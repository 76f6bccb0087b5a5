"""NAME
    ifc2dxf - a building information model (IFC) as the 3D DXF the chain reads

SYNOPSIS
    ifc2dxf [options] MODEL.ifc [MORE.ifc ...] [--schedule MODEL.lum] [-o MODEL.dxf]

DESCRIPTION
    Architects model in BIM tools (Revit, ArchiCAD, Vectorworks, ...) and
    exchange IFC (ISO 16739; IFC2X3, IFC4 and IFC4X3 are read, by
    IfcOpenShell). ifc2dxf writes the building an IFC model holds as a 3D
    DXF that dxf2poly, dxf2sc, dxf2circuit and dxf2template read unchanged
    and a CAD program opens. Several files of one building (architectural,
    electrical, structural models: a federated model) are merged into one
    drawing; they must share their length unit and their placement (the
    site's placement, true north, latitude and longitude), else ifc2dxf
    stops with one line naming the two files and what differs.

    Geometry. Each element with a body (IfcElement: walls, slabs, roofs,
    coverings, doors, windows, plates, columns, beams, stairs, railings,
    furniture, equipment; not openings, spaces or virtual elements) is
    evaluated by the geometry kernel in world coordinates and the file's
    length unit, its openings (IfcOpeningElement voiding it) subtracted
    by the kernel. The triangles of one element that lie in one plane and
    go on one layer are joined into polygons again; a face with holes (a
    wall's face round its door and window) is cut along the holes' sides
    into pieces without holes, since a DXF face has none. An element whose
    geometry fails to evaluate is named by GlobalId and class on stderr,
    counted, and left out; the rest is written.

    Layers name what a face is, its class and its material, on the NCS/AIA
    names whose surface attributes dxf2sc knows:
      A-WALL-<class>-<material>  walls, curtain walls, window frames, plates
      A-GLAZ-<class>-<material>  faces styled transparent (transparency of
                                 0.5 and over) or styled or made of a
                                 material named glass, glazing, vitr, pane:
                                 glass (a window with no styles is all glass)
      A-DOOR-...                 doors
      A-FLOR-...                 the tops and edges of slabs (not roofs) and
                                 floor coverings
      A-CLNG-...                 faces facing down of slabs and roofs (the
                                 ceiling below them), ceiling coverings
      A-ROOF-...                 the tops and edges of roofs and roof slabs
      A-COLS-...                 columns, beams, members, footings, piles
      A-STRS-...                 stairs, ramps, railings
      A-FURN-...                 furniture
      M-EQPM-...                 distribution elements (ducts, pipes, ...)
      A-GENM-...                 anything else (proxies)
    e.g. A-WALL-IfcWall-Brick. The material is the element's own
    (IfcRelAssociatesMaterial; the thickest layer of a layer set), else
    the name of the surface style of the face.

    Light fixtures. IfcLightFixture instances (in IFC2X3, IfcFlowTerminal
    typed by IfcLightFixtureType) are INSERTs on layer E-LITE of a block
    of their own that holds their body: the faces that face down on
    E-LITE-EMIT-<material> (their lens, which dxf2circuit makes the
    fixture's area emitter), the others on E-LITE-<class>-<material>; a
    fixture with no body is a point emitter at its placement. The ATTRIBs
    are CIRCUIT and TYPE, which dxf2circuit reads, and NAME, GUID and
    SPACE. TYPE is the name of the fixture's type. CIRCUIT is the name of
    the IfcDistributionCircuit or IfcElectricalCircuit the fixture is
    assigned to, else of another system it is assigned to (not a zone),
    else the IfcSpace it is in (by containment, else by where it stands),
    else its storey. --schedule writes a luminaire schedule (.lum) with
    one type per fixture type: its lumens from the type's
    IfcLightSourceGoniometric (LuminousFlux), its colour from the
    source's LightColour, a spot distribution from an IfcLightSourceSpot's
    angles, else diffuse; a type with no flux in the model is left to
    dxf2circuit's default (1000 lm); and one circuit record per circuit,
    at level 1. A goniometric source's
    intensity table (IfcLightIntensityDistribution: type A, B or C, planes
    that LM-63 can store, angles in the file's plane angle unit, values in
    cd/lm) is written beside the schedule as an IES LM-63 file,
    SCHEDULE.TYPE.ies, which the type names (dxf2circuit then makes each
    fixture a point emitter with that distribution, 1 mm below its lens).

    Rooms and site. Each IfcSpace with a body is a closed LWPOLYLINE, its
    outline at its floor, on layer A-AREA-BNDY (flat, so dxf2poly makes no
    face of it), its name and long name as a TEXT on A-AREA-IDEN, a VIEW
    named after it from its middle at eye height (1.6 m) along its longer
    side, which dxf2template makes a viewpoint, and a GROUP of the
    entities of the elements that bound it (IfcRelSpaceBoundary, with the
    doors and windows that fill their openings; else the elements with a
    face within 5 cm of its outline, between its floor and top), its
    fixtures, outline and label, which dxf2template makes a group. The
    site's latitude and longitude (IfcSite) and true north (the model
    context's TrueNorth) are the header's $LATITUDE, $LONGITUDE and
    $NORTHDIRECTION, which dxf2circuit's daylight reads. The units are
    the IFC's length unit as $INSUNITS.

    On stderr: the schemas and units, the elements by class, the polygons
    and layers written and the triangles they came from, the fixtures by
    circuit and where the circuits came from, the fixture types' flux, the
    rooms and their area, the site, the failures and the time.

    Bad input, one line each: a file that is not IFC (not an ISO-10303-21
    file, ifcXML, a ZIP with no .ifc), a schema IfcOpenShell does not read,
    a file it cannot parse, federated files whose units or placement
    differ: exit 1. A model with no building element that has a body (or
    whose every element failed to evaluate): exit 3, as dxf2poly does for
    a drawing with no 3D geometry. A file that cannot be read: exit 4.

OPTIONS

FILES
    MODEL.ifc     an IFC file (STEP physical file, .ifc; an .ifczip holding
                  one); several are one federated model
    MODEL.dxf     R2013 DXF: MESH entities (XDATA IFC: GlobalId, class),
                  fixture INSERTs, space outlines, VIEWs and GROUPs; the
                  same IFC files and options always give the same bytes
    MODEL.lum     with --schedule: the fixture types, schemas/lum.md
    MODEL.T.ies   with --schedule: type T's intensity table, schemas/ies.md

EXAMPLES
    ifc2dxf office.ifc -o office.dxf
    ifc2dxf arch.ifc elec.ifc --schedule office.lum -o office.dxf
    ifc2dxf office.ifc | dxf2poly - > office.poly
    make path/to/MODEL.walk          (for a path/to/MODEL.ifc)

SEE ALSO
    dxf2poly(1), dxf2sc(1), dxf2circuit(1), dxf2template(1), plan2dxf(1),
    schemas/lum.md
"""
from __future__ import annotations

import os

from formats import lum
from walklib import cli
from walklib.ifc import dxfout, model

PROG = "ifc2dxf"

OPTIONS = [
    cli.Opt("inputs", nargs="+", metavar="MODEL.ifc",
            help="The IFC files of one building (- reads stdin)."),
    cli.Opt("-o", "--output", default="-", metavar="FILE",
            help="Where to write the DXF; - is stdout."),
    cli.Opt("--schedule", metavar="FILE.lum",
            help="Also write the fixture types as a luminaire schedule (.lum) there."),
    cli.Opt("--jobs", type=int, default=1, metavar="N",
            help="Threads of the geometry kernel (the output is the same bytes)."),
]


def _work(args, msgs: cli.Messages):
    if args.jobs < 1:
        raise cli.StageError("--jobs must be at least 1", cli.EXIT_USAGE)
    inputs = [cli.read_input(name) for name in args.inputs]
    files = [model.open_ifc(inp) for inp in inputs]
    m = model.read_model(files, [inp.name for inp in inputs], msgs, args.jobs)
    for gid, cls, why in m.failures[:20]:
        msgs.warn(f"{cls} {gid}: geometry failed ({why}); left out")
    if len(m.failures) > 20:
        msgs.warn(f"... and {len(m.failures) - 20} more elements whose geometry failed")
    data = dxfout.model_dxf(m)
    for line in model.describe(m):
        msgs.info(line)
    schedule = None
    photometry = []
    if args.schedule:
        stem = os.path.basename(args.schedule)
        stem = stem[:-4] if stem.lower().endswith(".lum") else stem
        types = {}
        for t in sorted(m.types.values(), key=lambda t: t.name):
            if t.lumens is None:
                continue
            distribution = t.distribution
            if t.table is not None:     # an LM-63 file of the table, beside the schedule
                name = f"{stem}.{model.layer_part(t.name) or 'type'}.ies"
                photometry.append((os.path.join(os.path.dirname(args.schedule), name),
                                   dxfout.ies_text(t.name, t.table)))
                distribution = {"kind": "ies", "file": name}
            types[t.name] = {"kind": "type", "type": t.name, "lumens": t.lumens,
                             "color": t.color or [1.0, 1.0, 1.0], "distribution": distribution}
        circuits = {f.circuit: {"kind": "circuit", "name": f.circuit, "level": 1.0}
                    for f in sorted(m.fixtures, key=lambda f: f.circuit)}
        own = cli.provenance_entry(PROG, args.argv, inputs)
        schedule = lum.dumps(lum.LumFile(types, circuits=circuits, provenance=[own]))
    cli.write_output(args.output, data)
    for path, text in photometry:
        cli.write_output(path, text)
    if schedule is not None:
        cli.write_output(args.schedule, schedule)
        msgs.info(f"{os.path.basename(args.schedule)}: "
                  f"{sum(1 for t in m.types.values() if t.lumens is not None)} fixture types")


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
