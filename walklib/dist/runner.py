"""A heavy stage's shards as tasks of a Dask cluster, merged as one run.

The stages that shard (cells by cell ranges, radiosity by circuit ranges,
render by frame ranges) are run as programs: each shard is the stage's own
command line plus its shard option, run as a subprocess on a Dask worker
into a scratch folder of that worker, and the task returns the files it
wrote as bytes (nothing is written to a shared folder; only the inputs are
read from the paths given, so the workers must see them at the same paths
from the same working folder). The runner then joins the shards with the
stage's own --merge (cells, radiosity) or puts render's frames where one
run would have written them, and writes the result whole or not at all.

A task returns only after its stage has exited 0 and its output has been
read back, so a worker that dies mid-shard returns nothing: the scheduler
runs the shard again on another worker (Dask's allowed failures), and no
part of a shard is ever merged.
"""
from __future__ import annotations

import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import uuid
from dataclasses import dataclass, field

from formats import circuit, partition, path as path_format
from walklib import cli

STAGES = ("cells", "radiosity", "render")

# A folder: the first try of each shard writes a marker there and kills its
# own worker process (the tests' worker that dies mid-shard)
KILL_ONCE = "WALKDIST_KILL_ONCE"

# The stage run as a program by the worker's own interpreter
_LAUNCH = ("import importlib, sys; prog = sys.argv[1]; sys.argv[0] = prog; "
           "sys.exit(importlib.import_module('stages.' + prog).main(sys.argv[2:]))")

SCRATCH = "{scratch}"   # in a shard's arguments: the worker's scratch folder


@dataclass
class Shard:
    index: int
    label: str                 # what it covers: "--cells 0:4"
    argv: list[str]            # the stage's arguments, SCRATCH where it writes


@dataclass
class Plan:
    prog: str
    shards: list[Shard]
    output: str                          # the merged file ('-': stdout), or render's pattern
    extension: str = ""                  # of the shard files to merge (".cell", ".1.patch")
    render: dict = field(default_factory=dict)   # render: log, map, pattern


# ---------------------------------------------------------------- the stage's arguments

def take(argv: list[str], flags: tuple[str, ...], default=None) -> tuple[str | None, list[str]]:
    """The value of an option given as `FLAG VALUE` or `FLAG=VALUE` (the last
    one wins), and the arguments without it."""
    value, rest, i = default, [], 0
    while i < len(argv):
        a = argv[i]
        if a in flags:
            if i + 1 >= len(argv):
                raise cli.StageError(f"{a} needs a value", cli.EXIT_USAGE)
            value, i = argv[i + 1], i + 2
            continue
        if "=" in a and a.split("=", 1)[0] in flags:
            value = a.split("=", 1)[1]
        else:
            rest.append(a)
        i += 1
    return value, rest


def refuse(prog: str, argv: list[str], flags: tuple[str, ...], why: str) -> None:
    for a in argv:
        if a.split("=", 1)[0] in flags:
            raise cli.StageError(f"{prog} {a.split('=', 1)[0]}: {why}", cli.EXIT_USAGE)


def the_file(prog: str, argv: list[str], ending: str) -> str:
    """The one argument that names a file ending in ENDING (the file the plan reads)."""
    found = [a for a in argv if a.endswith(ending) and not a.startswith("-")]
    if len(found) != 1:
        raise cli.StageError(f"{prog}: give exactly one MODEL{ending} among its arguments "
                             f"(found {len(found)})", cli.EXIT_USAGE)
    return found[0]


def ranges(n: int, size: int) -> list[tuple[int, int]]:
    """[first, end) ranges of SIZE items covering 0..n-1."""
    return [(a, min(a + size, n)) for a in range(0, n, size)]


def auto_size(n: int, workers: int) -> int:
    """Four shards a worker, so that a slow shard does not hold up the rest."""
    return max(1, math.ceil(n / (4 * max(workers, 1))))


# ---------------------------------------------------------------- the shard plans

def plan(prog: str, argv: list[str], shard_size: int, workers: int) -> Plan:
    """How a stage's run is cut into shards (SHARD_SIZE 0: the stage's default)."""
    if prog not in STAGES:
        raise cli.StageError(f"{prog!r} does not shard: give one of {', '.join(STAGES)}",
                             cli.EXIT_USAGE)
    if shard_size < 0:
        raise cli.StageError(f"--shard-size {shard_size}: must be at least 0", cli.EXIT_USAGE)
    refuse(prog, argv, ("--merge",), "the runner merges the shards itself")
    return {"cells": _plan_cells, "radiosity": _plan_radiosity,
            "render": _plan_render}[prog](argv, shard_size, workers)


def _read(module, name: str):
    return cli.read_format(module, cli.read_input(name))


def _plan_cells(argv, shard_size, workers) -> Plan:
    refuse("cells", argv, ("--cells",), "the runner chooses the cell ranges (--shard-size)")
    refuse("cells", argv, ("--leaks",), "the leak file is written by a run of every cell "
           "in one process")
    output, argv = take(argv, ("-o", "--output"), "-")
    n = len(_read(partition, the_file("cells", argv, ".partition")).leaves())
    size = shard_size or auto_size(n, workers)
    cuts = ranges(n, size)
    if len(cuts) <= 1:
        return Plan("cells", [Shard(0, "every cell", argv + ["-o", SCRATCH + "/out.cell"])],
                    output, ".cell")
    return Plan("cells", [Shard(i, f"--cells {a}:{b - 1}",
                                argv + ["--cells", f"{a}:{b - 1}", "-o", SCRATCH + "/out.cell"])
                          for i, (a, b) in enumerate(cuts)], output, ".cell")


def _plan_radiosity(argv, shard_size, workers) -> Plan:
    refuse("radiosity", argv, ("--circuits", "--circuit-range"),
           "the runner chooses the circuit ranges (--shard-size)")
    output, argv = take(argv, ("-o", "--output"), "-")
    n = len(_read(circuit, the_file("radiosity", argv, ".circuit")).circuits)
    # One circuit a shard unless told: the merged file then depends on the
    # shard size only, never on the workers
    cuts = ranges(n, shard_size or 1)
    if len(cuts) <= 1:
        return Plan("radiosity", [Shard(0, "every circuit",
                                        argv + ["-o", SCRATCH + "/out.1.patch"])],
                    output, ".1.patch")
    return Plan("radiosity", [Shard(i, f"--circuit-range {a}:{b}",
                                    argv + ["--circuit-range", f"{a}:{b}",
                                            "-o", SCRATCH + "/out.1.patch"])
                              for i, (a, b) in enumerate(cuts)], output, ".1.patch")


def _plan_render(argv, shard_size, workers) -> Plan:
    refuse("render", argv, ("--frames",), "the runner chooses the frame ranges (--shard-size)")
    output, argv = take(argv, ("-o", "--output"), "frames")
    log, argv = take(argv, ("--log",))
    map_, argv = take(argv, ("--map",))
    fmt, _ = take(argv, ("--format",), "png")
    fps, _ = take(argv, ("--fps",))
    walk = _read(path_format, the_file("render", argv, ".path"))
    try:
        n = len(walk.frames(float(fps) if fps is not None else None))
    except ValueError:
        raise cli.StageError(f"render --fps {fps!r}: not a number", cli.EXIT_USAGE) from None
    pattern = output if "%" in output else os.path.join(output, f"{walk.name}.%04d.{fmt}")
    ext = os.path.splitext(pattern)[1]
    size = shard_size or auto_size(n, workers)
    shards = []
    for i, (a, b) in enumerate(ranges(n, size) or [(0, 0)]):
        extra = ["--frames", f"{a}:{b}", "-o", f"{SCRATCH}/frame.%d{ext}",
                 *(["--log", SCRATCH + "/frames.log"] if log else [])]
        if map_ and "%" in map_:
            extra += ["--map", f"{SCRATCH}/map.%d{os.path.splitext(map_)[1]}"]
        elif map_ and i == 0:    # the single map is the first frame's, with the whole track
            extra += ["--map", f"{SCRATCH}/map{os.path.splitext(map_)[1]}"]
        shards.append(Shard(i, f"--frames {a}:{b}", argv + extra))
    return Plan("render", shards, pattern, render={"log": log, "map": map_})


# ---------------------------------------------------------------- one shard, on a worker

def run_shard(prog: str, argv: list[str], cwd: str, index: int,
              in_worker: bool = True) -> tuple[int, dict[str, bytes] | str, list[str]]:
    """Run one shard of PROG in a scratch folder of this machine.

    (0, {file name: bytes}, warnings) when the stage exits 0, else (its exit
    status, its last line on stderr, warnings). The files are read back
    whole before the task returns, so a worker that dies here returns nothing.
    """
    scratch = tempfile.mkdtemp(prefix="walkdist-")
    try:
        args = [a.replace(SCRATCH, scratch) for a in argv]
        try:
            done = subprocess.run([sys.executable, "-c", _LAUNCH, prog, *args], cwd=cwd,
                                  capture_output=True, text=True, errors="replace")
        except OSError as exc:
            return cli.EXIT_IO, (f"cannot run {prog} in {cwd} on {os.uname().nodename}: "
                                 f"{exc.strerror or exc}"), []
        lines = [line for line in done.stderr.splitlines() if line.strip()]
        warnings = [line for line in lines if line.startswith(f"{prog}: warning:")]
        if done.returncode != 0:
            if done.returncode < 0:
                return cli.EXIT_INTERNAL, (f"{prog} was killed by signal {-done.returncode} "
                                           f"on {os.uname().nodename}"), warnings
            return done.returncode, (lines[-1] if lines else
                                     f"{prog} exited {done.returncode} and said nothing"), warnings
        files = {}
        for name in sorted(os.listdir(scratch)):
            with open(os.path.join(scratch, name), "rb") as f:
                files[name] = f.read()
        hook = os.environ.get(KILL_ONCE)
        if hook and in_worker:
            marker = os.path.join(hook, f"{prog}-{index}")
            if not os.path.exists(marker):
                open(marker, "w").close()
                os.kill(os.getpid(), signal.SIGKILL)
        return 0, files, warnings
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


# ---------------------------------------------------------------- the cluster

def run(p: Plan, jobs: int, scheduler: str | None, timeout: float, retries: int,
        msgs: cli.Messages) -> list[dict[str, bytes]]:
    """Every shard's files, in shard order: on a LocalCluster of JOBS worker
    processes on 127.0.0.1, on the cluster whose scheduler is SCHEDULER, or
    one after another in this process's children (SCHEDULER 'inline')."""
    cwd = os.getcwd()
    results: list = [None] * len(p.shards)
    seen: set[str] = set()

    def take_result(shard: Shard, status: int, payload, warnings: list[str]) -> None:
        for w in warnings:
            if w not in seen:
                seen.add(w)
                print(w, file=msgs.stream)
        if status != 0:
            raise cli.StageError(f"{p.prog} shard {shard.index + 1} of {len(p.shards)} "
                                 f"({shard.label}) failed: {payload}", status)
        results[shard.index] = payload

    if scheduler == "inline":
        for shard in msgs.progress(p.shards, label="shards"):
            take_result(shard, *run_shard(p.prog, shard.argv, cwd, shard.index, False))
        return results

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    cluster = client = None
    futures: dict = {}
    with dask.config.set({"distributed.scheduler.allowed-failures": retries,
                          "distributed.comm.timeouts.connect": f"{timeout}s"}):
        try:
            if scheduler:
                try:
                    client = Client(scheduler, timeout=f"{timeout}s")
                except (OSError, TimeoutError, ValueError) as exc:
                    why = "no answer" if isinstance(exc, (OSError, TimeoutError)) else str(exc)
                    raise cli.StageError(f"--scheduler {scheduler}: {why} within {timeout:g} s "
                                         "(is a Dask scheduler listening there? --timeout "
                                         "waits longer)", cli.EXIT_IO) from None
            else:
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       silence_logs=logging.ERROR)
                client = Client(cluster, timeout=f"{timeout}s")
            token = uuid.uuid4().hex[:8]
            futures = {client.submit(run_shard, p.prog, s.argv, cwd, s.index, True,
                                     key=f"walkdist-{p.prog}-{s.index}-{token}",
                                     pure=False, retries=retries): s for s in p.shards}
            for future in msgs.progress(as_completed(list(futures)), total=len(futures),
                                        label="shards"):
                shard = futures[future]
                try:
                    status, payload, warnings = future.result()
                except KilledWorker:
                    raise cli.StageError(
                        f"{p.prog} shard {shard.index + 1} of {len(p.shards)} ({shard.label}): "
                        f"its worker died {retries + 1} times (killed, or out of memory?); "
                        "nothing was written", cli.EXIT_INTERNAL) from None
                except Exception as exc:
                    raise cli.StageError(
                        f"{p.prog} shard {shard.index + 1} of {len(p.shards)} ({shard.label}): "
                        f"{type(exc).__name__}: {exc}", cli.EXIT_INTERNAL) from None
                take_result(shard, status, payload, warnings)
        finally:
            if client is not None:
                if cluster is None:
                    # a user's cluster: drop what is still running of this run
                    client.cancel(list(futures))
                client.close()
            if cluster is not None:
                cluster.close()
    return results


# ---------------------------------------------------------------- merging

def merge(p: Plan, results: list[dict[str, bytes]]) -> None:
    """Join the shards as the stage's own --merge does, and write the result."""
    if p.prog == "render":
        _place_frames(p, results)
        return
    blobs = [next(iter(r.values())) for r in results]
    if len(blobs) == 1:
        cli.write_output(p.output, blobs[0])
        return
    # The merge reads the shards under fixed names (shard-0000.cell, ...),
    # which its provenance records, so the merged bytes do not depend on
    # where or when the shards ran
    with tempfile.TemporaryDirectory(prefix="walkdist-merge-") as folder:
        names = []
        for i, data in enumerate(blobs):
            names.append(f"shard-{i:04d}{p.extension}")
            with open(os.path.join(folder, names[-1]), "wb") as f:
                f.write(data)
        done = subprocess.run([sys.executable, "-c", _LAUNCH, p.prog, "-q", "--merge", *names],
                              cwd=folder, capture_output=True)
    if done.returncode != 0:
        lines = [x for x in done.stderr.decode("utf-8", "replace").splitlines() if x.strip()]
        raise cli.StageError(f"{p.prog} --merge failed: "
                             f"{lines[-1] if lines else 'exit ' + str(done.returncode)}",
                             done.returncode if done.returncode > 0 else cli.EXIT_INTERNAL)
    cli.write_output(p.output, done.stdout)


def _place_frames(p: Plan, results: list[dict[str, bytes]]) -> None:
    """render's frames (and map views) where one run writes them, all at
    once or none; the shards' logs joined in frame order."""
    pattern, map_, log = p.output, p.render.get("map"), p.render.get("log")
    os.makedirs(os.path.dirname(os.path.abspath(pattern)), exist_ok=True)
    logs = []
    with cli.StagedFiles(".render-") as staged:
        for files in results:
            for name, data in files.items():
                stem, ext = os.path.splitext(name)
                if name == "frames.log":
                    logs.append(data)
                    continue
                kind, _, number = stem.partition(".")
                if kind == "frame":
                    final = pattern % int(number)
                elif kind == "map" and number:
                    final = map_ % int(number)
                elif kind == "map":
                    final = map_
                else:
                    continue
                with open(staged.path(final), "wb") as f:
                    f.write(data)
        staged.commit()
    if log:
        cli.write_output(log, b"".join(logs))
