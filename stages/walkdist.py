"""NAME
    walkdist - run a heavy stage's shards on a Dask cluster and merge them

SYNOPSIS
    walkdist [--jobs N | --scheduler ADDRESS] [--shard-size N] [--timeout S]
             [--retries N] STAGE ARG...

DESCRIPTION
    walkdist runs one stage of the chain, cut into shards, on Dask
    distributed, and writes what the stage would have written: STAGE ARG...
    is the stage's own command line (cells, radiosity or render), with its
    -o. The shards are the stage's own: cells by cell ranges (--cells),
    radiosity by circuit ranges (--circuit-range), render by frame ranges
    (--frames). Each shard is the stage program run as a subprocess on a
    worker into a scratch folder of the worker's machine; the task sends
    the files back as bytes, and walkdist joins them with the stage's own
    --merge (cells, radiosity) or puts the frames, the map view and the
    frame log where one render run puts them. The output is written whole
    or not at all.

    Where the shards run. By default on a Dask LocalCluster of --jobs
    worker processes, one thread each, listening on 127.0.0.1 only. With
    --scheduler ADDRESS (tcp://host:8786) on a cluster the user started:
    `dask scheduler` and `dask worker ADDRESS` by hand, dask-jobqueue on
    Slurm or PBS, dask-kubernetes (the README says how). The workers read
    the inputs from the paths given, in the folder walkdist runs in, so
    that folder must be the same path on every worker (a shared file
    system); they need the project installed in their environment.
    --scheduler inline runs the shards one after another here, without
    Dask.

    The same bytes. cells shards merged are the same bytes as one cells
    run, whatever --shard-size or where they ran; so are render's frames.
    radiosity's circuits are solved apart in each shard, so its merged
    file is the same bytes for a given --shard-size (one circuit a shard
    by default) wherever and in whatever order the shards ran, and
    differs from one run of every circuit within the solution's noise.
    The merge reads the shards as shard-0000.EXT, shard-0001.EXT, ...,
    the names its provenance records.

    Failures. A scheduler that does not answer within --timeout seconds
    stops walkdist with one line and status 4. A worker that dies while a
    shard runs (killed, out of memory, its machine gone) loses that shard
    only: the scheduler runs it again on another worker, up to --retries
    times (Dask's allowed failures; on a cluster of the user's own, the
    scheduler's distributed.scheduler.allowed-failures setting counts),
    and a shard's files are sent only after the stage has exited 0, so
    nothing half-written is merged. A shard that fails stops the run with
    one line naming the shard and the stage's own message, and the
    stage's exit status. Warnings of the shards are printed once each.

OPTIONS

FILES
    Whatever STAGE writes: MODEL.cell (schemas/cell.md), MODEL.1.patch
    (schemas/patch.md), render's frames, map view and --log.

EXAMPLES
    walkdist --jobs 2 cells --sc office.sc office.partition office.poly -o office.cell
    walkdist --jobs 4 radiosity office.poly office.sc office.circuit -o office.1.patch
    walkdist --scheduler tcp://head:8786 render office.display office.path -o frames/
    walkdist --scheduler inline --shard-size 100 cells office.partition office.poly -o office.cell

SEE ALSO
    cells(1), radiosity(1), render(1), https://distributed.dask.org
"""
from __future__ import annotations

import argparse
import os

from walklib import cli
from walklib.dist import runner

PROG = "walkdist"

OPTIONS = [
    cli.Opt("command", nargs=argparse.REMAINDER, metavar="COMMAND",
            help="STAGE ARG...: the stage to run (cells, radiosity or render, or its "
                 "program's path) and its arguments, its -o included, as for one run."),
    cli.Opt("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
            help="Worker processes of the local cluster (no --scheduler): the number of "
                 "processors unless told."),
    cli.Opt("--scheduler", metavar="ADDRESS",
            help="The Dask scheduler of a running cluster (tcp://host:8786), or 'inline': "
                 "the shards one after another in this process's children."),
    cli.Opt("--shard-size", type=int, default=0, metavar="N",
            help="Cells, circuits or frames a shard (0: four shards a worker for cells and "
                 "render, one circuit a shard for radiosity)."),
    cli.Opt("--timeout", type=float, default=30.0, metavar="S",
            help="Seconds to wait for the scheduler to answer."),
    cli.Opt("--retries", type=int, default=3, metavar="N",
            help="Times a shard runs again when its worker dies."),
]


def _work(args, msgs: cli.Messages) -> None:
    if not args.command:
        raise cli.StageError("name the stage to run: cells, radiosity or render", cli.EXIT_USAGE)
    if args.jobs < 1 or args.retries < 0 or not args.timeout > 0:
        raise cli.StageError("--jobs must be at least 1, --retries at least 0 and --timeout "
                             "more than 0", cli.EXIT_USAGE)
    prog, argv = args.command[0], list(args.command[1:])
    if os.sep in prog:      # the program by its path (.venv/bin/cells): its name picks the stage
        if not os.path.exists(prog):
            raise cli.StageError(f"{prog}: cannot run: no such file", cli.EXIT_IO)
        prog = os.path.basename(prog)
    workers = 1 if args.scheduler == "inline" else args.jobs
    plan = runner.plan(prog, argv, args.shard_size, workers)
    where = (f"a local cluster of {args.jobs} workers" if not args.scheduler else
             "this process" if args.scheduler == "inline" else args.scheduler)
    msgs.info(f"{prog}: {len(plan.shards)} shards on {where}")
    results = runner.run(plan, args.jobs, args.scheduler, args.timeout, args.retries, msgs)
    runner.merge(plan, results)


def main(argv=None):
    return cli.run_stage(PROG, __doc__, OPTIONS, _work, argv)


if __name__ == "__main__":
    raise SystemExit(main())
