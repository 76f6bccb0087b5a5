"""Review by meaning: what changed between two files of the chain, and a
stable text rendering of one file for git.

walkdiff compares two files of one format (any format of the chain, the
binary display file included) and says what changed in the terms of that
format: polygons added, removed or moved; surfaces whose attributes changed;
circuits and emitters; cells split or merged, portals, PVS gains and losses
and the speedup; per circuit the patches whose radiosity moved beyond a
tolerance; display levels, encodings and colour error; paths and templates.
Provenance comes first: which program, which arguments, which inputs.

    report      Tolerances, Section and Report: findings as text, JSON or one
                line; how findings write numbers, values and lists of ids
    header      provenance and header fields: compared, rendered, the model's name
    poly ... lum  one module per format (as formats/): compare(a, b, tol) gives its
                sections, render(obj, tol) its lines for --textconv
    lines       a JSON Lines format with no module here yet: records as lines
    gitdiff     walkdiff as git's external diff driver (diff.*.command): one
                call's 7 arguments to a `diff --git` header and the findings

`compare` and `textconv` below are the two entry points (stages/walkdiff.py).

Floor 5: may import formats, walklib.cli and every subpackage on floors 1 to 4.
"""
from __future__ import annotations

import importlib

import orjson

from formats import jsonl, registry
from walklib.diff import header, lines
from walklib.diff.report import Report, Section, Tolerances


# The modules here that are not a format's
HELPERS = ("report", "header", "lines", "gitdiff")


class Refused(Exception):
    """Two files that cannot be compared (other formats, other models, or a
    file that is not of the chain), said in one line."""


def _module(fmt: str):
    """The walklib.diff module of format `fmt` ("walkthrough.cell" ->
    walklib.diff.cell), or None for a format that has none yet."""
    short = fmt.split(".", 1)[1]
    if short in HELPERS:
        return None
    name = f"walklib.diff.{short}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        return None


def read(data: bytes, name: str):
    """(format name, header dict, the file read by its format module).

    A file without a header line naming a known format is Refused; one that
    breaks its format raises the reader's FormatError.
    """
    fmt = jsonl.peek_format(data)
    if fmt is None:
        raise Refused(f"{name}:1: not a walkthrough file (no JSON header line with a "
                      "format field)")
    try:
        module = registry.module(fmt)
    except (registry.UnknownFormat, registry.MissingFormat) as exc:
        raise Refused(f"{name}:1: {exc}") from None
    obj = module.read(data, name)
    return fmt, orjson.loads(data.split(b"\n", 1)[0]), obj


def kind(fmt: str, obj) -> str:
    """The format as a reader names it: patch files by level (.1.patch, .0.patch)."""
    if fmt == "walkthrough.patch":
        return f"{fmt} level {obj.level}"
    return fmt


def compare(a_data: bytes, a_name: str, b_data: bytes, b_name: str,
            tol: Tolerances, any_model: bool = False) -> Report:
    """The Report of what changed from file A to file B.

    Refused where the two are of other formats (or patch levels), or of
    other models (the root input of their provenance, unless `any_model`).
    """
    fmt_a, head_a, a = read(a_data, a_name)
    fmt_b, head_b, b = read(b_data, b_name)
    if kind(fmt_a, a) != kind(fmt_b, b):
        raise Refused(f"{a_name} is {kind(fmt_a, a)}, {b_name} is {kind(fmt_b, b)}: "
                      "walkdiff compares two files of one format")
    model_a, model_b = header.model_of(head_a), header.model_of(head_b)
    if not any_model and model_a and model_b and model_a != model_b:
        raise Refused(f"{a_name} is of model {model_a}, {b_name} of model {model_b}: "
                      "walkdiff compares two versions of one model's file "
                      "(--any-model compares them anyway)")
    module = _module(fmt_a)
    body = module.compare(a, b, tol) if module else lines.compare(a_data, b_data, tol)
    sections = header.compare(head_a, head_b) + body
    return Report(kind(fmt_a, a), a_name, b_name, sections, tol, a_data == b_data)


def textconv(data: bytes, name: str, tol: Tolerances) -> str:
    """One file as stable text whose line diff reads as a semantic diff.

    The header (provenance one line per program run, input paths as file
    names), the format's walkinfo summary, then one line per entity (polygon,
    surface, circuit, cell, patch polygon, event) in a stable order, numbers
    rounded to `tol.digits` significant digits.
    """
    fmt, head, obj = read(data, name)
    module = registry.module(fmt)
    text = header.render(head)
    text += ["summary:"] + ["  " + s for s in module.summary(obj)]
    own = _module(fmt)
    text += own.render(obj, tol) if own else lines.render(data)
    return "\n".join(text) + "\n"


__all__ = ["Refused", "Report", "Section", "Tolerances", "compare", "textconv", "read"]
