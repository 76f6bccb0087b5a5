"""The hall lit with LM-63 and EULUMDAT fixtures (samples/hall/photometric.py):
its schedule reads and names only files it has, and dxf2circuit finds the
photometric fixtures of both formats with their flux checks passing."""
import os

import numpy as np
import pytest

from formats import circuit, lum
from samples.hall import photometric as hp
from stages import dxf2circuit, dxf2poly, dxf2sc
from walklib.lighting import photometry

# type -> (the standard its file declares, the flux written into it, lm)
EXPECTED = {
    "washer-north": ("LM-63-2019", 2500.0),
    "washer-south": ("EULUMDAT", 2500.0),
    "pendant": ("LM-63-2002", 2500.0),
    "spot": ("LM-63-2002", 1500.0),
    "downlight": ("EULUMDAT", 1100.0),
}
# LM-63 files: lamp lumens = table flux / efficiency; EULUMDAT: lamp flux x LOR = table
DECLARED_RATIO = {"washer-north": 0.9, "washer-south": 1.0, "pendant": 0.8, "spot": 0.85,
                  "downlight": 1.0}


@pytest.fixture(scope="module")
def hall(tmp_path_factory):
    """(stem, the .circuit, dxf2circuit's stderr) of the photometric hall."""
    here = tmp_path_factory.mktemp("hall-photometric")
    hp.generate(str(here))
    stem = str(here / hp.NAME)
    assert dxf2poly.main(["-q", "--map", stem + ".scmap", stem + ".dxf", "-o", stem + ".poly"]) == 0
    assert dxf2sc.main(["-q", "--map", stem + ".scmap", stem + ".dxf", stem + ".poly",
                        "-o", stem + ".sc"]) == 0
    return stem


def test_the_schedule_reads_and_names_only_files_it_has(hall):
    sched = lum.read(hall + ".lum")
    named = {name: t["distribution"]["file"] for name, t in sched.types.items()
             if t["distribution"]["kind"] == "ies"}
    assert set(named) == set(EXPECTED)
    folder = os.path.dirname(hall)
    for name, file in named.items():
        path = os.path.realpath(os.path.join(folder, file))
        assert os.path.isfile(path) and path.startswith(os.path.realpath(folder) + os.sep)
        assert "lumens" not in sched.types[name]          # each sends its file's own flux
    exts = {os.path.splitext(f)[1] for f in named.values()}
    assert exts == {".ies", ".ldt"}
    # Every file the generator wrote is named by the schedule
    assert sorted(os.listdir(os.path.join(folder, hp.FOLDER))) == sorted(
        os.path.basename(f) for f in named.values())


def test_dxf2circuit_lights_the_hall_with_both_formats_and_checks_their_flux(hall, capsys):
    out = hall + ".circuit"
    status = dxf2circuit.main(["--schedule", hall + ".lum", hall + ".dxf", hall + ".poly",
                               hall + ".sc", "-o", out])
    err = capsys.readouterr().err
    assert status == 0, err
    cf = circuit.read(out)
    by_type = {}
    for e in cf.emitters:
        by_type.setdefault(e.fixture_type, []).append(e)
    counts = {t: len(es) for t, es in by_type.items()}
    assert counts == {"washer-north": 6, "washer-south": 6, "pendant": 12, "spot": 6,
                      "downlight": 6, "2x4-troffer": 7, "undercabinet": 4}
    types_seen = set()
    for name, (standard, lumens) in EXPECTED.items():
        for e in by_type[name]:
            table = e.distribution["candela"]
            # The lens fixtures are point emitters, the chancel spots their LIGHTs
            assert e.type == ("spot" if name == "spot" else "point")
            assert table["standard"] == standard
            # The file's own flux: the closed form the table was written for
            assert e.lumens == pytest.approx(lumens, rel=2e-3)
            assert photometry.flux(table) == pytest.approx(e.lumens, rel=1e-9)
            got, want, _, agrees = photometry.flux_check(table, 0.05)
            assert agrees and got / want == pytest.approx(DECLARED_RATIO[name], rel=2e-3)
            types_seen.add("EULUMDAT" if photometry.is_eulumdat(table)
                           else "LM-63 type " + photometry.TYPE_NAMES[table["photometric_type"]])
        assert f"photometry: type {name!r} ({hp.FOLDER}/" in err
    assert types_seen == {"EULUMDAT", "LM-63 type A", "LM-63 type B", "LM-63 type C"}
    # The aisle washers throw (their 0 degree horizontal angle) at their aisle's wall
    for name, wall in (("washer-north", [0.0, 1.0, 0.0]), ("washer-south", [0.0, -1.0, 0.0])):
        for e in by_type[name]:
            assert e.direction == pytest.approx([0.0, 0.0, -1.0])
            assert e.length_axis == pytest.approx(wall, abs=1e-12)
            towards, away = photometry.intensity(np.array([45.0, 45.0]), np.array([0.0, 180.0]),
                                                 e.distribution["candela"])
            assert towards > 5.0 * away
