"""The DXF front end: the one walk over a drawing's entities that every
dxf2* stage shares (dxfscene), raw faces cleaned into planar simple
polygons (faces), and colours, layers and rules turned into surface
materials with the built-in NCS/AIA defaults (materials,
ncs_defaults.scmap); 2D floor plans made 3D (plan, with its layer rules
plan_defaults.planmap), drawings written the same way every time
(drawing), and the parse cache that lets the four dxf2* programs parse a
drawing once (cache), with the cycle collector held off while a
drawing's objects are made (gcpause).

Floor 2: may import formats, walklib.cli, walklib.geom.
"""
