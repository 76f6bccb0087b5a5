"""
NAME
    walkdiff - say what changed between two files of the walkthrough chain

SYNOPSIS
    walkdiff [--json | --stat] [--tolerance R] [--distance D] A B
    walkdiff --textconv FILE
    walkdiff [--tolerance R] ... --git-external PATH OLD-FILE OLD-HEX OLD-MODE
             NEW-FILE NEW-HEX NEW-MODE [NEW-PATH HEADER]

DESCRIPTION
    walkdiff reads two files of one format (.poly .sc .circuit .template
    .partition .cell .1.patch .0.patch .display .path .scmap .lum; each is
    checked by its format's reader, as walkinfo does) and prints what
    changed from A to B in the terms of that format, where a line diff of
    JSON Lines shows only which lines changed.

    Provenance comes first: the programs only one file's chain ran, and for
    each program both ran, its version, its arguments and the inputs whose
    digest changed. Inputs are named by file name (an argument naming an
    input too), so the same chain built in another folder compares equal.
    Then the other header fields that differ (a cell file's method, a patch
    file's solver), then per format:
      .poly       polygons added and removed by id; moved (the largest
                  displacement and where), reshaped, re-surfaced, flipped;
                  by geometry (surface and vertex loop, whatever the id):
                  the shapes only in A or only in B and their area; count
                  and area per surface
      .sc         surfaces added, removed, and each attribute that changed
      .circuit    circuits by name; their level, label and emitters (by
                  fixture and type): added, removed, lumens, colour,
                  distribution
      .template   viewpoints, level presets, groups and extras by name
      .partition  cells kept, split or merged (matched by box); splitting
                  planes only one tree has; depth; polygons per cell
      .cell       cells kept, split or merged (matched by box, not id);
                  portals; PVS gains and losses per cell (each cell of B
                  against the cells of A it lies in) and in total; the
                  speedup (total polygons over PVS polygons), avg and min
      .1.patch, .0.patch
                  per circuit (by name), the share of patches whose
                  radiosity changed by more than --tolerance, the largest
                  relative change and where (polygon, patch, side), the
                  area-weighted mean exitance and the residual before and
                  after; polygons diced otherwise are counted, not compared
      .display    encoding, nodes per refinement level, circuits, presets
                  and viewpoints; per-cell display lists and the speedup;
                  the colour error per circuit (vertex by vertex where the
                  vertices are the same, else per coarse polygon)
      .path       duration and frames; keys moved or retimed; stops, level
                  changes and refinement rules added or removed
      .scmap, .lum
                  rules by place (first match wins), types and circuits by
                  name
    Light (radiosity, vertex colours) counts as changed where |B - A| is
    more than --tolerance of the larger of the two, measured against at
    least --floor of the circuit's peak. Geometry counts as moved beyond
    --distance. Everything else (attributes, ids, PVS membership) is
    compared exactly. The text lists at most --top entities per finding.

    With --json the same findings are one JSON document (per section: its
    title, whether it changed, its lines and its figures), for scripts and
    CI; with --stat one line. Nothing is printed for the sections that
    found no difference; equal files print one line that says so.

    With --textconv, walkdiff prints one FILE as stable text for git to diff
    (see Reviewing changes below): the header with one line per program run,
    the walkinfo summary, then one line per polygon, surface, circuit and
    emitter, node, cell (its portals and PVS ids as runs), patch polygon
    (mean exitance per side and circuit), display cell and coarse polygon,
    event, rule, numbers to --digits significant digits. A file that its
    reader rejects is printed as its reader's message and its text, so that
    git keeps working; the status is then 0.

    With --git-external, walkdiff is git's external diff driver
    (diff.walkthrough.command; see GIT_EXTERNAL_DIFF in git(1)): everything
    after --git-external is git's arguments, taken as they are: 7 (PATH
    OLD-FILE OLD-HEX OLD-MODE NEW-FILE NEW-HEX NEW-MODE), 9 for a path git
    paired with another (a rename, a copy, git diff --no-index; NEW-PATH and
    git's header lines follow) or 1 (an unmerged path). It prints git's
    `diff --git a/PATH b/PATH` header (new or deleted file mode, mode change,
    index line, or git's own rename lines), then in place of the hunks the
    findings: the text above for a changed file (A and B named a/PATH and
    b/PATH; a binary display file as well); for a file added or deleted
    (OLD-FILE or NEW-FILE /dev/null) its format, the program runs that made
    it and its walkinfo summary; nothing more for a rename or mode change of
    the same bytes. Two versions walkdiff refuses to compare (two formats or
    models, a file it does not read) get that one line, then a unified diff
    of their --textconv texts. The status is 0 whatever the findings, so that
    git goes on to the next path (git stops at a driver that exits other
    than 0); only a bad call (git's arguments of another count; A, --json,
    --stat or --textconv with it) is a usage error, 2.

    Reviewing changes in git. `make git-diff-setup REPO=path` applies:
        .gitattributes:  *.poly *.sc *.circuit *.template *.partition *.cell
                         *.0.patch *.1.patch *.display *.path *.scmap *.lum
                         each followed by  diff=walkthrough
        git config diff.walkthrough.command 'walkdiff --git-external'
        git config diff.walkthrough.textconv 'walkdiff --textconv'
        git config diff.walkthrough.cachetextconv true
    (walkdiff by its absolute path). git diff (the working tree, --cached,
    two commits) runs the command and prints walkdiff's findings per file by
    default. git log -p, git show, git whatchanged and git stash show -p,
    and the plumbing diff-tree -p, diff-index -p and diff-files -p, run it
    only with --ext-diff (e.g. git log -p --ext-diff -- model.cell); without
    it, git log -p, git show and git whatchanged diff the two --textconv
    texts, one line per entity, as do git diff --no-ext-diff, git blame,
    git grep --textconv and git cat-file --textconv: the tools that use
    textconv alone. git format-patch and git stash show -p use neither
    (patches are to apply), nor does the plumbing without --ext-diff or
    --textconv. Options before --git-external set the tolerances, e.g.
    'walkdiff --tolerance 0.05 --git-external'. For one comparison by hand:
        walkdiff <(git show HEAD~1:model.cell) model.cell

    Files of two formats (a .1.patch and a .0.patch count as two), or of two
    models (the root input of their provenance, e.g. office.dxf and
    threeroom.dxf), are refused in one line, status 2; --any-model compares
    files of two models anyway.

OPTIONS

FILES
    Any file of schemas/README.md. `-` reads stdin (for one of A and B).

EXAMPLES
    walkdiff office.cell office.s.cell
    walkdiff --stat a/model.1.patch b/model.1.patch
    walkdiff --json --tolerance 0.05 old.display new.display | jq .equal
    walkdiff threeroom.poly threeroom.repaired.poly
    walkdiff --textconv model.display | less
    git log -p --ext-diff -- model.cell

EXIT STATUS
    0   A and B are equal within the tolerances (with --textconv: the text
        was printed; with --git-external: always, whatever was found)
    1   A and B differ
    2   trouble, as for diff(1): a bad command line; A and B cannot be
        compared (two formats, two patch levels, two models, a file that is
        not of the chain); or a file breaks its format (the line names the
        file, the line and the field)
    4   a file could not be read, or the output not written
    70  internal error (a bug) or out of memory; the line says how to
        report it
    130 interrupted (Ctrl-C)
    On a status above 1 nothing is written to stdout.

SEE ALSO
    walkinfo(1), diff(1), git(1) (GIT_EXTERNAL_DIFF), gitattributes(5)
    (diff.*.command, textconv), schemas/README.md
"""
from __future__ import annotations

import functools
import sys

from formats.jsonl import FormatError
from walklib import cli, diff
from walklib.diff import gitdiff

PROG = "walkdiff"
EXIT_DIFFERENT = 1
EXIT_TROUBLE = 2
GIT_EXTERNAL = "--git-external"

OPTIONS = [
    cli.Opt("a", metavar="A", nargs="?",
            help="The file before (with --textconv: the file to print)."),
    cli.Opt("b", metavar="B", nargs="?", help="The file after, of A's format and model."),
    cli.Opt("-o", "--output", default="-", metavar="FILE", help="Write the findings to FILE."),
    cli.Opt("--json", action="store_true", help="Print the findings as one JSON document."),
    cli.Opt("--stat", action="store_true", help="Print one line: each changed section in a "
            "few words."),
    cli.Opt("--textconv", action="store_true",
            help="Print the one file A as stable text for git's diff (diff.*.textconv)."),
    cli.Opt("--git-external", action="store_true",
            help="Be git's external diff driver (diff.*.command): the arguments after it "
            "are git's 7 (PATH OLD-FILE OLD-HEX OLD-MODE NEW-FILE NEW-HEX NEW-MODE), 9 or 1; "
            "print a `diff --git` header and the findings; status 0."),
    cli.Opt("--tolerance", default=0.01, type=float, metavar="R",
            help="Relative change of light (radiosity, vertex colours) that counts."),
    cli.Opt("--floor", default=1e-3, type=float, metavar="F",
            help="Light is measured against at least this fraction of its circuit's peak."),
    cli.Opt("--distance", default=0.0, type=float, metavar="D",
            help="Movement of geometry that counts, in model units (0: any)."),
    cli.Opt("--top", default=10, type=int, metavar="N",
            help="Entities listed per finding."),
    cli.Opt("--digits", default=4, type=int, metavar="N",
            help="Significant digits of --textconv's numbers."),
    cli.Opt("--any-model", action="store_true",
            help="Compare files of two models (their provenance's root inputs differ)."),
]


def _tolerances(args) -> diff.Tolerances:
    if args.tolerance < 0 or args.floor < 0 or args.distance < 0:
        raise cli.StageError("--tolerance, --floor and --distance must be 0 or more",
                             cli.EXIT_USAGE)
    if args.top < 1 or args.digits < 1:
        raise cli.StageError("--top and --digits must be 1 or more", cli.EXIT_USAGE)
    return diff.Tolerances(args.tolerance, args.floor, args.distance, args.top, args.digits)


def _textconv(inp: cli.Input, tol: diff.Tolerances) -> str:
    """--textconv's text; a file its reader rejects is shown as the message and its text."""
    return gitdiff.shown(inp.data, inp.name, tol)


def _git_external(git_args: list[str], tol: diff.Tolerances, any_model: bool) -> bytes:
    """One call of git's external diff; a file that cannot be read is said in the text."""
    def read(path: str) -> bytes | None:
        try:
            return cli.read_input(path).data
        except cli.StageError as exc:
            unread.append(str(exc))
            return b""

    unread: list[str] = []
    try:
        text = gitdiff.external(git_args, read, tol, any_model)
    except ValueError as exc:
        raise cli.StageError(f"--git-external: {exc} (see walkdiff --help)",
                             cli.EXIT_USAGE) from None
    return ("".join(f"walkdiff: {u}\n" for u in unread) + text).encode("utf-8")


def _work(args, msgs: cli.Messages, git_args: list[str] | None = None) -> int:
    tol = _tolerances(args)
    if args.git_external:
        if args.a is not None or args.json or args.stat or args.textconv:
            raise cli.StageError("--git-external comes last, followed by git's arguments "
                                 "alone (see walkdiff --help)", cli.EXIT_USAGE)
        cli.write_output(args.output, _git_external(git_args or [], tol, args.any_model))
        return cli.EXIT_OK
    if args.textconv:
        if args.a is None or args.b is not None or args.json or args.stat:
            raise cli.StageError("--textconv prints one file, alone (see walkdiff --help)",
                                 cli.EXIT_USAGE)
        cli.write_output(args.output, _textconv(cli.read_input(args.a), tol).encode("utf-8"))
        return cli.EXIT_OK
    if args.a is None or args.b is None:
        if args.a is not None:
            cli.read_input(args.a)          # an unreadable A says so first, status 4
        raise cli.StageError("two files to compare, A and B (see walkdiff --help)",
                             cli.EXIT_USAGE)
    if args.json and args.stat:
        raise cli.StageError("--json and --stat are two forms of the output: choose one",
                             cli.EXIT_USAGE)
    if args.a == args.b == "-":
        raise cli.StageError("stdin holds one file: `-` stands for one of A and B",
                             cli.EXIT_USAGE)
    a = cli.read_input(args.a)
    b = cli.read_input(args.b)
    try:
        report = diff.compare(a.data, a.name, b.data, b.name, tol, args.any_model)
    except (diff.Refused, FormatError) as exc:
        raise cli.StageError(str(exc), EXIT_TROUBLE) from None
    out = report.json() if args.json else (report.stat_line() if args.stat
                                           else report.text()).encode("utf-8")
    cli.write_output(args.output, out)
    return cli.EXIT_OK if report.equal else EXIT_DIFFERENT


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    git_args = None
    if GIT_EXTERNAL in argv:        # git's arguments are taken as they are, never as options
        cut = argv.index(GIT_EXTERNAL) + 1
        argv, git_args = argv[:cut], argv[cut:]
    return cli.run_stage(PROG, __doc__, OPTIONS, functools.partial(_work, git_args=git_args),
                         argv)


if __name__ == "__main__":
    raise SystemExit(main())
