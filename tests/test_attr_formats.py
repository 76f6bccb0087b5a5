"""Round trips, byte determinism and rejection messages of sc, circuit, template,
scmap and lum, and the IES LM-63 reader on known tables."""
import math
import random

import pytest

from formats import circuit, ies, jsonl, lum, sc, scmap, template
from walklib.lighting import photometry
from walklib.dxf import materials
from formats.surfaces import Colour


def sample_sc():
    return sc.ScFile("m", [sc.Surface("B", [0.5, 0.5, 0.5], [0.4, 0.4, 0.4], rule="aci:7"),
                           sc.Surface("A", [0.1] * 3, [0.1] * 3, [0.8] * 3, opaque=False,
                                      rule="default:A-GLAZ")])


def sample_circuit():
    return circuit.CircuitFile("ft", [circuit.Circuit(0, "C01", "North", 1.0)], [
        circuit.Emitter(0, 0, "area", "2A", "troffer", 3200.0, [1, 1, 1],
                        {"kind": "diffuse"}, polygons=[3, 4]),
        circuit.Emitter(1, 0, "spot", "2B", "spot", 800.0, [1, 0.9, 0.8],
                        {"kind": "spot", "hotspot": 30.0, "falloff": 40.0, "exponent": 1.0},
                        position=[1, 2, 3], direction=[0, 0, -1])])


def sample_template():
    return template.TemplateFile("m", [
        {"kind": "group", "name": "desks", "polygons": [1, 2]},
        {"kind": "viewpoint", "name": "door", "eye": [0, 0, 1.6], "look_at": [5, 0, 1.6],
         "up": [0, 0, 1], "fov": 60.0},
        {"kind": "levels", "name": "default", "levels": {"C01": 1.0}}])


SCMAP = (b'{"format":"walkthrough.scmap","version":"1.0","provenance":[]}\n'
         b'{"name":"glass","layer":"A-GLAZ*","color":"#00ff00","surface":"GLASS",'
         b'"transmittance":[0.9,0.9,0.9],"opaque":false}\n'
         b'{"block":"DESK*","color":3,"reflectance":[0.3,0.3,0.3]}\n')
LUM = (b'{"format":"walkthrough.lum","version":"1.1","provenance":[]}\n'
       b'{"kind":"type","type":"t","lumens":3200.0,"color":[1.0,0.9,0.8],'
       b'"distribution":{"kind":"spot","hotspot":30.0,"falloff":45.0}}\n'
       b'{"kind":"assign","layer":"E-*","circuit":"C1","type":"t"}\n'
       b'{"kind":"circuit","name":"C1","level":0.5}\n')


@pytest.mark.parametrize("module, obj", [(sc, sample_sc()), (circuit, sample_circuit()),
                                         (template, sample_template())])
def test_round_trip_is_byte_identical(module, obj):
    data = module.dumps(obj)
    again = module.dumps(module.read(data, "x"))
    assert again == data
    assert module.summary(module.read(data, "x"))


@pytest.mark.parametrize("module, data", [(scmap, SCMAP), (lum, LUM)])
def test_hand_written_files_round_trip(module, data):
    assert module.dumps(module.read(data, "x")) == data
    assert module.summary(module.read(data, "x"))


def test_a_lum_of_version_1_0_still_reads_and_is_written_as_the_current_version():
    old = LUM.replace(b'"version":"1.1"', b'"version":"1.0"')
    assert lum.dumps(lum.read(old, "x")) == LUM


def test_sc_orders_by_name():
    assert [s.surface for s in sc.read(sc.dumps(sample_sc())).surfaces] == ["A", "B"]


def test_scmap_matching():
    m = scmap.read(SCMAP, "m.scmap")
    assert m.surface_for("a-glaz-ext", None, Colour(rgb=(0, 255, 0))) == "GLASS"
    assert m.surface_for("A-GLAZ", None, Colour(aci=3)) is None
    assert m.attributes_for("X", "DESK-7", Colour(aci=3))[1] == "m.scmap:3"
    assert m.attributes_for("X", None, Colour(aci=3)) is None
    assert m.attributes_for("OTHER", None, None, surface="GLASS")[1] == "glass"


def test_aci_reflectance_and_clamp_property():
    assert materials.aci_reflectance(7) == pytest.approx([0.8] * 3)
    rng = random.Random(7)
    for _ in range(200):
        rho = [rng.uniform(-0.5, 1.5) for _ in range(3)]
        out, clamped = materials.clamp_reflectance(rho)
        assert all(0.0 <= c <= materials.RHO_MAX for c in out)
        assert clamped == any(c < 0 or c > materials.RHO_MAX for c in rho)


@pytest.mark.parametrize("module, data, where", [
    (sc, b'{"format":"walkthrough.sc","version":"2.0"}\n', "x:1: field 'version'"),
    (sc, sc.dumps(sample_sc()).replace(b'"opaque":false', b'"opaque":0'), "x:2: field 'opaque'"),
    (circuit, circuit.dumps(sample_circuit()).replace(b'"polygons":[3,4],', b''),
     "x:3: must contain ['polygons']"),
    (circuit, circuit.dumps(sample_circuit()).replace(b'"circuit":0,"type":"spot"',
                                                      b'"circuit":5,"type":"spot"'),
     "x:4: field 'circuit'"),
    (template, template.dumps(sample_template()).replace(b'"fov":60.0', b'"fov":200'),
     "x:2: field 'fov'"),
    (scmap, SCMAP.replace(b'"color":3', b'"color":300'), "x:3: field 'color'"),
    (lum, LUM.replace(b'"type":"t"}', b'"type":"nope"}'), "x:3: field 'type'"),
    (lum, LUM.replace(b'"level":0.5', b'"level":2'), "x:4: field 'level'"),
])
def test_rejections_name_file_line_field(module, data, where):
    with pytest.raises(jsonl.FormatError) as exc:
        module.read(data, "x")
    assert str(exc.value).startswith(where)


def lambert_ies(i0=100.0, step=5, horizontal=(0,)):
    vertical = list(range(0, 91, step))
    rows = "\n".join(" ".join(f"{i0 * math.cos(math.radians(a)):.6f}" for a in vertical)
                     for _ in horizontal)
    return ("IESNA:LM-63-1995\n[TEST] lambert\n[MANUFAC] nobody\nTILT=NONE\n"
            f"1 -1 1 {len(vertical)} {len(horizontal)} 1 2 0.6 0.6 0.0\n1.0 1 50\n"
            + " ".join(map(str, vertical)) + "\n" + " ".join(map(str, horizontal)) +
            "\n" + rows + "\n").encode()


def test_ies_lambertian_table():
    f = ies.read(lambert_ies(), "l.ies")
    assert f.standard == "LM-63-1995" and f.keywords["TEST"] == "lambert"
    assert (f.lamps, f.lumens_per_lamp, f.units_type) == (1, -1.0, 2)
    assert f.candela[0][0] == 100.0 and f.candela[0][-1] == pytest.approx(0.0, abs=1e-9)
    # A Lambertian emitter of peak I0 sends pi I0 lumens into its hemisphere
    assert photometry.flux(f.record()) == pytest.approx(math.pi * 100.0, rel=2e-3)
    quadrants = ies.read(lambert_ies(horizontal=(0, 45, 90)), "q.ies")
    assert photometry.flux(quadrants.record()) == pytest.approx(photometry.flux(f.record()))


@pytest.mark.parametrize("text, where", [
    (lambert_ies().replace(b"TILT=NONE", b"TILT=INCLUDE"), "t.ies:5: field 'tilt_angle_count'"),
    (lambert_ies().replace(b"1.0 1 50", b"1.0 x 50"), "t.ies:6: field 'future_use'"),
    (lambert_ies()[:-20], "t.ies:"),
    (lambert_ies() + b"7\n", "t.ies:10"),
    (b"just text\n", "t.ies: field 'TILT'"),
])
def test_ies_rejections(text, where):
    with pytest.raises(jsonl.FormatError) as exc:
        ies.read(text, "t.ies")
    assert str(exc.value).startswith(where)
