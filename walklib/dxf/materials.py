"""Surface materials: colour to reflectance, the default rules, rule matching.

dxf2poly's --map and dxf2sc both ask the same question of a surface-mapping
file (formats/scmap.py): which rule is the first to match a polygon's
effective layer, innermost block and effective colour? This module answers it
once, and holds the colour conventions dxf2sc falls back on:

- a true colour is a measured reflectance: rho = rgb / 255;
- an ACI colour is a paint colour of unknown reflectance: rho = 0.8 rgb / 255
  (ezdxf.colors.aci2rgb gives the rgb);
- reflectances are clamped to [0, RHO_MAX] per channel, so that no surface
  reflects all the light it receives;
- the built-in default rules (walklib/dxf/ncs_defaults.scmap) give the NCS/AIA
  layer names and the EnergyPlus colour convention their materials;
- failing those, a layer named as glass (`is_glass_name`: GLASS, GLAZ or
  WINDOW in it and no part round a pane, or the "Gl" abbreviation of
  Radiance models: GlDay, GlView, Gl_South) is clear glass (GLASS).
"""
from __future__ import annotations

import re
from functools import lru_cache
from importlib import resources

from ezdxf.colors import aci2rgb


RHO_MAX = 0.95
ACI_PAINT = 0.8

# The built-in rules, package data beside this module
DEFAULTS = "ncs_defaults.scmap"


# Clear glass where only the name says glass: 8% reflected, 80% passed on
GLASS = {"reflectance": [0.08, 0.08, 0.08], "transmittance": [0.8, 0.8, 0.8], "opaque": False}
GLASS_WORDS = ("glass", "glaz", "window")
NOT_GLASS_WORDS = ("frame", "sill", "mullion", "jamb", "trim", "lintel", "door", "blind",
                   "shade", "curtain")
GL_ABBREVIATION = re.compile(r"^Gl([A-Z0-9_\-]|$)")


def is_glass_name(layer: str) -> bool:
    """Whether a layer's name says glass: GLASS, GLAZ or WINDOW in any case
    with no FRAME, SILL, MULLION, JAMB, TRIM, LINTEL, DOOR, BLIND, SHADE or
    CURTAIN, or "Gl" then a capital, digit, _ or - (GlDay, GlView, Gl_S)."""
    lowered = layer.lower()
    if any(w in lowered for w in NOT_GLASS_WORDS):
        return False
    return any(w in lowered for w in GLASS_WORDS) or bool(GL_ABBREVIATION.match(layer))


def aci_reflectance(aci: int) -> list[float]:
    """Paint reflectance of an AutoCAD Color Index: 0.8 rgb / 255."""
    return [ACI_PAINT * c / 255.0 for c in aci2rgb(aci)]


def true_colour_reflectance(rgb: tuple[int, int, int]) -> list[float]:
    """Measured reflectance stored as a true colour: rgb / 255."""
    return [c / 255.0 for c in rgb]


def clamp_reflectance(rho: list[float]) -> tuple[list[float], bool]:
    """rho clamped per channel to [0, RHO_MAX], and whether any channel moved."""
    out = [min(max(float(c), 0.0), RHO_MAX) for c in rho]
    return out, out != [float(c) for c in rho]


@lru_cache(maxsize=None)
def default_rules():
    """The built-in NCS/AIA and EnergyPlus rules (a formats.scmap.ScMap)."""
    from formats import scmap
    data = resources.files(__package__).joinpath(DEFAULTS).read_bytes()
    return scmap.read(data, name=DEFAULTS)
