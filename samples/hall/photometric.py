"""The hall lit with photometric fixtures: IES LM-63 and EULUMDAT files.

    python samples/hall/photometric.py [OUTDIR]

writes OUTDIR/hall-photometric.dxf, .path, .scmap and .lum and the
photometric files its schedule names (OUTDIR/luminaires/*.ies, *.ldt). The
building, path and surfaces are the hall's (samples/hall/generate.py); the
fixtures in the hall itself are photometric, each file written with a
distribution of samples/photometry.py whose flux is known in closed form:

| circuits | fixtures | file | distribution |
|---|---|---|---|
| C01 | north aisle pendants | washer-a.ies (LM-63-2019, type A) | wall washer |
| C02 | south aisle pendants | washer.ldt (EULUMDAT, symmetry C0-C180) | wall washer |
| C03, C04 | nave pendants | lambert-c.ies (LM-63-2002, type C, relative) | Lambertian |
| C05-C07 | chancel spots | spot-b.ies (LM-63-2002, type B) | cosine-power spot, n 8 |
| C08 | chancel downlights | spot.ldt (EULUMDAT, symmetry about both planes) | cosine-power spot, n 4 |

The aisle pendants are turned (their insert X, the 0 degree horizontal
angle towards which a washer throws) to face their aisle's wall. The
photometric types give no lumens: each sends its file's own flux, written
as the hall's schedule gives that fixture's lumens (pendants 2500 lm, spots
1500 lm, downlights 1100 lm). The wing's troffers and under-cabinet lights
stay diffuse, as in hall.lum.
"""
from __future__ import annotations

import os
import sys

import numpy as np

from formats import jsonl, lum
from samples import dxfkit
from samples import photometry as sp
from samples.hall import generate as hall
from walklib import __version__

NAME = "hall-photometric"
PROGRAM = "samples/hall/photometric.py"
FOLDER = "luminaires"

# circuit -> (TYPE, insert rotation): +L (rotation 0: +x) turned to the wall
AISLE = {"C01": ("washer-north", 90.0), "C02": ("washer-south", 270.0)}

LATERAL = np.arange(0.0, 90.01, 2.5)          # types A and B: lateral symmetry


def files() -> dict[str, str]:
    """File name (in FOLDER) -> text."""
    return {
        "washer-a.ies": sp.ies_text(sp.wall_washer, "A", horizontal=LATERAL, lumens=2500.0,
                                    efficiency=0.9, standard="IES:LM-63-2019"),
        "washer.ldt": sp.ldt_text(sp.wall_washer, 2, c_step=7.5, lumens=2500.0),
        "lambert-c.ies": sp.ies_text(sp.lambertian, "C", lumens=2500.0, efficiency=0.8,
                                     opening=(-0.5, -0.5, 0.0)),
        "spot-b.ies": sp.ies_text(sp.spot(8.0), "B", horizontal=LATERAL, lumens=1500.0,
                                  efficiency=0.85),
        "spot.ldt": sp.ldt_text(sp.spot(4.0), 4, lumens=1100.0, area_mm=(120.0, 120.0)),
    }


def photometric(name: str, color, file: str) -> dict:
    return {"type": name, "color": color,
            "distribution": {"kind": "ies", "file": f"{FOLDER}/{file}"}}


def lum_types() -> list[dict]:
    """The hall's types, its hall fixtures photometric (no lumens: the file's own)."""
    kept = {t["type"]: t for t in hall.lum_types()}
    pendant, spot, down = (kept[k]["color"] for k in ("pendant", "spot", "downlight"))
    return [
        photometric("washer-north", pendant, "washer-a.ies"),
        photometric("washer-south", pendant, "washer.ldt"),
        photometric("pendant", pendant, "lambert-c.ies"),
        photometric("spot", spot, "spot-b.ies"),
        photometric("downlight", down, "spot.ldt"),
        kept["2x4-troffer"], kept["undercabinet"],
    ]


def write_lum(path: str) -> None:
    """The schedule (version 1.1: photometric types may leave out lumens)."""
    header = {"format": "walkthrough.lum", "version": "1.1",
              "provenance": [{"program": PROGRAM, "version": __version__,
                              "args": [], "inputs": []}]}
    records = [{"kind": "type", **t} for t in lum_types()]
    records += [{"kind": "circuit", "name": c, "level": 1.0, "label": label}
                for c, label in hall.CIRCUITS.items()]
    data = jsonl.dumps(header, records)
    with open(path, "wb") as f:
        f.write(lum.dumps(lum.read(data, name=path)))


def generate(outdir: str) -> str:
    """Write the sample into outdir; return the summary line."""
    kit = dxfkit.Kit("ft")
    hall.draw(kit, AISLE)
    base = os.path.join(outdir, NAME)
    dxfkit.save(kit.doc, base + ".dxf")
    dxfkit.write_path(base + ".path", PROGRAM, "ft", hall.path_records())
    dxfkit.write_scmap(base + ".scmap", PROGRAM, dxfkit.SCMAP_RULES)
    os.makedirs(os.path.join(outdir, FOLDER), exist_ok=True)
    for file, text in files().items():
        with open(os.path.join(outdir, FOLDER, file), "w", newline="") as f:
            f.write(text)
    write_lum(base + ".lum")
    return dxfkit.summary(NAME, kit.model, f"{len(files())} photometric files, "
                          f"{len(hall.CIRCUITS)} circuits")


if __name__ == "__main__":
    print(generate(dxfkit.output_dir(os.path.dirname(os.path.abspath(__file__)))),
          file=sys.stderr)
