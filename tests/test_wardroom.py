"""Greg Ward's test room against its Mitsuba reference, at a small budget, and the
solver's own error estimate against the error measured there."""
import os

import numpy as np
import pytest

from formats import circuit, poly, sc
from samples.wardroom import generate
from walklib.lighting import accuracy, patches
from walklib.measure import ward

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.join(HERE, "..", "samples", "wardroom", "reference.jsonl")


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    """The sample's chain to its .circuit, and its reference."""
    from conftest import written_chain
    stem = written_chain(str(tmp_path_factory.mktemp("wardroom")), "wardroom",
                         generate.generate, "circuit")
    model = (poly.read(stem + ".poly"), sc.read(stem + ".sc"), circuit.read(stem + ".circuit"))
    return model, ward.read_reference(REFERENCE)


def test_the_reference_is_quiet_and_matches_the_points(room):
    model, ref = room
    noise = ref.header["noise"]
    assert noise["halves_rms"] < 0.003 and noise["halves_max"] < 0.003
    assert ref.header["spp"] >= 1 << 18
    points = [tuple(p) for p in generate.points()]
    assert [tuple(s.position) + tuple(s.normal) for s in ref.sites] == points
    # The room is lit from above: the floor under the source is its brightest point
    assert np.argmax(ref.irradiance[:, 0]) == len(points) - 1


def _draft(model, seed):
    """The draft preset's settings (in metres: the room's units)."""
    p = accuracy.PRESETS["draft"]
    pf, scf, cf = model
    return patches.radiosity(pf, scf, cf, patch_size=patches.parse_length(p.patch_size, "m"),
                             rays=p.rays, residual=p.residual, gather_rays=p.gather,
                             gather_direct=p.gather_direct, ambient=True, grade=0.5,
                             halves=True, seed=seed)


def test_draft_is_within_its_measured_bounds_and_its_estimate_brackets_the_error(room):
    # Over seeds 1..6 the draft preset measured 2.5% to 3.8% at most (mean 3.0%,
    # sigma 0.5%) and 1.0% to 1.35% RMS (mean 1.2%, sigma 0.13%) at the points:
    # 5% and 2% are the mean and more than 3 sigma. Its own estimate (RMS over the
    # whole room, walls too) was 2.2 to 3 times the RMS measured at the points.
    model, ref = room
    pfile, sol = _draft(model, seed=3)
    pf, scf, _ = model
    display, own, rho = ward.values_at(pfile, pf, scf, ref.sites)
    err = ward.point_errors(display / rho, ref.irradiance)
    assert err["max"] < 0.05 and err["rms"] < 0.02
    # The patches alone (what the averaged colours had) are far worse
    assert ward.point_errors(own / rho, ref.irradiance)["max"] > 2 * err["max"]
    estimate = pfile.solver["error"]
    assert err["rms"] <= estimate["all_rms"] <= 4.0 * err["rms"]
    assert estimate["all_p95"] >= estimate["all_rms"]
    assert estimate["rms"] == [estimate["all_rms"]]


def test_values_at_reads_a_vertex_exactly_and_refuses_a_point_off_the_model(room):
    model, ref = room
    pf, scf, cf = model
    pfile, _ = patches.radiosity(pf, scf, cf, patch_size=2.0, rays=2e4, gather_rays=16,
                                 gather_direct=4)
    rec = pfile.polygons[0]
    site = ward.reference.Site(rec.vertices[5], pf.polygons[0].normal)
    display, _, rho = ward.values_at(pfile, pf, scf, [site])
    assert display[0] == pytest.approx(rec.vertex_colors["front"][5, 0])
    assert rho[0] == pytest.approx(scf.by_name()[pf.polygons[0].surface].reflectance)
    with pytest.raises(Exception, match="on no patch"):
        ward.values_at(pfile, pf, scf, [ward.reference.Site(np.array([5.0, 3.0, 1.0]),
                                                              np.array([0.0, 0.0, 1.0]))])
