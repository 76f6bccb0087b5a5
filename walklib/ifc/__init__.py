"""The IFC front end: building information models (IFC2X3, IFC4, IFC4X3,
read by IfcOpenShell) turned into the 3D DXF the rest of the chain reads
(ifc2dxf). `model` reads one or several IFC files of one building, checks
that they share units and placement, evaluates each element's geometry
with its openings cut by the geometry kernel, merges coplanar triangles
back into polygons and names the layers from the element's class and
material on the NCS/AIA names dxf2sc knows; it finds the light fixtures,
their circuits and photometry, the rooms (IfcSpace) and the site. `dxfout`
writes all of it as a DXF drawing, the same bytes for the same model.

Floor 3: may import formats, walklib.cli, walklib.geom and walklib.dxf (its
deterministic DXF writing, walklib.dxf.drawing).
"""
