"""The DXF front end's parse cache: the four dxf2* programs parse a drawing
once, write the same bytes with or without it, and ignore an entry that is
cut short, not their own, or written by someone else."""
from __future__ import annotations

import hashlib
import os

import pytest

from stages import dxf2circuit, dxf2poly, dxf2sc, dxf2template
from walklib.dxf import cache, dxfscene


@pytest.fixture
def sample(sample_chain, tmp_path):
    """The three-room sample's DXF, surface map and schedule copied to tmp_path."""
    src = sample_chain("threeroom", "dxf")
    for ext in ("dxf", "scmap", "lum"):
        (tmp_path / f"m.{ext}").write_bytes(open(f"{src}.{ext}", "rb").read())
    return str(tmp_path / "m")


def front_end(s: str, out: str) -> dict[str, bytes]:
    """The four programs as the Makefile runs them; their outputs' bytes."""
    o = f"{out}/m"
    assert dxf2poly.main(["-q", "--map", s + ".scmap", s + ".dxf", "-o", o + ".poly"]) == 0
    assert dxf2sc.main(["-q", "--map", s + ".scmap", s + ".dxf", o + ".poly",
                        "-o", o + ".sc"]) == 0
    assert dxf2circuit.main(["-q", "--schedule", s + ".lum", s + ".dxf", o + ".poly",
                             o + ".sc", "-o", o + ".circuit"]) == 0
    assert dxf2template.main(["-q", "--circuit", o + ".circuit", s + ".dxf", o + ".poly",
                              "-o", o + ".template"]) == 0
    return {e: open(f"{o}.{e}", "rb").read() for e in ("poly", "sc", "circuit", "template")}


@pytest.fixture
def parses(monkeypatch):
    """How many times ezdxf's reader ran."""
    calls = []
    real = dxfscene._load

    def counted(inp, msgs):
        calls.append(inp.name)
        return real(inp, msgs)

    monkeypatch.setattr(dxfscene, "_load", counted)
    return calls


def test_the_four_programs_parse_once_and_write_the_same_bytes(sample, tmp_path, monkeypatch,
                                                                parses):
    out = tmp_path / "out"
    out.mkdir()
    folder = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV, "off")
    without = front_end(sample, str(out))
    assert len(parses) == 4 and not folder.exists()

    monkeypatch.setenv(cache.ENV, str(folder))
    parses.clear()
    with_cache = front_end(sample, str(out))
    assert len(parses) == 1                          # dxf2poly parsed, the others loaded
    assert with_cache == without                     # cmp, file by file
    entries = os.listdir(folder)
    assert len(entries) == 1 and entries[0].startswith("dxf-")
    assert front_end(sample, str(out)) == without and len(parses) == 1


def test_a_broken_or_foreign_entry_is_ignored(sample, tmp_path, monkeypatch, parses):
    folder = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV, str(folder))
    poly = str(tmp_path / "m.poly")
    assert dxf2poly.main(["-q", sample + ".dxf", "-o", poly]) == 0
    first = open(poly, "rb").read()
    (entry,) = folder.iterdir()
    data = entry.read_bytes()
    assert cache.load(str(folder), "0" * 64) is None        # another drawing's name

    entry.write_bytes(data[: len(data) // 2])        # cut short: parsed again, replaced
    assert dxf2poly.main(["-q", sample + ".dxf", "-o", poly]) == 0
    assert open(poly, "rb").read() == first and len(parses) == 2
    digest = hashlib.sha256(open(sample + ".dxf", "rb").read()).hexdigest()
    assert cache.load(str(folder), digest) is not None     # whole again

    entry.chmod(0o666)                                # others may write it: never loaded
    assert dxf2poly.main(["-q", sample + ".dxf", "-o", poly]) == 0
    assert len(parses) == 3 and open(poly, "rb").read() == first

    entry.chmod(0o600)                                # a changed drawing: another digest
    drawing = open(sample + ".dxf", "rb").read()
    open(sample + ".dxf", "wb").write(b"999\nchanged\n" + drawing)   # a comment first
    assert dxf2poly.main(["-q", sample + ".dxf", "-o", poly]) == 0
    assert len(parses) == 4 and len(list(folder.iterdir())) == 2


def test_the_warnings_of_reading_come_back_with_the_drawing(sample, tmp_path, monkeypatch,
                                                             parses):
    """A DXF without its final EOF is read with a counted warning, which the
    header's counts record: the same when the drawing comes from the cache."""
    data = open(sample + ".dxf", "rb").read()
    cut = data[:data.rindex(b"EOF")].rstrip().removesuffix(b"0").rstrip() + b"\n"
    open(sample + ".dxf", "wb").write(cut)
    monkeypatch.setenv(cache.ENV, str(tmp_path / "cache"))
    poly = str(tmp_path / "m.poly")
    outs = []
    for _ in range(2):
        assert dxf2poly.main(["-q", sample + ".dxf", "-o", poly]) == 0
        outs.append(open(poly, "rb").read())
    assert len(parses) == 1 and outs[0] == outs[1]
    assert b"ends without EOF" in outs[0].split(b"\n", 1)[0]


def test_where_the_cache_lives(tmp_path, monkeypatch):
    for off in ("", "off", " "):
        monkeypatch.setenv(cache.ENV, off)
        assert cache.folder() is None
    monkeypatch.delenv(cache.ENV)
    assert cache.folder() is None
    monkeypatch.setenv(cache.ENV, str(tmp_path / "c"))
    assert cache.folder() == str(tmp_path / "c")


def test_the_folder_keeps_the_latest_entries(sample, tmp_path, monkeypatch):
    monkeypatch.setattr(cache, "KEEP", 2)
    folder = str(tmp_path / "c")
    for i in range(4):
        cache.store(folder, str(i) * 64, {"drawing": i}, {})
        os.utime(os.path.join(folder, f"dxf-{str(i) * 40}.pickle"), (i, i))
    cache.store(folder, "9" * 64, {"drawing": 9}, {})
    assert sorted(os.listdir(folder)) == [f"dxf-{'3' * 40}.pickle", f"dxf-{'9' * 40}.pickle"]
    assert cache.load(folder, "9" * 64) == ({"drawing": 9}, {})
