"""walkinfo: one screen per good file, one located line and exit 1 for a bad one."""
from __future__ import annotations

import json

import pytest

from formats import registry
from stages import walkinfo
from test_formats import example_bytes, make_display


@pytest.mark.parametrize("fmt", list(registry.MODULES))
def test_summary_of_each_format(fmt, tmp_path, capsys):
    f = tmp_path / "model.file"
    data = example_bytes(fmt)
    f.write_bytes(data)
    assert walkinfo.main([str(f)]) == 0
    out, err = capsys.readouterr()
    first = out.splitlines()[0]
    # The version the file was written at: the module's, or an older one where the
    # file needs nothing newer (a partition or cell file without a frame is 1.0)
    version = json.loads(data.split(b"\n", 1)[0])["version"] if data[:1] == b"{" else \
        registry.module(fmt).VERSION
    assert version.split(".")[0] == registry.module(fmt).VERSION.split(".")[0]
    assert first.startswith(f"{f}: {fmt} {version}")
    assert len(out.splitlines()) > 2 and err == ""


def test_provenance_is_one_line_per_run(tmp_path, capsys):
    f = tmp_path / "m.partition"
    f.write_bytes(example_bytes("walkthrough.partition"))
    assert walkinfo.main([str(f)]) == 0
    out = capsys.readouterr().out
    assert "  by dxf2poly 0.1.0: three-rooms.dxf  <- three-rooms.dxf@abababab" in out
    assert "  nodes: 5  cells: 3  depth: 2" in out


def test_broken_file_exits_1_naming_line_and_nothing_on_stdout(tmp_path, capsys):
    good = tmp_path / "good.cell"
    good.write_bytes(example_bytes("walkthrough.cell"))
    lines = example_bytes("walkthrough.cell").split(b"\n")
    lines[2] = lines[2].replace(b'"cell":1', b'"cell":"one"')
    bad = tmp_path / "bad.cell"
    bad.write_bytes(b"\n".join(lines))
    assert walkinfo.main([str(good), str(bad)]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith(f"walkinfo: {bad}:3: field 'cell'") and err.count("\n") == 1


def test_unknown_and_unidentified_files(tmp_path, capsys):
    odd = tmp_path / "odd.jsonl"
    odd.write_text('{"format": "walkthrough.nurbs", "version": "1.0"}\n')
    assert walkinfo.main([str(odd)]) == 1
    assert "unknown format 'walkthrough.nurbs'" in capsys.readouterr().err
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    assert walkinfo.main([str(text)]) == 1
    assert f"{text}:1: not a walkthrough file" in capsys.readouterr().err
    assert walkinfo.main([str(tmp_path / "missing.poly")]) == 4


def test_dump_prints_a_display_file_as_text(tmp_path, capsys):
    f = tmp_path / "m.display"
    f.write_bytes(example_bytes("walkthrough.display"))
    assert walkinfo.main(["--dump", str(f)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("{\n") and "node 2: level 1 parent 0 face 5 6 9 8" in out
    from formats import display
    assert out == display.dump_text(make_display())
    p = tmp_path / "m.poly"
    p.write_bytes(example_bytes("walkthrough.poly"))
    assert walkinfo.main(["--dump", str(p)]) == 2
