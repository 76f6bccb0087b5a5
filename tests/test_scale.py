"""The scaling benchmark's parts (walklib/measure/scale.py, make bench-scale):
the fitted exponent, the table, and the office generator's larger buildings."""
from __future__ import annotations

import json

from samples.office import generate as office
from walklib.measure import scale


def test_the_exponent_of_a_power_law_is_its_power():
    ns = [1e4, 1e5, 1e6]
    assert abs(scale.exponent(ns, [3 * n ** 1.5 for n in ns]) - 1.5) < 1e-12
    assert abs(scale.exponent(ns, [7.0, 7.0, 7.0])) < 1e-12
    assert scale.exponent([1e4], [1.0]) is None             # one point fits nothing
    assert scale.exponent(ns, [None, 2.0, None]) is None     # stages not run are left out


def test_the_table_has_a_row_a_stage_and_marks_what_did_not_run():
    def size(n, seconds):
        s = scale.Size(n, n)
        s.stages = [scale.Measured(st, seconds * n, 10.0 * n, 0, cpu=seconds * n / 2)
                    for st in scale.STAGES[:2]]
        s.stages.append(scale.Measured(scale.STAGES[2], 601.0, 5.0, 137, "over 600 s, stopped"))
        s.stages += [scale.Measured(st, note="not run") for st in scale.STAGES[3:]]
        return s
    text = scale.table([size(1000, 0.001), size(10000, 0.001)])
    rows = [r for r in text.splitlines() if r.startswith("| ")]
    assert [r.split(" | ")[0][2:] for r in rows[1:]] == scale.STAGES + ["stages that ran"]
    dxf2poly = rows[1].split(" | ")
    assert dxf2poly[1] == "1.0 s (0.5 CPU), 10,000 MiB" and dxf2poly[3:5] == ["1.00", "1.00 |"]
    assert "over 600 s, stopped" in rows[3] and "not run" in rows[4]


def test_the_office_grows_by_storeys_and_bays_and_the_sample_stays(tmp_path):
    """More storeys: six circuits each, the stair and the conference room
    after them, every room's circuit in the schedule; the defaults are the
    sample (20 circuits, C19 the stairwell)."""
    storeys, bays = scale.office_size(100_000)
    assert (storeys, bays) == (8, 60)
    try:
        office.configure(3, 24)                     # longer wings: the corridor 12 bays longer
        assert office.LENGTH - 12 * office.BAY == office.TE + 12 * office.BAY - office.T + office.TE
        office.generate(str(tmp_path), storeys=4, bays=12)
        lum = [json.loads(x) for x in open(tmp_path / "office.lum")][1:]
        names = [r["name"] for r in lum if "name" in r and "level" in r]
        assert len(names) == 6 * 4 + 2 == len(set(names))
        assert office.circuit_of(0, "stair") == "C25"
        assert {r.circuit for k in range(4) for r in office.rooms_of(k)} <= set(names)
    finally:
        office.configure()
    assert office.circuit_of(0, "stair") == "C19" and len(office.CIRCUIT_LABELS) == 20


def test_runs_join_by_building_and_size():
    """Two runs' measurements (scale.json) join into one series a building,
    in order of polygons, a size measured twice taking the later run's."""
    def run_of(n, seconds):
        s = scale.Size(n, n + 5, [scale.Measured("dxf2poly", seconds, 10.0, 0, "", seconds / 2)])
        return {"synthetic": [s]}
    joined = scale.load([scale.dump(run_of(100000, 9.0)), scale.dump(run_of(10000, 1.0)),
                         scale.dump(run_of(10000, 2.0))])
    assert [s.polygons for s in joined["synthetic"]] == [10005, 100005]
    assert joined["synthetic"][0].cpu("dxf2poly") == 1.0
    ns = [s.polygons for s in joined["synthetic"]]
    assert abs(scale.exponent(ns, [s.cpu("dxf2poly") for s in joined["synthetic"]])
               - 0.653) < 0.01
