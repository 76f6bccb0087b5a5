"""The walkthrough compiler's shared library, in subpackages by concern that
mirror the paper's Figure 2 (Airey, Rohlf and Brooks 1990).

Floors, lowest first; a subpackage imports only from floors below its own
(and from formats/, floor 0, a leaf that imports nothing of the project):

    1  cli          the stage contract: options, man pages, messages, exit
                    codes, atomic output, provenance
       geom         plane frames, triangulation, plane union, rays, sequences
    2  dxf          the DXF entity walker, faces, surface materials
       repair       the .poly repair filters' shared steps
    3  visibility   subdivision, portals, PVS, the truth checks
       ifc          IFC models (IfcOpenShell) as the chain's DXF
       lighting     dicing, emitters, daylight, shooting, resampling, patches,
                    Mitsuba
    4  display      display build, refinement, rasteriser, camera, viewer
    5  measure      what the benchmarks and the report share
       diff         what changed between two files of the chain, by meaning
       dist         a heavy stage's shards as tasks of a Dask cluster, merged

stages/ sits on top: one thin program per transformation.
"""

__version__ = "0.1.0"

# The floor of each part of the library (tests/test_layout.py checks that
# no import goes up a floor or sideways on one).
FLOORS = {
    "formats": 0,
    "walklib.cli": 1, "walklib.geom": 1,
    "walklib.dxf": 2, "walklib.repair": 2,
    "walklib.visibility": 3, "walklib.lighting": 3, "walklib.ifc": 3,
    "walklib.display": 4,
    "walklib.measure": 5, "walklib.diff": 5, "walklib.dist": 5,
    "stages": 6,
}
