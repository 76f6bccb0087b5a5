"""walkdiff: what changed between two files of the chain, by meaning.

Each pair is made by running a stage of the three-room chain twice with one
option changed (another seed, method, threshold, encoding ...), or, for the
hand-written formats, by changing one rule; the summary says what that
option changes. Equal files report equal; files of two formats or models
are refused in one line; git diffs `walkdiff --textconv` renderings.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from formats import lum, scmap
from stages import (cells, coarsen, dedupe, dxf2circuit, dxf2poly, dxf2sc, dxf2template,
                    mkdisplay, mkpath, openings, partition, radiosity, retess, walkdiff)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _run(stage, *argv) -> None:
    assert stage.main(["-q", *map(str, argv)]) == 0, (stage.__name__, argv)


@pytest.fixture(scope="module")
def pairs(sample_chain, tmp_path_factory):
    """name -> (A, B): the three-room chain's file and its variant with one option changed."""
    s = sample_chain("threeroom", "display")
    d = tmp_path_factory.mktemp("walkdiff")
    v = str(d / "v")
    _run(radiosity, "--jobs", "1", "--seed", "2", f"{s}.poly", f"{s}.sc", f"{s}.circuit",
         "-o", f"{v}.1.patch")
    _run(coarsen, "--poly", f"{s}.poly", f"{v}.1.patch", "-o", f"{v}.0.patch")
    _run(cells, "--method", "sampling", "--sc", f"{s}.sc", "--jobs", "1", f"{s}.partition",
         f"{s}.poly", "-o", f"{v}.s.cell")
    _run(partition, "--sc", f"{s}.sc", "--threshold", "0.95", f"{s}.poly", "-o", f"{v}.partition")
    _run(cells, "--sc", f"{s}.sc", "--jobs", "1", f"{v}.partition", f"{s}.poly", "-o", f"{v}.cell")
    _run(openings, f"{s}.poly", "-o", f"{v}.open.poly")
    _run(dedupe, f"{v}.open.poly", "-o", f"{v}.dedupe.poly")
    _run(retess, f"{v}.dedupe.poly", "-o", f"{v}.repaired.poly")
    _run(dxf2sc, f"{s}.dxf", f"{s}.poly", "-o", f"{v}.sc")
    _run(dxf2circuit, f"{s}.dxf", f"{s}.poly", f"{s}.sc", "-o", f"{v}.circuit")
    _run(dxf2template, "--extras-layer", "E-LITE*", "--circuit", f"{s}.circuit", f"{s}.dxf",
         f"{s}.poly", "-o", f"{v}.template")
    _run(mkdisplay, "--encoding", "compact", f"{s}.0.patch", f"{s}.1.patch", f"{s}.partition",
         f"{s}.cell", f"{s}.template", "-o", f"{v}.compact.display")
    _run(mkdisplay, f"{s}.0.patch", f"{s}.1.patch", f"{s}.partition", f"{v}.s.cell",
         f"{s}.template", "-o", f"{v}.sampled.display")
    _run(mkpath, f"{s}.partition", f"{s}.cell", f"{s}.poly", f"{s}.sc", "-o", f"{v}.a.path")
    _run(mkpath, "--speed", "2", f"{s}.partition", f"{s}.cell", f"{s}.poly", f"{s}.sc",
         "-o", f"{v}.b.path")
    sm = scmap.read(f"{s}.scmap")
    sm.rules[0].fields["reflectance"] = [0.4, 0.4, 0.4]
    with open(f"{v}.scmap", "wb") as f:
        f.write(scmap.dumps(sm))
    schedule = lum.read(f"{s}.lum")
    next(iter(schedule.types.values()))["lumens"] = 2500.0
    with open(f"{v}.lum", "wb") as f:
        f.write(lum.dumps(schedule))
    return {"poly": (f"{s}.poly", f"{v}.repaired.poly"), "sc": (f"{s}.sc", f"{v}.sc"),
            "circuit": (f"{s}.circuit", f"{v}.circuit"),
            "template": (f"{s}.template", f"{v}.template"),
            "partition": (f"{s}.partition", f"{v}.partition"),
            "cell": (f"{s}.cell", f"{v}.s.cell"), "recut cell": (f"{s}.cell", f"{v}.cell"),
            "1.patch": (f"{s}.1.patch", f"{v}.1.patch"),
            "0.patch": (f"{s}.0.patch", f"{v}.0.patch"),
            "display": (f"{s}.display", f"{v}.compact.display"),
            "sampled display": (f"{s}.display", f"{v}.sampled.display"),
            "path": (f"{v}.a.path", f"{v}.b.path"), "scmap": (f"{s}.scmap", f"{v}.scmap"),
            "lum": (f"{s}.lum", f"{v}.lum")}


def walk(capsys, *argv):
    """(status, stdout, stderr) of walkdiff in this process."""
    status = walkdiff.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def sections(capsys, a, b, *options) -> dict:
    """--json's sections by title."""
    status, out, _ = walk(capsys, "--json", *options, a, b)
    doc = json.loads(out)
    assert status == (0 if doc["equal"] else 1)
    return {s["title"]: s for s in doc["sections"]}


# ---------------------------------------------------------------- equal and refused

@pytest.mark.parametrize("name", ["poly", "sc", "circuit", "template", "partition", "cell",
                                  "1.patch", "0.patch", "display", "path", "scmap", "lum"])
def test_a_file_is_identical_to_itself(pairs, name, capsys):
    a = pairs[name][0]
    status, out, err = walk(capsys, a, a)
    assert (status, err) == (0, "")
    assert out.strip().endswith(": identical")


def test_the_same_chain_built_in_another_folder_is_equal(pairs, tmp_path, capsys):
    """Provenance names inputs by file name: two folders' .poly differ in bytes, not in meaning."""
    dxf = pairs["poly"][0][:-len(".poly")] + ".dxf"
    for folder in ("one", "two"):
        os.mkdir(tmp_path / folder)
        shutil.copy(dxf, tmp_path / folder / "threeroom.dxf")
        _run(dxf2poly, tmp_path / folder / "threeroom.dxf", "-o", tmp_path / folder / "m.poly")
    a, b = tmp_path / "one" / "m.poly", tmp_path / "two" / "m.poly"
    assert a.read_bytes() != b.read_bytes()
    status, out, _ = walk(capsys, a, b)
    assert status == 0 and out.strip().endswith("equal within the tolerances"), out


def test_two_formats_two_levels_and_two_models_are_refused_in_one_line(pairs, sample_chain,
                                                                      capsys):
    for a, b, words in ((pairs["poly"][0], pairs["cell"][0], "walkthrough.poly"),
                        (pairs["1.patch"][0], pairs["0.patch"][0], "level 1"),
                        (pairs["poly"][0], sample_chain("office", "poly") + ".poly",
                         "of model threeroom")):
        status, out, err = walk(capsys, a, b)
        assert status == 2 and out == ""
        assert err.count("\n") == 1 and err.startswith("walkdiff: ") and words in err, err
    status, out, _ = walk(capsys, "--any-model", pairs["poly"][0],
                          sample_chain("office", "poly") + ".poly")
    assert status == 1 and "polygons" in out


def test_the_binary_display_and_files_not_of_the_chain_are_refused_in_one_line(pairs, tmp_path,
                                                                             capsys):
    text = tmp_path / "notes.cell"
    text.write_text("not a model\n")
    for a, b, words in ((pairs["display"][0], pairs["cell"][0],
                         "is walkthrough.display, "),
                        (text, pairs["cell"][0], "notes.cell:1: not a walkthrough file"),
                        ("-", "-", "stdin holds one file")):
        status, out, err = walk(capsys, "--json", a, b)
        assert (status, out) == (2, "")
        assert err.count("\n") == 1 and words in err, err


def test_trouble_is_status_2_and_a_missing_file_4(pairs, tmp_path, capsys):
    broken = tmp_path / "broken.cell"
    lines = open(pairs["cell"][0], "rb").read().split(b"\n")
    lines[1] = lines[1].replace(b'"cell":0', b'"cell":"zero"')
    broken.write_bytes(b"\n".join(lines))
    status, out, err = walk(capsys, pairs["cell"][0], broken)
    assert (status, out) == (2, "") and f"{broken}:2: field 'cell'" in err
    assert walk(capsys, pairs["cell"][0])[0] == 2                 # one file, no --textconv
    assert walk(capsys, "--json", "--stat", *pairs["cell"])[0] == 2
    assert walk(capsys, pairs["cell"][0], tmp_path / "missing.cell")[0] == 4


def test_the_man_page_gives_walkdiffs_own_statuses(capsys):
    assert walkdiff.main(["--help"]) == 0
    text = capsys.readouterr().out
    status = text.split("\nEXIT STATUS\n")[1].split("\nSEE ALSO\n")[0]
    assert text.count("\nEXIT STATUS\n") == 1
    for line in ("    0   A and B are equal", "    1   A and B differ", "    2   trouble",
                 "    4   a file could not be read"):
        assert line in status
    assert "diff.walkthrough.textconv" in text and "make git-diff-setup" in text
    assert "git config diff.walkthrough.command 'walkdiff --git-external'" in text
    assert "git log -p --ext-diff" in text


# ---------------------------------------------------------------- each format

def test_poly_repaired_against_unrepaired(pairs, capsys):
    s = sections(capsys, *pairs["poly"])
    assert s["provenance"]["changed"]
    added = [r["program"] for r in s["provenance"]["data"]["programs"] if r.get("only_in") == "B"]
    assert added == ["openings", "dedupe", "retess"]
    # retess closes T-junctions: vertices inserted on edges reshape polygons without moving them
    reshaped = s["polygons"]["data"]["reshaped"]
    assert reshaped and all(r["vertices"][1] > r["vertices"][0] for r in reshaped)
    assert max(r["displacement"] for r in reshaped) < 1e-9
    geometry = s["geometry"]["data"]
    assert geometry["only_in_a"]["count"] == geometry["only_in_b"]["count"] == len(reshaped)
    assert geometry["only_in_a"]["area"] == pytest.approx(geometry["only_in_b"]["area"])


def test_poly_moved_and_removed_polygons_by_id_and_geometry(pairs, tmp_path, capsys):
    from formats import poly
    pf = poly.read(pairs["poly"][0])
    pf.polygons[3].vertices = pf.polygons[3].vertices + [0.0, 0.0, 0.25]
    del pf.polygons[7]
    moved = tmp_path / "moved.poly"
    moved.write_bytes(poly.dumps(pf))
    s = sections(capsys, pairs["poly"][0], moved)
    assert s["polygons"]["data"]["removed"] == [7]
    assert s["polygons"]["data"]["moved"] == [{"id": 3, "displacement": pytest.approx(0.25)}]
    assert s["geometry"]["data"]["only_in_a"]["ids"] == [3, 7]
    assert s["geometry"]["data"]["only_in_b"]["ids"] == [3]
    _, text, _ = walk(capsys, pairs["poly"][0], moved)
    assert "moved: 1, largest displacement 0.25 dam (polygon 3" in text


def test_sc_without_the_surface_map(pairs, capsys):
    s = sections(capsys, *pairs["sc"])
    assert "no longer reads threeroom.scmap" in "\n".join(s["provenance"]["lines"])
    changed = s["surfaces"]["data"]["changed"]
    assert changed["A-WALL"]["reflectance"] == [[0.6, 0.58, 0.55], [0.5, 0.5, 0.5]]
    assert set(changed["E-LITE-LENS"]) == {"rule"}


def test_circuit_without_the_luminaire_schedule(pairs, capsys):
    s = sections(capsys, *pairs["circuit"])
    data = s["circuits"]["data"]
    assert data["lumens"] == [9600.0, 3000.0]
    assert data["circuits"]["C01"]["changed"]["area 4B"]["lumens"] == [3200.0, 1000.0]


def test_template_with_extras(pairs, capsys):
    s = sections(capsys, *pairs["template"])
    assert s["extra records"]["changed"] and not s["viewpoint records"]["changed"]
    assert s["extra records"]["data"]["count"][0] == 0
    assert len(s["extra records"]["data"]["only_in_b"]) == s["extra records"]["data"]["count"][1]


def test_partition_at_another_threshold_merges_the_rooms(pairs, capsys):
    s = sections(capsys, *pairs["partition"])
    assert s["header"]["data"]["fields"]["threshold"] == [0.55, 0.95]
    assert s["cells"]["data"]["merged"] == {"0": [0, 1, 2]}
    assert s["splitting planes"]["data"]["only_in_b"] == []


def test_cell_sampled_against_conservative(pairs, capsys):
    """A sampled PVS is a subset of the conservative one: only losses, a higher speedup."""
    s = sections(capsys, *pairs["cell"])
    assert s["header"]["data"]["fields"]["method"] == ["conservative", "sampling"]
    assert s["cells"]["data"]["kept"] == 3 and not s["cells"]["changed"]
    pvs = s["PVS"]["data"]
    assert pvs["gained"] == 0 and pvs["lost"] > 0
    assert pvs["total"][0] - pvs["total"][1] == pvs["lost"]
    assert sum(len(c["lost"]) for c in pvs["cells"]) == pvs["lost"]
    speed = s["speedup"]["data"]["average"]
    assert speed[1] > speed[0]


def test_cell_of_another_partition_is_matched_by_box(pairs, capsys):
    s = sections(capsys, *pairs["recut cell"])
    assert s["cells"]["data"]["merged"] == {"0": [0, 1, 2]}
    assert s["portals"]["data"]["count"][1] == 0


def test_radiosity_of_two_seeds(pairs, capsys):
    s = sections(capsys, *pairs["1.patch"])
    args = s["provenance"]["data"]["programs"][0]["args"]
    assert "--seed" in args[1] and "--seed" not in args[0]
    assert not s["patches"]["changed"]
    for name, c in s["radiosity"]["data"]["circuits"].items():
        assert c["compared"] == s["radiosity"]["data"]["compared"] > 0
        assert 0 < c["moved"] < c["compared"] and c["largest"] > 0.01
        # Monte Carlo noise, not a bias: the mean exitance moves far less than a patch does
        assert c["mean_exitance"][1] == pytest.approx(c["mean_exitance"][0], rel=0.01)
    # a tolerance above every change: the light is equal, the provenance still is not
    loose = sections(capsys, *pairs["1.patch"], "--tolerance", "10")
    assert not loose["radiosity"]["changed"] and loose["provenance"]["changed"]


def test_coarse_patches_of_two_seeds(pairs, capsys):
    s = sections(capsys, *pairs["0.patch"])
    assert "coarsen: input threeroom.1.patch -> v.1.patch, changed" in \
        "\n".join(s["provenance"]["lines"])
    assert all(c["compared"] == 35 for c in s["radiosity"]["data"]["circuits"].values())


def test_display_compact_against_full(pairs, capsys):
    s = sections(capsys, *pairs["display"])
    assert s["encoding"]["data"]["encoding"] == ["full", "compact"]
    assert not s["display lists"]["changed"] and not s["levels"]["changed"]
    colours = s["colours"]["data"]
    assert colours["compared"] == "vertices"
    for c in colours["circuits"].values():
        assert 0 < c["largest"] < 0.1 and c["rms"] < 0.01


def test_display_of_the_sampled_pvs(pairs, capsys):
    s = sections(capsys, *pairs["sampled display"])
    lists = s["display lists"]["data"]
    assert lists["gained"] == 0 and lists["lost"] > 0
    assert lists["speedup"]["average"][1] > lists["speedup"]["average"][0]
    assert not s["colours"]["changed"]


def test_path_at_another_speed(pairs, capsys):
    s = sections(capsys, *pairs["path"])
    assert s["timing"]["data"]["duration"][1] < s["timing"]["data"]["duration"][0]
    assert s["keys"]["data"]["retimed"] and not s["keys"]["data"]["moved"]


def test_scmap_and_lum_one_rule_changed(pairs, capsys):
    s = sections(capsys, *pairs["scmap"])
    assert s["rules"]["data"]["changed"] == {"1": {"reflectance": [[0.6, 0.58, 0.55],
                                                                    [0.4, 0.4, 0.4]]}}
    s = sections(capsys, *pairs["lum"])
    assert s["types"]["data"]["changed"]["2x4-troffer"]["lumens"] == [3200.0, 2500.0]
    assert not s["circuits"]["changed"]


def test_a_format_with_no_module_here_is_compared_record_by_record(pairs, monkeypatch, capsys):
    from walklib import diff
    monkeypatch.setattr(diff, "_module", lambda fmt: None)
    s = sections(capsys, *pairs["scmap"])
    assert s["records"]["data"] == {"count": [12, 12], "only_in_a": 1, "only_in_b": 1}
    assert walk(capsys, "--textconv", pairs["scmap"][1])[1].count('"reflectance":[0.4,0.4,0.4]') == 1


def test_stat_is_one_line_and_text_starts_with_provenance(pairs, capsys):
    status, out, _ = walk(capsys, "--stat", *pairs["cell"])
    assert status == 1 and out.count("\n") == 1
    assert "PVS +0 -" in out and "speedup avg" in out
    _, text, _ = walk(capsys, *pairs["cell"])
    assert text.splitlines()[1] == "provenance"


# ---------------------------------------------------------------- git

@pytest.mark.parametrize("name", ["cell", "display"])
def test_textconv_is_stable_text_of_one_file(pairs, name, capsys):
    a, b = pairs[name]
    status, one, _ = walk(capsys, "--textconv", a)
    assert status == 0 and one.startswith("format: walkthrough.")
    assert walk(capsys, "--textconv", a)[1] == one
    assert walk(capsys, "--textconv", b)[1] != one


def test_textconv_prints_a_broken_file_and_keeps_going(tmp_path, capsys):
    bad = tmp_path / "bad.poly"
    bad.write_text('{"format": "walkthrough.poly", "version": "9.0"}\n')
    status, out, _ = walk(capsys, "--textconv", bad)
    assert status == 0 and out.startswith("walkdiff: not read: ") and "major version 9" in out


def _git_env() -> dict:
    return {**os.environ, "GIT_CONFIG_GLOBAL": os.devnull, "GIT_CONFIG_NOSYSTEM": "1",
            "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
            "GIT_COMMITTER_EMAIL": "t@t", "GIT_PAGER": "cat", "PAGER": "cat"}


def _findings(a, b, path) -> str:
    """walkdiff's text of A against B, named as git names the two versions of `path`."""
    from walklib import diff
    report = diff.compare(open(a, "rb").read(), f"a/{path}", open(b, "rb").read(),
                          f"b/{path}", diff.Tolerances())
    return report.text()


def test_git_diff_prints_walkdiffs_findings_and_log_p_with_ext_diff(pairs, tmp_path, capsys):
    """make git-diff-setup in a fresh repository; a .cell, a .1.patch and the binary
    display file committed, then changed (another method, seed and encoding), a
    file deleted, one added, one rebuilt in another folder (equal by meaning)."""
    if shutil.which("git") is None or shutil.which("make") is None:
        pytest.skip("git and make are needed")
    repo = tmp_path / "repo"
    repo.mkdir()
    env = _git_env()

    def git(*argv):
        return subprocess.run(["git", *argv], cwd=repo, env=env, check=True,
                              capture_output=True, text=True).stdout

    git("init", "-q")
    command = f"{sys.executable} -m stages.walkdiff"
    subprocess.run(["make", "-s", "-C", ROOT, "-o", ".venv/.installed", "git-diff-setup",
                    f"REPO={repo}", f"WALKDIFF={command}"], env=env, check=True,
                   capture_output=True)
    attributes = (repo / ".gitattributes").read_text()
    assert "*.cell diff=walkthrough\n" in attributes and "*.display diff=walkthrough\n" in attributes
    assert git("config", "diff.walkthrough.command") == f"{command} --git-external\n"
    assert git("config", "diff.walkthrough.textconv") == f"{command} --textconv\n"
    dxf = pairs["poly"][0][:-len(".poly")] + ".dxf"
    for folder in ("one", "two"):          # the same .poly built in two folders
        os.mkdir(tmp_path / folder)
        shutil.copy(dxf, tmp_path / folder / "threeroom.dxf")
        _run(dxf2poly, tmp_path / folder / "threeroom.dxf", "-o", tmp_path / folder / "m.poly")
    changed = {"model.cell": pairs["cell"], "model.1.patch": pairs["1.patch"],
               "model.display": pairs["display"],
               "m.poly": (tmp_path / "one" / "m.poly", tmp_path / "two" / "m.poly")}
    for path, (a, _) in changed.items():
        shutil.copy(a, repo / path)
    shutil.copy(pairs["poly"][0], repo / "gone.poly")
    git("add", ".")
    git("commit", "-q", "-m", "conservative, seed 1, full colours")
    for path, (_, b) in changed.items():
        shutil.copy(b, repo / path)
    os.remove(repo / "gone.poly")
    shutil.copy(pairs["sc"][0], repo / "new.sc")
    git("add", "-A")

    out = git("diff", "--cached")
    # git's own header lines, then the findings in place of the hunks
    plain = git("diff", "--cached", "--no-ext-diff")
    def headers(text):
        head = ("index ", "new file mode ", "deleted file mode ")
        return {b.split("\n", 1)[0]: [x for x in b.splitlines() if x.startswith(head)]
                for b in text.split("diff --git ")[1:]}

    ours, theirs = headers(out), headers(plain)
    # equal --textconv texts: git's own diff leaves the .poly built elsewhere out
    blobs = [git("rev-parse", "--short=7", rev).strip() for rev in ("HEAD:m.poly", ":m.poly")]
    assert ours.pop("a/m.poly b/m.poly") == [f"index {blobs[0]}..{blobs[1]} 100644"]
    assert ours == theirs and len(ours) == 5
    for path, (a, b) in changed.items():
        assert f"diff --git a/{path} b/{path}\n" in out
        assert _findings(a, b, path) in out, path
    # the PVS and the speedup of the cells, the share of patches that moved
    pvs = sections(capsys, *pairs["cell"])
    assert f"gained 0, lost {pvs['PVS']['data']['lost']} in " in out
    assert "speedup\n  avg " in out
    light = sections(capsys, *pairs["1.patch"])["radiosity"]["data"]["circuits"]
    for name, c in light.items():
        share = f"{100 * c['moved'] / c['compared']:.3g}%"
        assert f"  {name}: {c['moved']} of {c['compared']} patches ({share}) moved by more " \
               "than 1%" in out
    assert "encoding\n  full -> compact\n" in out and "Binary files" not in out
    assert "walkthrough.poly: a/m.poly -> b/m.poly: equal within the tolerances\n" in out
    assert "deleted file mode 100644\n" in out
    assert "walkthrough.poly: a/gone.poly: deleted\n  by dxf2poly " in out
    assert "\n  polygons: 35\n" in out
    assert "new file mode 100644\n" in out and "walkthrough.sc: b/new.sc: added\n" in out
    # the tools that use textconv alone still diff the --textconv texts
    assert "-method: conservative\n+method: sampling" in plain
    assert "-encoding: full\n+encoding: compact" in plain

    git("commit", "-q", "-m", "sampled, seed 2, compact colours")
    git("mv", "model.cell", "renamed.cell")
    os.chmod(repo / "model.display", 0o755)
    moved = git("diff", "HEAD", "-M")
    assert "diff --git a/model.cell b/renamed.cell\nsimilarity index 100%\n" \
           "rename from model.cell\nrename to renamed.cell\n" in moved
    assert "diff --git a/model.display b/model.display\nold mode 100644\nnew mode 100755\n" \
        in moved and "different" not in moved
    # git log -p and git show: the textconv texts, the findings with --ext-diff
    for log in (("log", "-p", "-1"), ("show",)):
        textconv = git(*log)
        assert "+method: sampling" in textconv and "PVS\n" not in textconv
        ext = git(*log, "--ext-diff", "--", "model.cell", "new.sc")
        assert _findings(*pairs["cell"], "model.cell") in ext
        assert "walkthrough.sc: b/new.sc: added\n" in ext


def _external(capsys, *argv):
    """(status, stdout, stderr) of walkdiff as git's external diff driver."""
    return walk(capsys, "--git-external", *argv)


def test_git_external_added_deleted_and_equal(pairs, capsys):
    cell = pairs["cell"][0]
    status, out, err = _external(capsys, "m.cell", "/dev/null", ".", ".", cell, "0" * 40,
                                 "100644")
    blob = subprocess.run(["git", "hash-object", cell], capture_output=True, text=True,
                          check=True).stdout.strip() if shutil.which("git") else None
    assert (status, err) == (0, "")
    lines = out.splitlines()
    assert lines[:3] == ["diff --git a/m.cell b/m.cell", "new file mode 100644",
                         "index 0000000.." + (blob[:7] if blob else lines[2][-7:])]
    assert lines[3] == "walkthrough.cell: b/m.cell: added"
    assert "  cells: 3" in lines
    status, out, _ = _external(capsys, "m.cell", cell, "ab" * 20, "100644", "/dev/null",
                               ".", ".")
    assert status == 0 and out.splitlines()[1:4] == [
        "deleted file mode 100644", "index abababa..0000000", "walkthrough.cell: a/m.cell: deleted"]
    status, out, _ = _external(capsys, "m.cell", cell, "ab" * 20, "100644", cell, "cd" * 20,
                               "100755")
    assert status == 0 and out == "diff --git a/m.cell b/m.cell\nold mode 100644\nnew mode 100755\n"


def test_git_external_changed_with_options_and_odd_paths(pairs, capsys):
    a, b = pairs["1.patch"]
    status, out, _ = _external(capsys, "-h.1.patch", a, "1" * 40, "100644", b, "2" * 40,
                               "100644")
    assert status == 0        # different, yet 0: git goes on to the next path
    assert out.startswith("diff --git a/-h.1.patch b/-h.1.patch\nindex 1111111..2222222 "
                          "100644\nwalkthrough.patch level 1: a/-h.1.patch -> b/-h.1.patch: "
                          "different: provenance, header, radiosity\n")
    # options before --git-external: a tolerance above every change
    status, loose, _ = walk(capsys, "--tolerance", "10", "--git-external", "m.1.patch", a,
                            "1" * 40, "100644", b, "2" * 40, "100644")
    assert status == 0 and "different: provenance, header\n" in loose
    assert "\nradiosity\n" in out and "\nradiosity\n" not in loose


def test_git_external_refused_pairs_and_bad_calls(pairs, tmp_path, capsys):
    # another format under the same path: one line, then the textconv texts diffed
    status, out, err = _external(capsys, "m.cell", pairs["poly"][0], "1" * 40, "100644",
                                 pairs["cell"][0], "2" * 40, "100644")
    assert (status, err) == (0, "")
    lines = out.splitlines()
    assert lines[2].startswith("walkdiff: not compared: a/m.cell is walkthrough.poly, "
                               "b/m.cell is walkthrough.cell")
    assert lines[3:5] == ["--- a/m.cell", "+++ b/m.cell"]
    assert "-format: walkthrough.poly 1.0" in lines and "+format: walkthrough.cell 1.0" in lines
    # a file that is not of the chain
    junk = tmp_path / "junk.cell"
    junk.write_text("not a model\n")
    status, out, _ = _external(capsys, "m.cell", junk, "1" * 40, "100644", pairs["cell"][0],
                               "2" * 40, "100644")
    assert status == 0 and "walkdiff: not compared: a/m.cell:1: not a walkthrough file" in out
    assert "-not a model" in out
    status, out, _ = _external(capsys, "m.cell", "/dev/null", ".", ".", junk, "2" * 40, "100644")
    assert status == 0 and "b/m.cell: added; walkdiff does not read it:" in out
    # an unmerged path comes alone; another count is a usage error
    assert _external(capsys, "m.cell") == (0, "* Unmerged path m.cell\n", "")
    status, out, err = _external(capsys, "m.cell", "x", "y")
    assert (status, out) == (2, "") and err.count("\n") == 1 and "7 or 9" in err
    assert walk(capsys, "--stat", "--git-external", "m.cell")[0] == 2
