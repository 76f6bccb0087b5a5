"""dxf2sc: the precedence of map rules, true colours, default rules and ACI colours."""
import ezdxf
import numpy as np
import pytest

from formats import poly, sc, scmap
from stages import dxf2sc
from walklib import cli
from walklib.dxf import surfaces
from formats.surfaces import Colour

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
MAP = (b'{"format":"walkthrough.scmap","version":"1.0","provenance":[]}\n'
       b'{"name":"clear-glass","layer":"A-GLAZ","reflectance":[0.1,0.1,0.1],'
       b'"transmittance":[0.9,0.9,0.9]}\n'
       b'{"layer":"PAINT","block":"DESK*","surface":"DESKTOP","reflectance":[0.3,0.2,0.1]}\n')


def make_poly(surfaces, blocks=None) -> poly.PolyFile:
    polys = []
    for i, name in enumerate(surfaces):
        source = {"handle": f"{i + 10:X}", "type": "3DFACE", "layer": name.split(":")[0]}
        if blocks and blocks[i]:
            source.update(path="2A", block=blocks[i])
        polys.append(poly.Polygon(i, name, SQUARE, np.array([0, 0, 1.0]), source))
    return poly.PolyFile("m", polys)


def colours():
    return {"a-glaz": Colour(aci=5), "fab": Colour(rgb=(200, 100, 50)),
            "paint": Colour(aci=7), "a-wall": Colour(aci=7)}


def attrs(pf, user_map=None):
    msgs = cli.Messages("dxf2sc", quiet=True)
    return surfaces.surface_attributes(pf, colours(), user_map, msgs, []).by_name(), msgs


def test_glazing_layer_is_transparent_glass():
    s, _ = attrs(make_poly(["A-GLAZ"]))
    assert s["A-GLAZ"].opaque is False
    assert s["A-GLAZ"].transmittance[0] > 0.5
    assert s["A-GLAZ"].rule.startswith("default:A-GLAZ")


def test_true_colour_layer_is_measured_reflectance():
    s, _ = attrs(make_poly(["FAB"]))
    assert s["FAB"].reflectance == pytest.approx([200 / 255, 100 / 255, 50 / 255])
    assert s["FAB"].rule == "truecolor:layer"


def test_layers_named_as_glass_are_glass_tinted_by_their_true_colour():
    """Radiance conversions name glass GlDay, GlView; others Glass, Glazing, Window;
    a frame, sill or door of a window is not glass, nor is a Glulam beam."""
    names = ["GlDay", "Gl_South", "Window-Glass", "GLAZING", "WindowFrame", "Window_Sill",
             "Glulam", "GLASSDOOR"]
    pf = make_poly(names)
    styles = dict(colours(), glday=Colour(rgb=(167, 167, 150)))
    msgs = cli.Messages("dxf2sc", quiet=True)
    s = surfaces.surface_attributes(pf, styles, None, msgs, []).by_name()
    for name in names[:4]:
        assert s[name].opaque is False and s[name].transmittance[0] > 0.5, name
        assert s[name].reflectance[0] + s[name].transmittance[0] <= 1.0, name
    for name in names[4:]:
        assert s[name].opaque is True and max(s[name].transmittance) == 0.0, name
    # A true colour on glass tints what it passes on and leaves its reflectance
    assert s["GlDay"].reflectance == pytest.approx([0.08] * 3)
    assert s["GlDay"].transmittance == pytest.approx([0.8, 0.8, 0.8 * 150 / 167])
    assert s["GlDay"].rule == "truecolor:layer:tint; name:glass"


def test_aci7_is_white_paint_and_energyplus_143_is_glass():
    s, _ = attrs(make_poly(["PAINT", "PAINT:aci143"]))
    assert s["PAINT"].reflectance == pytest.approx([0.8, 0.8, 0.8])
    assert s["PAINT:aci143"].opaque is False
    assert s["PAINT:aci143"].rule.startswith("energyplus:window")


def test_map_rule_beats_defaults_and_names_its_rule():
    user_map = scmap.read(MAP, "finish.scmap")
    s, _ = attrs(make_poly(["A-GLAZ", "DESKTOP"], [None, "DESK-1"]), user_map)
    assert s["A-GLAZ"].reflectance == [0.1, 0.1, 0.1]
    assert s["A-GLAZ"].transmittance == [0.9, 0.9, 0.9]
    assert s["A-GLAZ"].opaque is False          # not set by the map: from the default rule
    assert s["A-GLAZ"].rule == "map:clear-glass; default:A-GLAZ; aci:5"
    assert s["DESKTOP"].reflectance == [0.3, 0.2, 0.1]
    assert s["DESKTOP"].rule.startswith("map:finish.scmap:3")


def test_reflectance_one_is_clamped_and_counted():
    s, msgs = attrs(make_poly(["X:rgbFFFFFF", "PAINT"]))
    assert s["X:rgbFFFFFF"].reflectance == [0.95, 0.95, 0.95]
    assert msgs.warnings == {"surfaces with reflectance clamped to 0.95": 1}


def test_surface_split_between_rules_is_counted():
    user_map = scmap.read(MAP, "m.scmap")
    _, msgs = attrs(make_poly(["PAINT", "PAINT"], [None, "DESK-2"]),
                    scmap.ScMap([r for r in user_map.rules if "block" in r.fields]))
    assert sum(msgs.warnings.values()) == 1


def _files(tmp_path):
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 6
    doc.layers.add("A-GLAZ", color=5)
    doc.layers.add("FAB").rgb = (200, 100, 50)
    doc.saveas(tmp_path / "m.dxf")
    (tmp_path / "m.poly").write_bytes(poly.dumps(make_poly(["A-GLAZ", "FAB", "Q:aci7"])))
    (tmp_path / "m.scmap").write_bytes(MAP)
    return [str(tmp_path / n) for n in ("m.dxf", "m.poly")]


def test_main_writes_a_deterministic_readable_sc(tmp_path, capsys):
    args = _files(tmp_path) + ["--map", str(tmp_path / "m.scmap")]
    assert dxf2sc.main(args) == 0
    first = capsys.readouterr()
    assert dxf2sc.main(args) == 0
    assert capsys.readouterr().out == first.out
    out = sc.read(first.out.encode(), "m.sc")
    assert [s.surface for s in out.surfaces] == ["A-GLAZ", "FAB", "Q:aci7"]
    assert out.provenance[-1]["program"] == "dxf2sc"
    assert len(out.provenance[-1]["inputs"]) == 3
    assert first.err.startswith("dxf2sc: 3 surfaces")


def test_main_bad_map_names_file_line_field(tmp_path, capsys):
    args = _files(tmp_path)
    (tmp_path / "bad.scmap").write_bytes(MAP + b'{"layer":"X","reflectance":[2,0,0]}\n')
    assert dxf2sc.main(args + ["--map", str(tmp_path / "bad.scmap")]) == cli.EXIT_DATA
    out = capsys.readouterr()
    assert out.out == ""
    assert "bad.scmap:4: field 'reflectance" in out.err


def test_help_is_a_man_page(capsys):
    assert dxf2sc.main(["--help"]) == 0
    page = capsys.readouterr().out
    for section in ("NAME", "SYNOPSIS", "DESCRIPTION", "OPTIONS", "--map", "EXIT STATUS"):
        assert section in page
