"""Photometry: IES LM-63 types A, B, C and EULUMDAT read, checked against their own
numbers and against closed forms, and lit by radiosity as the tables say."""
import os

import ezdxf
import numpy as np
import pytest

from formats import circuit, ies, jsonl, ldt, poly, sc
from samples import photometry as sp
from stages import dxf2circuit, dxf2poly, dxf2sc
from walklib.lighting import emitters, patches, photometry

WASHER_H = np.arange(0.0, 90.01, 2.5)         # types A and B: lateral symmetry


def table_of(text: str, name: str = "t.ies") -> dict:
    module = ldt if name.endswith(".ldt") else ies
    return module.read(text.encode(), name).record()


def sphere(n=4000, seed=0):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]


def side_washer(dl, dw, dn):      # towards +W: symmetric about the C90-C270 plane
    return np.maximum(0.0, dn) * (1.0 + dw)


def cross_lens(dl, dw, dn):       # brighter along L both ways: symmetric about both planes
    return np.maximum(0.0, dn) * (1.0 + dl * dl)


def skewed(dl, dw, dn):           # no symmetry at all
    return np.maximum(0.0, dn) * (1.0 + 0.5 * dl + 0.3 * dw)


side_washer.flux_per_peak = skewed.flux_per_peak = np.pi
cross_lens.flux_per_peak = 1.25 * np.pi

FILES = {
    "lambert C": (sp.lambertian, lambda: sp.ies_text(sp.lambertian, "C")),
    "lambert C quadrants": (sp.lambertian, lambda: sp.ies_text(
        sp.lambertian, "C", horizontal=[0.0, 30.0, 60.0, 90.0])),
    "spot C 0..360": (sp.spot(6.0), lambda: sp.ies_text(
        sp.spot(6.0), "C", horizontal=np.arange(0.0, 360.01, 30.0))),
    "washer C 0..180": (sp.wall_washer, lambda: sp.ies_text(
        sp.wall_washer, "C", horizontal=np.arange(0.0, 180.01, 5.0))),
    "washer C 0..360": (sp.wall_washer, lambda: sp.ies_text(
        sp.wall_washer, "C", horizontal=np.arange(0.0, 360.01, 5.0))),
    "washer B": (sp.wall_washer, lambda: sp.ies_text(sp.wall_washer, "B", horizontal=WASHER_H)),
    "washer B full": (sp.wall_washer, lambda: sp.ies_text(
        sp.wall_washer, "B", horizontal=np.arange(-90.0, 90.01, 2.5))),
    "washer A": (sp.wall_washer, lambda: sp.ies_text(sp.wall_washer, "A", horizontal=WASHER_H)),
    "spot B": (sp.spot(6.0), lambda: sp.ies_text(sp.spot(6.0), "B", horizontal=WASHER_H)),
    "lambert ldt 1": (sp.lambertian, lambda: sp.ldt_text(sp.lambertian, 1)),
    "washer ldt 0": (sp.wall_washer, lambda: sp.ldt_text(sp.wall_washer, 0, c_step=5.0)),
    "washer ldt 2": (sp.wall_washer, lambda: sp.ldt_text(sp.wall_washer, 2, c_step=5.0)),
    "spot ldt 4": (sp.spot(6.0), lambda: sp.ldt_text(sp.spot(6.0), 4)),
    "lambert ldt 3": (sp.lambertian, lambda: sp.ldt_text(sp.lambertian, 3)),
    "side washer C 90..270": (side_washer, lambda: sp.ies_text(
        side_washer, "C", horizontal=np.arange(90.0, 270.01, 5.0))),
    "side washer ldt 3": (side_washer, lambda: sp.ldt_text(side_washer, 3, c_step=5.0)),
    "cross lens C quadrant": (cross_lens, lambda: sp.ies_text(
        cross_lens, "C", horizontal=np.arange(0.0, 90.01, 5.0))),
    "cross lens ldt 4": (cross_lens, lambda: sp.ldt_text(cross_lens, 4, c_step=5.0)),
    "cross lens A full": (cross_lens, lambda: sp.ies_text(
        cross_lens, "A", horizontal=np.arange(-90.0, 90.01, 2.5))),
    "skewed ldt 0": (skewed, lambda: sp.ldt_text(skewed, 0, c_step=5.0)),
    "skewed B full": (skewed, lambda: sp.ies_text(skewed, "B", horizontal=np.arange(
        -90.0, 90.01, 2.5))),
}


@pytest.mark.parametrize("key", sorted(FILES))
def test_each_kind_gives_its_closed_form_flux_and_intensity(key):
    shape, text = FILES[key]
    table = table_of(text(), "t.ldt" if "ldt" in key else "t.ies")
    # The table integrates to the 1000 lm the distribution sends in closed form
    assert photometry.flux(table) == pytest.approx(sp.LUMENS, rel=3e-3)
    # Its intensity in any direction is the closed form's, whatever the type
    d = sphere()
    theta = np.degrees(np.arccos(d[:, 2]))
    phi = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    want = sp.peak(shape) * shape(d[:, 0], d[:, 1], d[:, 2])
    got = photometry.intensity(theta, phi, table)
    assert np.abs(got - want).max() <= 0.01 * want.max()


def test_the_declared_flux_is_checked_both_ways():
    relative = table_of(sp.ies_text(sp.lambertian, efficiency=0.8))      # 1250 lm of lamps
    got, want, _, agrees = photometry.flux_check(relative, 0.05)
    assert want == pytest.approx(1250.0) and got == pytest.approx(1000.0, rel=1e-3) and agrees
    # An LM-63 luminaire may send less than its lamps, never more
    assert not photometry.flux_check(table_of(sp.ies_text(sp.lambertian, efficiency=1.2)),
                                     0.05)[3]
    assert photometry.flux_check(table_of(sp.ies_text(sp.lambertian)), 0.05)[1] is None
    # EULUMDAT declares the luminaire's flux (lamps x LOR): both ways
    good = table_of(sp.ldt_text(sp.lambertian, 1, lor=80.0), "t.ldt")
    assert photometry.flux_check(good, 0.01)[3]
    wrong = good | {"lor": 70.0}
    assert photometry.flux(wrong) == pytest.approx(sp.LUMENS, rel=1e-3)
    assert not photometry.flux_check(wrong, 0.05)[3]
    assert photometry.flux_check(wrong, 0.2)[3]


def test_multiplier_ballast_and_lamps_are_read():
    text = sp.ies_text(sp.lambertian, multiplier=2.5, efficiency=0.5, standard="IESNA:LM-63-1995")
    text = text.replace("\n1 2000 2.5", "\n2 1000 2.5").replace("1.0 1.0 20", "0.9 0.95 40")
    table = table_of(text)
    assert (table["lamps"], table["lumens_per_lamp"], table["multiplier"]) == (2, 1000.0, 2.5)
    assert photometry.flux(table) == pytest.approx(sp.LUMENS, rel=1e-3)   # values x 2.5
    assert photometry.declared(table)[0] == pytest.approx(5000.0)
    assert ies.ballast(table) == pytest.approx(0.9 * 0.95)                  # 1995: BF x BLPF
    assert ies.ballast(table | {"standard": "LM-63-2002"}) == pytest.approx(0.9)


# ---------------------------------------------------------------- types B and C alike

def plane_points(h=2.0, n=21, half=3.0):
    x, y = np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n))
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)


@pytest.mark.parametrize("aim", [[0.0, 0.0, -1.0], [0.5, 0.0, -1.0], [0.0, -0.6, -1.0]])
def test_a_type_b_file_and_its_type_c_equivalent_light_the_same_pattern(aim):
    """An aimed floodlight: its type B web and the type C web of the same luminaire,
    turned with the luminaire, give one illuminance pattern on the floor."""
    def beam(dl, dw, dn):       # a spot tipped 30 degrees towards L, wider across
        axis = np.array([np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))])
        c = dl * axis[0] + dn * axis[2]
        return np.maximum(0.0, c) ** 12 * (1.0 + 0.5 * dw)
    beam.flux_per_peak = 1.0
    type_b = table_of(sp.ies_text(beam, "B", horizontal=np.arange(-90.0, 90.01, 1.0),
                                  vertical=np.arange(-90.0, 90.01, 1.0)))
    type_c = table_of(sp.ies_text(beam, "C", horizontal=np.arange(0.0, 360.01, 2.0),
                                  vertical=np.arange(0.0, 90.01, 1.0)))
    assert photometry.flux(type_b) == pytest.approx(photometry.flux(type_c), rel=5e-3)
    aim = np.asarray(aim) / np.linalg.norm(aim)
    pts = plane_points()
    e_b = photometry.illuminance(type_b, 1000.0, [0, 0, 2.0], aim, pts, [0, 0, 1.0])
    e_c = photometry.illuminance(type_c, 1000.0, [0, 0, 2.0], aim, pts, [0, 0, 1.0])
    assert e_b.max() > 50.0
    assert np.abs(e_b - e_c).max() <= 0.005 * e_c.max()
    # Its rays, sampled from either table, weigh the same where the beam goes
    rows = photometry.frame(aim)
    centre = np.sin(np.radians(30.0)) * rows[0] + np.cos(np.radians(30.0)) * rows[2]
    cones = np.vstack([np.eye(3), -np.eye(3), centre])

    def sent(table):
        e = circuit.Emitter(0, 0, "spot", "F", "", 1000.0, [1, 1, 1],
                            {"kind": "ies", "candela": table}, position=[0, 0, 2.0],
                            direction=aim.tolist())
        d, w = emitters.directions(e, 40000, np.random.default_rng(3))
        return np.array([w[(d @ axis) > 0.9].sum() for axis in cones])
    assert sent(type_b)[-1] > 0.5
    assert sent(type_b) == pytest.approx(sent(type_c), abs=0.01)


# ---------------------------------------------------------------- radiosity's direct light

def _direct(table, d=2.0, size=4.0, patch=1.0, rho=0.5, rays=5e5, units="m"):
    """Radiosity's patch irradiance on a floor under a luminaire at height d, the
    table's inverse-square-cosine value averaged over each patch, and the patch
    centres' x (metres)."""
    to_m = jsonl.UNITS_M[units]
    h = size / 2 / to_m
    floor = poly.Polygon(0, "FLOOR", np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]),
                         np.array([0.0, 0.0, 1.0]))
    scf = sc.ScFile(units, [sc.Surface("FLOOR", [rho] * 3, [rho] * 3, rule="test")])
    light = circuit.Emitter(0, 0, "point", "F", "", 1000.0, [1.0, 1.0, 1.0],
                            {"kind": "ies", "candela": table}, position=[0, 0, d / to_m],
                            direction=[0.0, 0.0, -1.0])
    cf = circuit.CircuitFile(units, [circuit.Circuit(0, "C00", "", 1.0)], [light])
    pfile, _ = patches.radiosity(poly.PolyFile(units, [floor]), scf, cf,
                                 patch_size=patch / to_m, rays=rays)
    p = pfile.polygons[0]
    got = p.radiosity["front"][:, 0, 1] / rho
    s = (np.arange(16) + 0.5) / 16
    a, b = (m.ravel()[:, None] for m in np.meshgrid(s, s, indexing="ij"))
    want, x = [], []
    for ids in p.patches:
        q = np.asarray(p.vertices)[ids] * to_m
        pts = (1 - a) * (1 - b) * q[0] + a * (1 - b) * q[1] + a * b * q[2] + (1 - a) * b * q[3]
        want.append(photometry.illuminance(table, 1000.0, [0, 0, d], [0, 0, -1.0], pts,
                                           [0, 0, 1.0]).mean())
        x.append(pts[:, 0].mean())
    return got, np.array(want), np.array(x)


@pytest.mark.parametrize("key", ["washer C 0..180", "washer B", "washer A", "washer ldt 2"])
def test_radiosity_direct_light_is_the_tables_inverse_square_cosine(key):
    table = table_of(FILES[key][1](), "t.ldt" if "ldt" in key else "t.ies")
    got, want, x = _direct(table)
    lit = want > 0.2 * want.max()
    assert lit.sum() >= 8
    assert np.abs(got[lit] / want[lit] - 1.0).max() < 0.01, got[lit] / want[lit]
    # The washer throws its light to +L (+x here): the +x half gets more
    assert want[x > 0].sum() > 1.5 * want[x < 0].sum()


def test_direct_light_in_feet_and_the_closed_form():
    """In a model drawn in feet, the floor under a Lambertian gets E = I0 cos^4 t / d^2."""
    table = table_of(FILES["lambert C"][1]())
    got, want, _ = _direct(table, units="ft", rays=3e5)
    lit = want > 0.3 * want.max()
    assert np.abs(got[lit] / want[lit] - 1.0).max() < 0.03
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    t = np.arctan(np.linalg.norm(pts[:, :2], axis=1) / 2.0)
    closed = sp.peak(sp.lambertian) * np.cos(t) ** 4 / 4.0
    e = photometry.illuminance(table, 1000.0, [0, 0, 2.0], [0, 0, -1.0], pts, [0, 0, 1.0])
    assert e == pytest.approx(closed, rel=2e-3)


def test_rays_leave_from_the_luminous_opening():
    rect = table_of(sp.ies_text(sp.lambertian, opening=(0.4, 1.2, 0.0)))    # w, l, h
    disk = table_of(sp.ies_text(sp.lambertian, opening=(-0.5, -0.5, 0.0)))
    assert ies.opening(rect)[1:] == ("rectangle", 1.2, 0.4)
    assert ies.opening(disk)[:2] == ("disk", "ellipse")
    for table, inside in ((rect, lambda p: (abs(p[:, 0]) <= 0.6) & (abs(p[:, 1]) <= 0.2)),
                          (disk, lambda p: np.hypot(p[:, 0], p[:, 1]) <= 0.25)):
        e = circuit.Emitter(3, 0, "point", "F", "", 1.0, [1, 1, 1],
                            {"kind": "ies", "candela": table}, position=[10.0, 0.0, 3.0],
                            direction=[0.0, 0.0, -1.0])
        o = emitters.origins(e, 2000, 1.0) - [10.0, 0.0, 3.0]
        assert o.shape == (2000, 3) and np.all(o[:, 2] == 0) and np.all(inside(o))
        assert o[:, :2].std(axis=0).min() > 0.05
    point = circuit.Emitter(3, 0, "point", "F", "", 1.0, [1, 1, 1],
                            {"kind": "ies", "candela": table_of(sp.ies_text(sp.lambertian))},
                            position=[1.0, 2.0, 3.0])
    assert emitters.origins(point, 10, 1.0).tolist() == [1.0, 2.0, 3.0]
    assert ldt.opening(table_of(sp.ldt_text(sp.lambertian, 1, area_mm=(300, 0)), "t.ldt")) \
        == ("circle", "ellipse", 0.3, 0.3)


# ---------------------------------------------------------------- what the readers refuse

LAMBERT = sp.ies_text(sp.lambertian, "C")


@pytest.mark.parametrize("text, where", [
    (LAMBERT.replace(" 1 1 2 0 0 0\n", " 1 2 2 0 0 0\n"), "t.ies:11: field 'horizontal_angles'"),
    (sp.ies_text(sp.wall_washer, "B", horizontal=np.arange(0.0, 180.01, 10.0)),
     "t.ies:15: field 'horizontal_angles'"),
    (sp.ies_text(sp.lambertian, "C", horizontal=[0.0, 45.0]),
     "t.ies:11: field 'horizontal_angles'"),
    (sp.ies_text(sp.lambertian, "A", vertical=np.arange(0.0, 180.01, 5.0)),
     "t.ies:7: field 'vertical_angles'"),
    (LAMBERT.replace("IESNA:LM-63-2002", "IESNA:LM-63-2008"), "t.ies:1: field 'standard'"),
    (LAMBERT.replace(" 1 1 2 0 0 0\n", " 1 4 2 0 0 0\n"), "t.ies:5: field 'photometric_type'"),
    (LAMBERT.replace(" 1 1 2 0 0 0\n", " 1 1 2 0.5 -0.5 0\n"),
     "t.ies:5: field 'width/length/height'"),
    (LAMBERT.replace("\n1 -1 1", "\n1.5 -1 1"), "t.ies:5: field 'lamps'"),
    (LAMBERT.replace("\n1 -1 1", "\n1 0 1"), "t.ies:5: field 'lumens_per_lamp'"),
    (LAMBERT.replace("TILT=NONE", "TILT=tilt.dat").replace("IESNA:LM-63-2002", "IES:LM-63-2019"),
     "t.ies:4: field 'TILT'"),
    (LAMBERT.replace("TILT=NONE", "TILT=INCLUDE\n4 2 0 90 1 0.5"),
     "t.ies:5: field 'lamp_to_luminaire_geometry'"),
    (LAMBERT.replace("TILT=NONE", "TILT=INCLUDE\n1 2 0 90 1 -0.5"),
     "t.ies:5: field 'tilt_factors'"),
])
def test_ies_rejects_what_it_would_misread_with_line_and_field(text, where):
    with pytest.raises(jsonl.FormatError) as exc:
        ies.read(text.encode(), "t.ies")
    assert str(exc.value).startswith(where), str(exc.value)


def test_no_message_repeats_the_file_content():
    secret = "hunter2"
    for text in (LAMBERT.replace("\n1 -1 1", f"\n{secret} -1 1"),
                 LAMBERT.replace(" 1 1 2 0 0 0\n", f" 1 1 2 0 0 {secret}\n"),
                 LAMBERT + f"{secret}\n"):
        with pytest.raises(jsonl.FormatError) as exc:
            ies.read(text.encode(), "t.ies")
        assert secret not in str(exc.value)
    with pytest.raises(jsonl.FormatError) as exc:
        ldt.read(sp.ldt_text(sp.lambertian, 1).replace("\r\n1\r\n1\r\n", f"\r\n1\r\n{secret}\r\n",
                                                       1).encode(), "t.ldt")
    assert secret not in str(exc.value) and str(exc.value).startswith("t.ldt:3: field 'symmetry'")


LDT = sp.ldt_text(sp.wall_washer, 2, c_step=30.0)


@pytest.mark.parametrize("change, where", [
    (lambda lines: lines.__setitem__(2, "5"), "t.ldt:3: field 'symmetry'"),
    (lambda lines: lines.__setitem__(3, "13"), "t.ldt:4: field 'c_plane_count'"),
    (lambda lines: lines.__setitem__(22, "0"), "t.ldt:23: field 'lor'"),
    (lambda lines: lines.__setitem__(24, "10"), "t.ldt:25: field 'tilt'"),
    (lambda lines: lines.__setitem__(26, "0"), "t.ldt:27: field 'lamp_sets[0].lamps'"),
    (lambda lines: lines.__setitem__(42 + 6, "185"), "t.ldt:49: field 'c_angles'"),
    (lambda lines: lines.insert(len(lines) - 1, "7"), "t.ldt:"),
    (lambda lines: lines.__delitem__(slice(-5, None)), "t.ldt:"),
])
def test_ldt_rejects_with_line_and_field(change, where):
    lines = LDT.split("\r\n")
    change(lines)
    with pytest.raises(jsonl.FormatError) as exc:
        ldt.read("\r\n".join(lines).encode(), "t.ldt")
    assert str(exc.value).startswith(where), str(exc.value)


# ---------------------------------------------------------------- TILT

def test_tilt_include_and_a_tilt_file_give_the_same_factors(tmp_path):
    records = "1\n3\n0 45 90\n1.0 0.8 0.5"
    included = ies.read(LAMBERT.replace("TILT=NONE", "TILT=INCLUDE\n" + records).encode(),
                        "t.ies")
    (tmp_path / "lamp.tlt").write_text(records + "\n")
    (tmp_path / "t.ies").write_text(LAMBERT.replace("TILT=NONE", "TILT=lamp.tlt"))
    from_file = ies.read(str(tmp_path / "t.ies"))
    assert included.tilt == {"geometry": 1, "angles": [0.0, 45.0, 90.0],
                             "factors": [1.0, 0.8, 0.5]}
    assert from_file.tilt == included.tilt | {"file": "lamp.tlt"}
    table = included.record()
    assert photometry.tilt_factor(table, [0, 0, -1]) == 1.0
    assert photometry.tilt_factor(table, [1, 0, -1]) == pytest.approx(0.8)
    assert photometry.tilt_factor(table, [1, 0, 0]) == pytest.approx(0.5)
    assert "tilt" not in ies.read(LAMBERT.encode(), "t.ies").record()


def _refused(tmp_path, tilt_name):
    (tmp_path / "m").mkdir(exist_ok=True)
    (tmp_path / "m" / "t.ies").write_text(LAMBERT.replace("TILT=NONE", f"TILT={tilt_name}"))
    with pytest.raises(jsonl.FormatError) as exc:
        ies.read(str(tmp_path / "m" / "t.ies"))
    return str(exc.value)


def test_a_tilt_file_is_read_only_from_inside_the_folder(tmp_path):
    (tmp_path / "outside.tlt").write_text("1\n1\n0\n1\n")
    assert "lies outside" in _refused(tmp_path, "../outside.tlt")
    assert "lies outside" in _refused(tmp_path, "/etc/passwd")
    os.symlink("/dev/zero", tmp_path / "m" / "zero.tlt")
    assert "lies outside" in _refused(tmp_path, "zero.tlt")
    os.mkfifo(tmp_path / "m" / "fifo.tlt")
    assert "not a regular file" in _refused(tmp_path, "fifo.tlt")
    (tmp_path / "m" / "big.tlt").write_bytes(b"1 " * 3_000_000)
    assert "larger than" in _refused(tmp_path, "big.tlt")
    (tmp_path / "m" / "bad.tlt").write_text("1\n1\n0\nhunter2\n")
    message = _refused(tmp_path, "bad.tlt")
    assert message.startswith(str(tmp_path / "m" / "bad.tlt") + ":4: field 'tilt_factors[0]'")
    assert "hunter2" not in message


# ---------------------------------------------------------------- dxf2circuit

LUM_HEAD = '{"format":"walkthrough.lum","version":"1.0","provenance":[]}\n'


def _model(tmp_path):
    """A room floor and one fixture with a lens, in metres: (dxf, poly, sc) paths."""
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 6
    blk = doc.blocks.new("DOWN")
    blk.add_3dface([(-0.2, -0.2, 0), (-0.2, 0.2, 0), (0.2, 0.2, 0), (0.2, -0.2, 0)],
                   dxfattribs={"layer": "E-LITE-LENS"})
    msp = doc.modelspace()
    ref = msp.add_blockref("DOWN", (2, 2, 3))
    ref.add_attrib("CIRCUIT", "C01")
    ref.add_attrib("TYPE", "down")
    msp.add_3dface([(0, 0, 0), (4, 0, 0), (4, 4, 0), (0, 4, 0)], dxfattribs={"layer": "A-FLOR"})
    names = [str(tmp_path / f"m.{k}") for k in ("dxf", "poly", "sc")]
    doc.saveas(names[0])
    assert dxf2poly.main(["-q", names[0], "-o", names[1]]) == 0
    assert dxf2sc.main(["-q", names[0], names[1], "-o", names[2]]) == 0
    return names


def _dxf2circuit(tmp_path, folder, file, *options):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "m.lum").write_text(LUM_HEAD + '{"kind":"type","type":"down","lumens":900.0,'
                                  '"color":[1,1,1],"distribution":{"kind":"ies","file":'
                                  f'"{file}"}}}}\n')
    out = str(tmp_path / "m.circuit")
    status = dxf2circuit.main([*_model(tmp_path), "--schedule", str(folder / "m.lum"),
                               *options, "-o", out])
    return status, (circuit.read(out) if status == 0 else None)


def test_dxf2circuit_reads_ies_and_ldt_and_reports_their_flux(tmp_path, capsys):
    here = tmp_path / "lum"
    here.mkdir()
    (here / "down.ldt").write_text(sp.ldt_text(sp.spot(4.0), 1, area_mm=(400, 400)))
    status, cf = _dxf2circuit(tmp_path, here, "down.ldt")
    assert status == 0
    (e,) = cf.emitters
    # A photometric lens fixture is a point emitter just out of its lens, aimed down
    assert e.type == "point" and e.polygons is None and e.lumens == 900.0
    assert e.position == pytest.approx([2.0, 2.0, 3.0 - 0.001]) and e.direction == [0, 0, -1]
    assert e.distribution["candela"]["standard"] == "EULUMDAT"
    assert e.distribution["candela"]["horizontal_angles"] == [0.0]
    err = capsys.readouterr().err
    assert "type 'down' (down.ldt, EULUMDAT" in err and "1000 lm declared (lamp flux x LOR)" in err
    # The same luminaire as a type B file, with TILT data
    (here / "down.ies").write_text(sp.ies_text(sp.spot(4.0), "B", horizontal=WASHER_H).replace(
        "TILT=NONE", "TILT=down.tlt"))
    (here / "down.tlt").write_text("1\n2\n0 90\n0.9 0.5\n")
    status, cf = _dxf2circuit(tmp_path, here, "down.ies")
    assert status == 0
    (e,) = cf.emitters
    assert e.lumens == pytest.approx(900.0 * 0.9)
    assert e.distribution["candela"]["photometric_type"] == 2
    inputs = [i["path"] for i in cf.provenance[-1]["inputs"]]
    assert inputs[-2:] == [str(here / "down.ies"), str(here / "down.tlt")]
    assert "type B" in capsys.readouterr().err


def test_dxf2circuit_refuses_a_table_beyond_its_declared_flux(tmp_path, capsys):
    here = tmp_path / "lum"
    here.mkdir()
    (here / "over.ies").write_text(sp.ies_text(sp.lambertian, efficiency=1.25))   # 800 lm lamps
    status, _ = _dxf2circuit(tmp_path, here, "over.ies")
    err = capsys.readouterr().err
    assert status == 1 and "over.ies (type 'down'): 999.8" in err and "--flux-tolerance" in err
    status, _ = _dxf2circuit(tmp_path, here, "over.ies", "--flux-tolerance", "0.3")
    assert status == 0
    assert dxf2circuit.main([*_model(tmp_path), "--flux-tolerance", "nan"]) == 2


@pytest.mark.parametrize("name, why", [
    ("../elsewhere/down.ies", "lies outside"),
    ("/etc/passwd.ies", "lies outside"),
    ("zero.ies", "lies outside"),
    ("folder.ies", "not a regular file"),
    ("missing.ies", "cannot be read"),
    ("down.txt", "neither .ies (IES LM-63) nor .ldt"),
])
def test_the_schedule_names_files_only_inside_its_folder(tmp_path, capsys, name, why):
    here = tmp_path / "lum"
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "down.ies").write_text(LAMBERT)
    here.mkdir()
    os.symlink("/dev/zero", here / "zero.ies")
    (here / "folder.ies").mkdir()
    status, _ = _dxf2circuit(tmp_path, here, name)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1
    assert err[0].startswith(f"dxf2circuit: {here / 'm.lum'}:2: field 'distribution.file': "
                             f"'{name}'") and why in err[0], err


def test_a_photometry_root_lets_the_schedule_reach_another_folder(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "down.ies").write_text(LAMBERT)
    status, _ = _dxf2circuit(tmp_path, tmp_path / "lum", "../shared/down.ies")
    assert status == 1
    status, cf = _dxf2circuit(tmp_path, tmp_path / "lum", "../shared/down.ies",
                              "--photometry-root", str(shared))
    assert status == 0 and cf.emitters[0].distribution["file"] == "../shared/down.ies"


# ---------------------------------------------------------------- the insert's orientation

LUM_HEAD_11 = '{"format":"walkthrough.lum","version":"1.1","provenance":[]}\n'


def throw(dl, dw, dn):            # no symmetry: towards +L, and less so towards +W
    return np.maximum(0.0, dn) * (1.0 + 0.8 * dl + 0.4 * dw)


throw.flux_per_peak = np.pi
THROW_C = sp.ies_text(throw, "C", horizontal=np.arange(0.0, 360.01, 5.0),
                      vertical=np.arange(0.0, 90.01, 2.5))


def _fixture_model(tmp_path, rotation=0.0, extrusion=(0.0, 0.0, 1.0), insert=(2, 2, 3),
                   lens=True):
    """A 4 m floor and one fixture INSERT of type 'down' (a lens, or nothing) turned by
    `rotation` degrees about its Z, its Z along `extrusion`: (dxf, poly, sc) paths."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 6
    blk = doc.blocks.new("DOWN")
    if lens:
        blk.add_3dface([(-0.2, -0.1, 0), (-0.2, 0.1, 0), (0.2, 0.1, 0), (0.2, -0.1, 0)],
                       dxfattribs={"layer": "E-LITE-LENS"})
    msp = doc.modelspace()
    ref = msp.add_blockref("DOWN", insert, dxfattribs={"rotation": rotation,
                                                       "extrusion": extrusion})
    ref.add_attrib("CIRCUIT", "C01")
    ref.add_attrib("TYPE", "down")
    msp.add_3dface([(0, 0, 0), (4, 0, 0), (4, 4, 0), (0, 4, 0)], dxfattribs={"layer": "A-FLOR"})
    names = [str(tmp_path / f"m.{k}") for k in ("dxf", "poly", "sc")]
    doc.saveas(names[0])
    assert dxf2poly.main(["-q", names[0], "-o", names[1]]) == 0
    assert dxf2sc.main(["-q", names[0], names[1], "-o", names[2]]) == 0
    return names, ref.matrix44()


def _schedule(folder, file_name, text, lumens=None):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / file_name).write_text(text, newline="")
    flux = "" if lumens is None else f'"lumens":{lumens},'
    (folder / "m.lum").write_text(LUM_HEAD_11 + f'{{"kind":"type","type":"down",{flux}'
                                  '"color":[1,1,1],"distribution":{"kind":"ies","file":'
                                  f'"{file_name}"}}}}\n')
    return str(folder / "m.lum")


def _circuit_of(tmp_path, names, schedule):
    out = str(tmp_path / "m.circuit")
    assert dxf2circuit.main(["-q", *names, "--schedule", schedule, "-o", out]) == 0
    return circuit.read(out)


def _floor_light(names, cf, rays=5e5):
    """Radiosity's irradiance on the floor patches (lx), their corner points, the floor's
    polygon: the model as dxf2circuit wrote its .circuit."""
    pf, scf = poly.read(names[1]), sc.read(names[2])
    pfile, _ = patches.radiosity(pf, scf, cf, patch_size=1.0, rays=rays)
    floor = next(p for p in pfile.polygons if np.allclose(np.asarray(p.vertices)[:, 2], 0.0))
    rho = scf.by_name()[next(p.surface for p in pf.polygons
                             if p.id == floor.polygon)].reflectance[1]
    corners = [np.asarray(floor.vertices)[ids] for ids in floor.patches]
    return floor.radiosity["front"][:, 0, 1] / rho, corners


def _table_light(table, corners, position, c0, scale):
    """I(C, gamma) cos / r^2 over each patch, from the table itself: gamma from the
    nadir, C about it from the horizontal c0 towards c0 x N (N the nadir):
    counterclockwise seen from above, as LM-63 measures type C angles."""
    c0 = np.asarray(c0, dtype=np.float64)
    w = np.cross(c0, [0.0, 0.0, -1.0])
    s = (np.arange(16) + 0.5) / 16
    a, b = (m.ravel()[:, None] for m in np.meshgrid(s, s, indexing="ij"))
    out = []
    for q in corners:
        pts = (1 - a) * (1 - b) * q[0] + a * (1 - b) * q[1] + a * b * q[2] + (1 - a) * b * q[3]
        to = pts - np.asarray(position)
        r2 = np.einsum("ij,ij->i", to, to)
        d = to / np.sqrt(r2)[:, None]
        gamma = np.degrees(np.arccos(-d[:, 2]))
        c = np.degrees(np.arctan2(d @ w, d @ c0))
        out.append((scale * photometry.intensity(gamma, c, table) * -d[:, 2] / r2).mean())
    return np.array(out)


def test_an_insert_turned_about_its_aim_turns_the_light_pattern(tmp_path):
    """An asymmetric type C luminaire on an insert rotated 90 degrees about Z: its C0
    plane follows the insert's X to +Y, and radiosity's direct light on the floor is
    the table's I(C, gamma) cos / r^2 at the turned angles, the unturned pattern turned."""
    schedule = _schedule(tmp_path / "lum", "throw.ies", THROW_C, lumens=1000.0)
    table = table_of(THROW_C)
    got = {}
    for rotation in (0.0, 90.0):
        names, _ = _fixture_model(tmp_path / f"r{rotation:g}", rotation)
        cf = _circuit_of(tmp_path / f"r{rotation:g}", names, schedule)
        (e,) = cf.emitters
        assert e.direction == [0.0, 0.0, -1.0] and e.position == pytest.approx([2, 2, 2.999])
        c0 = [1.0, 0.0, 0.0] if rotation == 0.0 else [0.0, 1.0, 0.0]
        assert e.length_axis == pytest.approx(c0, abs=1e-12)
        light, corners = _floor_light(names, cf)
        want = _table_light(table, corners, e.position, c0, 1000.0 / photometry.flux(table))
        lit = want > 0.2 * want.max()
        assert lit.sum() >= 8
        assert np.abs(light[lit] / want[lit] - 1.0).max() < 0.01, light[lit] / want[lit]
        centres = np.array([q.mean(axis=0) for q in corners])
        got[rotation] = (light, centres)
    # The turned insert's floor is the unturned one's turned a quarter about the lamp
    light0, centres0 = got[0.0]
    light90, centres90 = got[90.0]
    turned = (centres0 - [2.0, 2.0, 0.0]) @ np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1.0]])
    match = [int(np.argmin(np.linalg.norm(centres90 - [2.0, 2.0, 0.0] - t, axis=1)))
             for t in turned]
    assert np.linalg.norm(centres90[match] - [2.0, 2.0, 0.0] - turned, axis=1).max() < 1e-9
    lit = light0 > 0.2 * light0.max()
    assert np.abs(light90[match][lit] / light0[lit] - 1.0).max() < 0.02
    # ... and not the unturned pattern: the light goes to +Y, not to +X
    assert np.abs(light90[lit] / light0[lit] - 1.0).max() > 0.3
    north = light90[centres90[:, 1] > 2.0].sum()
    assert north > 1.5 * light90[centres90[:, 1] < 2.0].sum()


@pytest.mark.parametrize("rotation, extrusion", [
    (30.0, (0.0, 0.0, 1.0)), (-90.0, (0.0, 0.0, 1.0)), (0.0, (0.0, 0.0, -1.0)),
    (45.0, (1.0, 0.0, 0.0)), (120.0, (0.3, -0.5, 0.8))])
def test_the_length_axis_is_the_inserts_x_in_the_world(tmp_path, rotation, extrusion):
    """Rotation and extrusion (the insert's OCS) place the table: N along the insert's
    -Z, the C0 plane along its X, as ezdxf places the block."""
    schedule = _schedule(tmp_path / "lum", "throw.ies", THROW_C, lumens=1000.0)
    for lens in (True, False):
        names, m = _fixture_model(tmp_path / f"m{lens}", rotation, extrusion, lens=lens)
        (e,) = _circuit_of(tmp_path / f"m{lens}", names, schedule).emitters
        ux, uz = np.array(m.ux), np.array(m.uz)
        assert e.direction == pytest.approx(-uz / np.linalg.norm(uz), abs=1e-12)
        assert e.length_axis == pytest.approx(ux / np.linalg.norm(ux), abs=1e-12)
        # Sampled rays follow it: the table's +L throw goes along the insert's X
        d, w = emitters.directions(e, 20000, np.random.default_rng(1))
        along_x = (w * (d @ ux)).sum() / np.linalg.norm(ux)
        # (the mean of dL under I = dN (1 + 0.8 dL + 0.4 dW): 0.8 (pi / 4) / pi)
        assert along_x == pytest.approx(0.2, rel=0.03)


def test_a_length_axis_is_read_written_and_checked():
    cf = circuit.CircuitFile("m", [circuit.Circuit(0, "C01", "", 1.0)], [
        circuit.Emitter(0, 0, "point", "F", "", 1.0, [1, 1, 1], {"kind": "diffuse"},
                        position=[0.0, 0.0, 1.0], direction=[0.0, 0.0, -1.0],
                        length_axis=[0.0, 1.0, 0.0])])
    data = circuit.dumps(cf)
    assert b'"version":"1.1"' in data and b'"length_axis":[0.0,1.0,0.0]' in data
    assert circuit.read(data, "x.circuit").emitters[0].length_axis == [0.0, 1.0, 0.0]
    # A 1.0 file (no length_axis) still reads, with the old frame
    old = data.replace(b'"version":"1.1"', b'"version":"1.0"').replace(
        b',"length_axis":[0.0,1.0,0.0]', b"")
    (e,) = circuit.read(old, "x.circuit").emitters
    assert e.length_axis is None and photometry.emitter_frame(e)[0].tolist() == [1, 0, 0]
    for bad, why in ((b"[0.0,0.0,1.0]", "not square"), (b"[0.0,2.0,0.0]", "not a unit vector")):
        with pytest.raises(jsonl.FormatError) as exc:
            circuit.read(data.replace(b"[0.0,1.0,0.0]", bad), "x.circuit")
        assert str(exc.value).startswith("x.circuit:3: field 'length_axis'") and \
            why in str(exc.value)


# ---------------------------------------------------------------- the file's own flux

def test_absolute_photometry_and_ballast_factors_set_the_flux(tmp_path, capsys):
    """A type with no lumens sends its file's: absolute photometry's candela as they
    stand, times the ballast factor (and the 1995 ballast-lamp factor)."""
    names, _ = _fixture_model(tmp_path, 90.0)
    absolute = sp.ies_text(throw, "C", horizontal=np.arange(0.0, 360.01, 5.0),
                           multiplier=2.5).replace("\n1.0 1.0 20\n", "\n0.9 1.0 20\n")
    table = table_of(absolute)
    assert table["lumens_per_lamp"] == -1 and table["multiplier"] == 2.5
    assert photometry.flux(table) == pytest.approx(1000.0, rel=3e-3)
    cf = _circuit_of(tmp_path, names, _schedule(tmp_path / "lum", "abs.ies", absolute))
    (e,) = cf.emitters
    assert e.lumens == pytest.approx(0.9 * photometry.flux(table), rel=1e-12)
    # Radiosity's floor gets the file's candela times 0.9, no rescaling
    light, corners = _floor_light(names, cf)
    want = _table_light(table, corners, e.position, [0.0, 1.0, 0.0], 0.9)
    lit = want > 0.2 * want.max()
    assert np.abs(light[lit] / want[lit] - 1.0).max() < 0.01, light[lit] / want[lit]
    # Relative photometry (LM-63-1995): the table's luminaire x BF x BLPF
    relative = sp.ies_text(sp.lambertian, efficiency=0.8, multiplier=2.0,
                           standard="IESNA:LM-63-1995").replace("\n1.0 1.0 20\n",
                                                                "\n0.9 0.95 20\n")
    cf = _circuit_of(tmp_path, names, _schedule(tmp_path / "rel", "rel.ies", relative))
    assert cf.emitters[0].lumens == pytest.approx(0.9 * 0.95 * photometry.flux(
        table_of(relative)), rel=1e-12)
    assert photometry.flux(table_of(relative)) == pytest.approx(1000.0, rel=3e-3)
    # With a TILT table the factor at the aim scales the file's flux too
    tilted = relative.replace("TILT=NONE", "TILT=INCLUDE\n1\n2\n0 90\n0.8 0.4")
    cf = _circuit_of(tmp_path, names, _schedule(tmp_path / "tlt", "tilt.ies", tilted))
    assert cf.emitters[0].lumens == pytest.approx(0.8 * 0.9 * 0.95 * photometry.flux(
        table_of(relative)), rel=1e-12)
    # The schedule's lumens win where given: ballast and multiplier are reported only
    cf = _circuit_of(tmp_path, names, _schedule(tmp_path / "set", "abs.ies", absolute, 1200))
    assert cf.emitters[0].lumens == 1200.0
    capsys.readouterr()
    out = str(tmp_path / "m.circuit")
    assert dxf2circuit.main([*names, "--schedule", str(tmp_path / "lum" / "m.lum"),
                             "-o", out]) == 0
    err = capsys.readouterr().err
    assert "ballast factor 0.9" in err and "sends 899." in err and "the file's" in err
    # A type that is not photometric must give its lumens
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "m.lum").write_text(
        LUM_HEAD_11 + '{"kind":"type","type":"down","color":[1,1,1],'
        '"distribution":{"kind":"diffuse"}}\n')
    assert dxf2circuit.main([*names, "--schedule", str(tmp_path / "bad" / "m.lum"),
                             "-o", out]) != 0
    assert "m.lum:2" in capsys.readouterr().err


# ---------------------------------------------------------------- the Mitsuba peer

def test_mitsuba_lights_photometric_emitters_by_their_table():
    """The reference scene sends a photometric emitter's table, turned by its
    length_axis: with black surfaces its irradiance is the table's I cos / r^2, and in
    a grey box the mean irradiance keeps the energy balance (Sumpner)."""
    mitsuba_scene = pytest.importorskip("walklib.lighting.mitsuba_scene")
    table = table_of(THROW_C)

    def box(rho, length_axis):
        s = 4.0
        q = lambda *v: np.array(v, dtype=float)
        faces = [q([0, 0, 0], [s, 0, 0], [s, s, 0], [0, s, 0]),
                 q([0, 0, s], [0, s, s], [s, s, s], [s, 0, s]),
                 q([0, 0, 0], [0, 0, s], [s, 0, s], [s, 0, 0]),
                 q([0, s, 0], [s, s, 0], [s, s, s], [0, s, s]),
                 q([0, 0, 0], [0, s, 0], [0, s, s], [0, 0, s]),
                 q([s, 0, 0], [s, 0, s], [s, s, s], [s, s, 0])]
        pf = poly.PolyFile("m", [poly.Polygon(i, "WALL", v, np.cross(v[1] - v[0], v[3] - v[0]))
                                 for i, v in enumerate(faces)])
        scf = sc.ScFile("m", [sc.Surface("WALL", [rho] * 3, [rho] * 3, rule="test")])
        light = circuit.Emitter(0, 0, "point", "F", "", 1000.0, [1.0, 1.0, 1.0],
                                {"kind": "ies", "candela": table}, position=[2.0, 2.0, 3.0],
                                direction=[0.0, 0.0, -1.0], length_axis=length_axis)
        return pf, scf, circuit.CircuitFile("m", [circuit.Circuit(0, "C01", "", 1.0)], [light])

    x, y = np.meshgrid(np.linspace(0.25, 3.75, 8), np.linspace(0.25, 3.75, 8))
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    up = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    for k, axis in enumerate(np.eye(3)[:2]):
        ref = mitsuba_scene.ReferenceScene(*box(0.0, axis.tolist()), 0)
        assert not any("isotropic" in c for c in ref.counts)
        got = ref.irradiance(pts, up, spp=2).irradiance[:, 1]
        want = photometry.illuminance(table, 1000.0, [2.0, 2.0, 3.0], [0, 0, -1.0], pts,
                                      [0, 0, 1.0], length_axis=axis)
        assert got == pytest.approx(want, rel=2e-4, abs=1e-3)
        # The table's +L throw lands where the length axis points
        assert got[pts[:, k] > 2].sum() > 1.5 * got[pts[:, k] < 2].sum()
    # Energy balance in a grey box: mean E over the inside = lumens / (area (1 - rho))
    ref = mitsuba_scene.ReferenceScene(*box(0.5, [0.0, 1.0, 0.0]), 0)
    rng = np.random.default_rng(3)
    axis = rng.integers(0, 3, 400)
    points = rng.uniform(0.0, 4.0, (400, 3))
    high = rng.random(400) < 0.5
    points[np.arange(400), axis] = np.where(high, 4.0, 0.0)
    normals = np.zeros((400, 3))
    normals[np.arange(400), axis] = np.where(high, -1.0, 1.0)
    values = ref.irradiance(points, normals, spp=4, seed=5).irradiance[:, 1]
    noise = values.std(ddof=1) / np.sqrt(len(values))
    assert noise < 0.05 * values.mean()
    assert abs(values.mean() - 1000.0 / (6 * 16.0 * 0.5)) < 4 * noise


def test_type_c_horizontal_angles_run_counterclockwise_seen_from_above():
    """LM-63-2002 measures type C horizontal angles counterclockwise (seen from
    above): for a downlight whose length runs along +x, C90 points along +y, C270
    along -y; aimed up, the same rule seen from above still holds for L and W."""
    down = [0.0, 0.0, -1.0]
    dirs = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [-1.0, 0.0, -1.0], [0.0, -1.0, -1.0]])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    theta, phi = photometry.local_angles(dirs, down, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(theta, 45.0)
    np.testing.assert_allclose(np.mod(phi, 360.0), [0.0, 90.0, 180.0, 270.0], atol=1e-9)
    rows = photometry.frame(down, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(rows, [[0, 1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-15)
