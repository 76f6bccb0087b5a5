"""walkdist: a stage's shards on a Dask LocalCluster of two workers on
localhost, merged to the same bytes as one process; a scheduler that does
not answer, a worker that dies mid-shard, a shard that fails."""
from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

from formats import patch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def walkdist(*argv, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "stages.walkdist", "-q", *argv],
                          cwd=cwd or ROOT, capture_output=True, env={**os.environ, **(env or {})})


def cells_args(s):
    # as the sample chain ran it (--jobs is not in provenance), so the bytes can be compared
    return ["cells", "--sc", s + ".sc", s + ".partition", s + ".poly"]


def test_cells_shards_on_two_workers_are_one_runs_bytes(sample_chain, tmp_path):
    s = sample_chain("threeroom", "cell")
    out = tmp_path / "dist.cell"
    done = walkdist("--jobs", "2", "--shard-size", "1", *cells_args(s), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == open(s + ".cell", "rb").read()   # cmp: one cells run


@pytest.mark.slow
def test_radiosity_shards_merge_as_one_process_merges_them(sample_chain, tmp_path, monkeypatch):
    """Three circuit shards on two workers, merged: the same bytes as the
    same shards solved one after another in this process and merged by
    radiosity --merge, and every circuit in it once."""
    from stages import radiosity
    s = sample_chain("threeroom", "circuit")
    solve = ["--accuracy", "draft", "--estimate", "off", s + ".poly", s + ".sc", s + ".circuit"]
    out = tmp_path / "dist.1.patch"
    done = walkdist("--jobs", "2", "radiosity", *solve, "-o", str(out))
    assert done.returncode == 0, done.stderr

    ref = tmp_path / "ref"
    ref.mkdir()
    for i in range(3):
        assert radiosity.main(["-q", *solve, "--circuit-range", f"{i}:{i + 1}",
                               "-o", str(ref / f"shard-{i:04d}.1.patch")]) == 0
    monkeypatch.chdir(ref)
    assert radiosity.main(["-q", "--merge", *(f"shard-{i:04d}.1.patch" for i in range(3)),
                           "-o", "merged.1.patch"]) == 0
    assert out.read_bytes() == (ref / "merged.1.patch").read_bytes()
    merged = patch.read(out.read_bytes())
    assert [c["name"] for c in merged.circuits] == ["C01", "C02", "C03"]
    # each circuit lit its own room: its light is nonzero somewhere
    for k in range(3):
        assert max(p.radiosity["front"][:, k].max() for p in merged.polygons) > 0
    # the merged header says what one run's says: rounds summed, the settings kept
    shards = [patch.read(str(ref / f"shard-{i:04d}.1.patch")) for i in range(3)]
    assert set(merged.solver) == set(shards[0].solver)
    assert merged.solver["rounds"] == sum(f.solver["rounds"] for f in shards)
    assert merged.solver["refine"] == shards[0].solver["refine"]


def test_a_worker_killed_mid_shard_is_retried_and_nothing_half_written_merged(sample_chain,
                                                                              tmp_path):
    """The first try of shard 0 kills its own worker process after its stage
    wrote its file; the scheduler runs the shard again elsewhere and the
    merged file is still one run's bytes."""
    s = sample_chain("threeroom", "cell")
    kill = tmp_path / "kill"
    kill.mkdir()
    for i in (1, 2):   # only shard 0's worker dies
        (kill / f"cells-{i}").touch()
    out = tmp_path / "k.cell"
    done = walkdist("--jobs", "2", "--shard-size", "1", *cells_args(s), "-o", str(out),
                    env={"WALKDIST_KILL_ONCE": str(kill)})
    assert done.returncode == 0, done.stderr
    assert (kill / "cells-0").exists()          # the kill happened
    assert out.read_bytes() == open(s + ".cell", "rb").read()


def test_a_scheduler_that_does_not_answer_is_one_line(sample_chain, tmp_path):
    s = sample_chain("threeroom", "partition")
    with socket.socket() as sock:       # a port nothing listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    out = tmp_path / "x.cell"
    done = walkdist("--scheduler", f"tcp://127.0.0.1:{port}", "--timeout", "1",
                    "cells", s + ".partition", s + ".poly", "-o", str(out))
    lines = done.stderr.decode().splitlines()
    assert done.returncode == 4 and len(lines) == 1, lines
    assert lines[0].startswith(f"walkdist: --scheduler tcp://127.0.0.1:{port}: no answer")
    assert not out.exists()


def test_a_failing_shard_is_named_with_the_stages_own_message(sample_chain, tmp_path):
    s = sample_chain("threeroom", "partition")
    out = tmp_path / "x.cell"
    done = walkdist("--scheduler", "inline", "--shard-size", "2", "cells", "--samples", "-1",
                    s + ".partition", s + ".poly", "-o", str(out))
    lines = done.stderr.decode().splitlines()
    assert done.returncode == 2 and len(lines) == 1, lines
    assert lines[0] == ("walkdist: cells shard 1 of 2 (--cells 0:1) failed: cells: "
                        "--samples -1: must be at least 0")
    assert not out.exists()


@pytest.mark.parametrize("argv, says", [
    (["partition", "x.poly"], "'partition' does not shard"),
    (["cells", "--cells", "0:1", "a.partition", "a.poly"], "cells --cells: the runner chooses"),
    (["radiosity", "--merge", "a.1.patch"], "radiosity --merge: the runner merges"),
])
def test_what_the_runner_refuses(argv, says):
    done = walkdist("--scheduler", "inline", *argv)
    assert done.returncode == 2 and says in done.stderr.decode(), done.stderr
