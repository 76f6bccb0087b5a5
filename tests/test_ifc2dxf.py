"""ifc2dxf: building information models the project writes itself (samples/ifc/
generate.py, IfcOpenShell's authoring API) as the chain's DXF.

The model is one room, 5 x 4 m on the wall centre lines, walls 0.2 m thick
and 2.8 m high, each with a door (0.9 x 2.1 m) and a window (1.2 x 1.2 m)
in an opening; floor and roof slabs; one space; four fixtures on two
circuits; in IFC2X3, IFC4 and IFC4X3. Known answers: the walls' long faces cover
their gross area less the openings exactly (2 x (2 x 5.2 + 2 x 3.8) x 2.8
less 4 x (0.9 x 2.1 + 1.2 x 1.2), both sides), the panes' faces 2 x 4 x
1.08^2, no wall face covers a door's or window's middle; units, site and
rooms where the chain reads them; the chain lights it on two circuits.
"""
from __future__ import annotations

import zipfile

import ezdxf
import numpy as np
import pytest

from formats import circuit, poly, sc, template
from samples.ifc import generate
from stages import dxf2circuit, dxf2poly, dxf2sc, dxf2template, ifc2dxf
from walklib.geom.polygon import newell_normal, polygon_area
from walklib.lighting import daylight

WALL_FACES = 2.0 * ((2 * 5.2 + 2 * 3.8) * 2.8 - 4 * (0.9 * 2.1 + 1.2 * 1.2))
PANES = 2.0 * 4 * (1.2 - 2 * generate.FRAME) ** 2
SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3")


def _run(capsys, *argv) -> tuple[int, str]:
    capsys.readouterr()
    status = ifc2dxf.main([str(a) for a in argv])
    return status, capsys.readouterr().err


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """schema -> (folder, IFC path, DXF path, stderr) of the small model."""
    folder = tmp_path_factory.mktemp("ifc")
    out = {}
    for schema in SCHEMAS:
        ifc = folder / f"{schema.lower()}.ifc"
        ifc.write_bytes(generate.build(schema))
        dxf = folder / f"{schema.lower()}.dxf"
        status = ifc2dxf.main([str(ifc), "-o", str(dxf), "--schedule",
                               str(folder / f"{schema.lower()}.lum"), "-q"])
        assert status == 0
        out[schema] = (folder, ifc, dxf)
    return out


def _faces(doc, prefix: str):
    """(layer, polygon) of every MESH face on layers that start with prefix."""
    out = []
    for e in doc.modelspace().query("MESH"):
        if e.dxf.layer.startswith(prefix):
            v = np.array([tuple(p) for p in e.vertices])
            out += [(e.dxf.layer, v[list(f)]) for f in e.faces]
    return out


def _inside(point, polygon) -> bool:
    """Whether a point on a polygon's plane lies inside it (crossings in its best 2D axes)."""
    n = newell_normal(polygon)
    drop = int(np.argmax(np.abs(n)))
    keep = [i for i in range(3) if i != drop]
    p, q = polygon[:, keep], np.asarray(point)[keep]
    inside = False
    for a, b in zip(p, np.roll(p, -1, axis=0)):
        if (a[1] > q[1]) != (b[1] > q[1]):
            x = a[0] + (q[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            inside ^= q[0] < x
    return inside


@pytest.mark.parametrize("schema", SCHEMAS)
def test_layers_holes_and_glass(models, schema):
    _, _, dxf = models[schema]
    doc = ezdxf.readfile(str(dxf))
    layers = {layer.dxf.name for layer in doc.layers}
    wall_class = "IfcWallStandardCase" if schema == "IFC2X3" else "IfcWall"
    fixture_class = "IfcFlowTerminal" if schema == "IFC2X3" else "IfcLightFixture"
    for expected in (f"A-WALL-{wall_class}-Brick", "A-GLAZ-IfcWindow-Glass",
                     "A-WALL-IfcWindow-Aluminium", "A-DOOR-IfcDoor-Timber",
                     "A-FLOR-IfcSlab-Concrete", "A-CLNG-IfcSlab-Concrete",
                     "A-ROOF-IfcSlab-Concrete", "E-LITE-EMIT-Luminaire",
                     f"E-LITE-{fixture_class}-Luminaire", "A-AREA-BNDY"):
        assert expected in layers, (expected, sorted(layers))
    walls = _faces(doc, "A-WALL-IfcWall")
    area = 0.0
    for e in doc.modelspace().query("MESH"):
        if not e.dxf.layer.startswith("A-WALL-IfcWall"):
            continue
        v = np.array([tuple(p) for p in e.vertices])
        across = 1 if np.ptp(v[:, 0]) > np.ptp(v[:, 1]) else 0   # x walls face +-y
        # the wall's two long faces (its ends and the openings' reveals face other ways)
        area += sum(polygon_area(v[list(f)]) for f in e.faces
                    if abs(newell_normal(v[list(f)])[across]) > 0.999)
    assert area == pytest.approx(WALL_FACES, rel=1e-9)
    # no polygon of a wall covers a pane's middle in the wall's two face planes
    panes = _faces(doc, "A-GLAZ")
    middles = [p.mean(axis=0) for _, p in panes if polygon_area(p) > 0.5]
    assert len(middles) == 8
    for _, p in walls:
        n = newell_normal(p)
        for middle in middles:
            offset = float(np.dot(n, middle - p[0]))
            if abs(offset) < 0.11:
                assert not _inside(middle - offset * n, p), (p, middle)
    big = [p for _, p in panes if polygon_area(p) > 0.5]
    assert sum(polygon_area(p) for p in big) == pytest.approx(PANES, rel=1e-9)
    assert doc.header["$INSUNITS"] == 6


@pytest.mark.parametrize("schema", SCHEMAS)
def test_fixtures_circuits_site_and_rooms(models, schema):
    folder, _, dxf = models[schema]
    doc = ezdxf.readfile(str(dxf))
    inserts = doc.modelspace().query("INSERT")
    attribs = [{a.dxf.tag: a.dxf.text for a in i.attribs} for i in inserts]
    assert sorted(a["CIRCUIT"] for a in attribs) == ["C1", "C1", "C2", "C2"]
    assert {a["TYPE"] for a in attribs} == {"Panel-600"}
    assert {a["SPACE"] for a in attribs} == {"101 Office"}
    # each fixture's lens faces down, under the ceiling at 2.8 m
    for i in inserts:
        lens = [e for e in doc.blocks[i.dxf.name] if e.dxf.layer == "E-LITE-EMIT-Luminaire"]
        assert len(lens) == 1
        v = np.array([tuple(p) for p in lens[0].vertices]) + np.array(tuple(i.dxf.insert))
        assert np.allclose(v[:, 2], 2.8 - generate.FIXTURE_GAP - generate.FIXTURE[2])
        n = newell_normal(v[list(list(lens[0].faces)[0])])
        assert n[2] < -0.99 * np.linalg.norm(n)
    (lat, lon), north, where = daylight.site_of(doc)
    assert (lat, lon, where) == (pytest.approx(52.52), pytest.approx(13.40),
                                 "$LATITUDE/$LONGITUDE")
    assert north == pytest.approx(generate.TRUE_NORTH_DEG)
    assert [v.dxf.name for v in doc.views] == ["101_Office"]
    view = doc.views.get("101_Office")
    eye = np.array(tuple(view.dxf.target)) + np.array(tuple(view.dxf.direction))
    assert eye == pytest.approx([2.5, 2.0, 1.6])
    group = doc.groups.get("101_Office")
    layers = {e.dxf.layer.split("-")[1] for e in group}
    assert {"WALL", "FLOR", "CLNG", "LITE", "AREA"} <= layers
    schedule = (folder / f"{schema.lower()}.lum").read_text().splitlines()
    assert '"type":"Panel-600","lumens":3000.0' in schedule[1]


def test_the_chain_lights_it(models, tmp_path, capsys):
    """dxf2poly, dxf2sc, dxf2circuit and dxf2template take the DXF: two circuits of two
    emitters each, the type's 3,000 lm each with its IES table (the model's cosine
    distribution), 1 mm below the lens, aiming down; glass transmits. Without the
    schedule the lenses are area emitters of dxf2circuit's default flux."""
    folder, _, dxf = models["IFC4"]
    p, s, c, t = (tmp_path / f"m.{e}" for e in ("poly", "sc", "circuit", "template"))
    assert dxf2poly.main([str(dxf), "-o", str(p), "-q"]) == 0
    assert dxf2sc.main([str(dxf), str(p), "-o", str(s), "-q"]) == 0
    assert dxf2circuit.main(["--schedule", str(folder / "ifc4.lum"), str(dxf), str(p), str(s),
                             "-o", str(c), "-q"]) == 0
    assert dxf2template.main(["--circuit", str(c), str(dxf), str(p), "-o", str(t), "-q"]) == 0
    surfaces = sc.read(s.read_bytes(), str(s)).by_name()
    assert surfaces["A-GLAZ-IfcWindow-Glass"].transmittance[0] > 0.5
    assert surfaces["A-CLNG-IfcSlab-Concrete"].reflectance[0] == pytest.approx(0.8)
    assert surfaces["E-LITE-EMIT-Luminaire"].emitter
    cf = circuit.read(c.read_bytes(), str(c))
    assert [x.name for x in cf.circuits] == ["C1", "C2"]
    lens_z = 2.8 - generate.FIXTURE_GAP - generate.FIXTURE[2]
    for x in cf.circuits:
        emitters = [e for e in cf.emitters if e.circuit == x.id]
        assert len(emitters) == 2 and {e.type for e in emitters} == {"point"}
        assert {e.distribution["kind"] for e in emitters} == {"ies"}
        assert sum(e.lumens for e in emitters) == pytest.approx(6000.0)
        for e in emitters:
            assert e.position[2] == pytest.approx(lens_z - 0.001)
            assert e.direction == pytest.approx([0.0, 0.0, -1.0])
    table = (folder / "ifc4.Panel-600.ies").read_text().splitlines()
    candela = [float(v) for v in table[-1].split()]
    gammas = np.radians([float(v) for v in table[-3].split()])
    assert candela == pytest.approx(3000.0 / np.pi * np.cos(gammas), abs=1e-3)
    assert dxf2circuit.main([str(dxf), str(p), str(s), "-o", str(c), "-q"]) == 0
    plain = circuit.read(c.read_bytes(), str(c))
    assert {e.type for e in plain.emitters} == {"area"} and len(plain.emitters) == 4
    pf = poly.read(p.read_bytes(), str(p))
    assert pf.units == "m"
    tf = template.read(t.read_bytes(), str(t))
    assert "101_Office" in {r["name"] for r in tf.of_kind("viewpoint")}
    (group,) = tf.of_kind("group")
    ids = set(group["polygons"])
    # the room's group: its walls, floor, ceiling and fixtures, not the roof's top
    assert {pf.polygons[i].surface.split("-")[1] for i in range(len(pf.polygons))
            if pf.polygons[i].id in ids} >= {"WALL", "FLOR", "CLNG", "GLAZ", "DOOR", "LITE"}


def test_same_bytes_units_and_federation(models, tmp_path, capsys):
    folder, ifc, dxf = models["IFC4"]
    assert generate.build("IFC4") == ifc.read_bytes()      # the sample is the same bytes too
    again = tmp_path / "again.dxf"
    assert _run(capsys, ifc, "--jobs", 2, "-o", again)[0] == 0
    assert again.read_bytes() == dxf.read_bytes()
    # millimetres: $INSUNITS 4, every coordinate a thousand times the metres'
    mm = tmp_path / "mm.ifc"
    mm.write_bytes(generate.build("IFC4", unit="mm"))
    assert _run(capsys, mm, "-o", tmp_path / "mm.dxf")[0] == 0
    doc_m, doc_mm = ezdxf.readfile(str(dxf)), ezdxf.readfile(str(tmp_path / "mm.dxf"))
    assert doc_mm.header["$INSUNITS"] == 4
    area = {d: sum(polygon_area(p) for _, p in _faces(d, "A-WALL-IfcWall")) for d in (doc_m, doc_mm)}
    assert area[doc_mm] == pytest.approx(1e6 * area[doc_m], rel=1e-9)
    # the architectural and electrical files of one building: the whole model's drawing
    arch, elec = tmp_path / "arch.ifc", tmp_path / "elec.ifc"
    arch.write_bytes(generate.build("IFC4", part="arch"))
    elec.write_bytes(generate.build("IFC4", part="elec"))
    status, err = _run(capsys, arch, elec, "-o", tmp_path / "fed.dxf")
    assert status == 0, err
    fed = ezdxf.readfile(str(tmp_path / "fed.dxf"))
    assert len(fed.modelspace().query("INSERT")) == 4
    assert [v.dxf.name for v in fed.views] == ["101_Office"]     # both files' space: one room
    assert {a.dxf.text for i in fed.modelspace().query("INSERT") for a in i.attribs
            if a.dxf.tag == "SPACE"} == {"101 Office"}
    # the same file twice: each element once
    status, err = _run(capsys, ifc, ifc, "-o", tmp_path / "twice.dxf")
    assert status == 0 and "18 elements found again" in err
    assert (tmp_path / "twice.dxf").read_bytes() == dxf.read_bytes()
    assert sorted(e.dxf.layer for e in fed.modelspace().query("MESH")) == \
        sorted(e.dxf.layer for e in doc_m.modelspace().query("MESH"))
    # ... refused when their units or placement differ
    elec_mm = tmp_path / "elec-mm.ifc"
    elec_mm.write_bytes(generate.build("IFC4", part="elec", unit="mm"))
    status, err = _run(capsys, arch, elec_mm, "-o", tmp_path / "no.dxf")
    assert status == 1 and err.count("\n") == 1 and "different length units (m and mm)" in err
    moved = tmp_path / "moved.ifc"
    moved.write_bytes(generate.build("IFC4", part="elec", site_at=(10.0, 0.0, 0.0)))
    status, err = _run(capsys, arch, moved, "-o", tmp_path / "no.dxf")
    assert status == 1 and err.count("\n") == 1 and "place their sites differently" in err, err
    assert not (tmp_path / "no.dxf").exists()


def test_bad_input_one_line_each(models, tmp_path, capsys):
    _, ifc, _ = models["IFC4"]
    out = tmp_path / "out.dxf"
    not_ifc = tmp_path / "plan.ifc"
    not_ifc.write_text("0\nSECTION\n2\nHEADER\n0\nENDSEC\n0\nEOF\n")
    status, err = _run(capsys, not_ifc, "-o", out)
    assert (status, err.count("\n")) == (1, 1) and "not an IFC file" in err
    for name, data, why in (("xml.ifc", b'<?xml version="1.0"?>\n<ifcXML/>\n', "ifcXML"),
                            ("cut.ifc", ifc.read_bytes()[:3000], "truncated"),
                            ("empty.ifc", b"", "not an IFC file")):
        (tmp_path / name).write_bytes(data)
        status, err = _run(capsys, tmp_path / name, "-o", out)
        assert (status, err.count("\n")) == (1, 1) and why in err, err
    # an .ifczip holding the model, and the model on stdin: the same drawing
    with zipfile.ZipFile(tmp_path / "m.ifczip", "w") as z:
        z.write(ifc, "model/m.ifc")
    assert _run(capsys, tmp_path / "m.ifczip", "-o", out)[0] == 0
    assert out.read_bytes() == models["IFC4"][2].read_bytes()
    out.unlink()
    unknown = tmp_path / "ifc9.ifc"
    unknown.write_text(ifc.read_text().replace("FILE_SCHEMA(('IFC4'))", "FILE_SCHEMA(('IFC9'))"))
    status, err = _run(capsys, unknown, "-o", out)
    assert (status, err.count("\n")) == (1, 1) and "schema 'IFC9'" in err
    status, err = _run(capsys, tmp_path / "missing.ifc", "-o", out)
    assert (status, err.count("\n")) == (4, 1)
    empty2 = tmp_path / "site.ifc"
    empty2.write_bytes(generate.Writer("IFC4").finish())    # a project, a site, a building
    status, err = _run(capsys, empty2, "-o", out)
    assert (status, err.count("\n")) == (3, 1) and "no building elements" in err, err
    assert not out.exists()
    # an element whose geometry fails: named, counted, the rest written
    broken = tmp_path / "broken.ifc"
    text = ifc.read_text()
    profile = next(x for x in text.splitlines()       # the first wall's: 0.2 m across
                   if "IFCRECTANGLEPROFILEDEF" in x and x.endswith(",0.2);"))
    head, _, _ = profile[:-len(",0.2);")].rpartition(",")
    broken.write_text(text.replace(profile, head + ",0.,0.2);"))
    status, err = _run(capsys, broken, "-o", out)
    assert status == 0
    failed = [x for x in err.splitlines() if "geometry failed (" in x]
    assert len(failed) == 1 and "IfcWall" in failed[0]
    assert "1 elements whose geometry failed" in err
    doc = ezdxf.readfile(str(out))
    assert len({e.get_xdata("IFC")[0].value for e in doc.modelspace().query("MESH")
                if e.dxf.layer.startswith("A-WALL-IfcWall")}) == 3


def test_help_reads_like_a_man_page(capsys):
    assert ifc2dxf.main(["--help"]) == 0
    text = capsys.readouterr().out
    for section in ("NAME", "SYNOPSIS", "DESCRIPTION", "OPTIONS", "FILES", "EXAMPLES",
                    "EXIT STATUS", "SEE ALSO", "--schedule", "--jobs"):
        assert section in text
