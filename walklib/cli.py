"""The stage contract, written once: options, man pages, messages, exit codes.

Every program in stages/ declares its options in one table of `Opt` rows and
its manual page in its module docstring; `main()` hands both to `run_stage`,
which builds the parser, prints `--help` as a man page (the OPTIONS section
is generated from the table, defaults included), routes messages to stderr
with the program's name, maps failures to the documented exit codes and
writes the output atomically: nothing reaches stdout or the output file
unless the whole stage succeeded.
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import resource
import shlex
import shutil
import stat
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

from formats.jsonl import FormatError

# Exit codes shared by every stage (documented in each man page).
EXIT_OK = 0
EXIT_DATA = 1       # the input was read but rejected: bad data, wrong format
EXIT_USAGE = 2      # bad command line
EXIT_NO_3D = 3      # the DXF holds no 3D geometry (for example a 2D plan)
EXIT_IO = 4         # an input could not be opened or the output not written
EXIT_INTERNAL = 70  # a bug: please report it with the input

BROKEN_PIPE = "the reading end of the pipe is closed"
EXIT_INTERRUPTED = 130  # interrupted (Ctrl-C, SIGINT): 128 + 2, as shells report it

EXIT_STATUS_TEXT = """\
EXIT STATUS
    0   success
    1   the input was rejected (not the expected format, bad values, a
        broken reference); the message names the file, line or entity
    2   bad command line
    3   the DXF holds no 3D geometry (a 2D plan); nothing is written
    4   an input could not be opened or read, or the output could not be
        written (no such file, permission, a full disk, a closed stdin or
        stdout, a broken pipe)
    70  internal error (a bug) or out of memory; the line says how to
        report it: the command and the SHA-256 of every input read
    130 interrupted (Ctrl-C)
    In every failing case nothing is written to stdout or to the output
    file, and an output file that existed before is left as it was.
"""


class StageError(Exception):
    """A failure to report in one line, with its exit status."""

    def __init__(self, message: str, status: int = EXIT_DATA):
        super().__init__(message)
        self.status = status


@dataclass
class Opt:
    """One command-line option, declared once: parser, help and defaults."""

    flags: tuple[str, ...]
    help: str
    default: Any = None
    type: Callable | None = None
    metavar: str | None = None
    choices: Sequence | None = None
    action: str | None = None
    dest: str | None = None
    nargs: str | None = None

    def __init__(self, *flags, help, default=None, type=None, metavar=None,
                 choices=None, action=None, dest=None, nargs=None):
        self.flags = flags
        self.help = help
        self.default = default
        self.type = type
        self.metavar = metavar
        self.choices = choices
        self.action = action
        self.dest = dest
        self.nargs = nargs

    @property
    def positional(self) -> bool:
        return not self.flags[0].startswith("-")

    def add_to(self, parser: argparse.ArgumentParser) -> None:
        kw: dict[str, Any] = {"help": self.help}
        if self.action:
            kw["action"] = self.action
        if self.action in (None, "append"):   # the actions that take a value
            if self.type is not None:
                kw["type"] = self.type
            if self.metavar:
                kw["metavar"] = self.metavar
            if self.choices is not None:
                kw["choices"] = self.choices
            if self.nargs:
                kw["nargs"] = self.nargs
        if self.default is not None or not self.positional:
            kw["default"] = self.default
        if self.dest and not self.positional:
            kw["dest"] = self.dest
        parser.add_argument(*self.flags, **kw)

    def man_entry(self) -> str:
        if self.positional:
            head = self.metavar or self.flags[0]
        else:
            arg = ""
            if self.action not in ("store_true", "store_false", "count"):
                arg = " " + (self.metavar or (self.dest or self.flags[-1].lstrip("-")).upper())
            head = ", ".join(self.flags) + arg
        text = self.help
        if self.choices is not None:
            text += " One of: " + ", ".join(str(c) for c in self.choices) + "."
        if self.default not in (None, False) and self.action is None:
            text += f" Default: {self.default}."
        body = textwrap.fill(text, width=72, initial_indent="        ",
                             subsequent_indent="        ")
        return f"    {head}\n{body}"


COMMON_OPTS = [
    Opt("-q", "--quiet", action="store_true",
        help="Print no progress bar and no summary on stderr; errors are still printed."),
    Opt("--trust-inputs", action="store_true",
        help="Skip the check that inputs belong together (that each file's provenance "
             "names the digest of the other inputs it was made from)."),
    Opt("-h", "--help", action="store_true", help="Print this manual page and exit."),
]


def manual(doc: str, options: Sequence[Opt]) -> str:
    """The man page: the module docstring with OPTIONS generated in place.

    The docstring holds NAME, SYNOPSIS, DESCRIPTION, FILES, EXAMPLES and SEE
    ALSO; a line that reads exactly `OPTIONS` is replaced by the generated
    section, and EXIT STATUS is appended before SEE ALSO (unless the
    docstring has its own: a program whose statuses mean other things).
    """
    opts = list(options) + COMMON_OPTS
    section = "OPTIONS\n" + "\n".join(o.man_entry() for o in opts) + "\n"
    text = textwrap.dedent(doc).strip("\n") + "\n"
    own_status = "\nEXIT STATUS\n" in "\n" + text
    out = []
    for line in text.splitlines(keepends=True):
        if line.strip() == "OPTIONS":
            out.append(section)
        elif line.startswith("SEE ALSO") and not own_status:
            out.append(EXIT_STATUS_TEXT + "\n" + line)
        else:
            out.append(line)
    return "".join(out)


class Messages:
    """stderr for one program: warnings, summaries, a TTY-only progress bar."""

    def __init__(self, prog: str, quiet: bool = False, stream=None):
        self.prog = prog
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.warnings: dict[str, int] = {}

    def error(self, msg: str) -> None:
        print(f"{self.prog}: {msg}", file=self.stream)

    def warn(self, msg: str) -> None:
        if not self.quiet:
            print(f"{self.prog}: warning: {msg}", file=self.stream)

    def info(self, msg: str) -> None:
        if not self.quiet:
            print(f"{self.prog}: {msg}", file=self.stream)

    def count(self, what: str, n: int = 1) -> None:
        """Count a non-fatal oddity, reported once in the summary."""
        self.warnings[what] = self.warnings.get(what, 0) + n

    def summarise(self) -> None:
        """One warning line per counted oddity, sorted; run_stage calls it."""
        for what, n in sorted(self.warnings.items()):
            self.warn(f"{what}: {n}")

    def progress(self, items: Iterable, total: int | None = None,
                 label: str = "") -> Iterator:
        """Yield items, drawing a bar on stderr when it is a terminal."""
        show = (not self.quiet) and hasattr(self.stream, "isatty") and self.stream.isatty()
        if not show:
            yield from items
            return
        if total is None:
            try:
                total = len(items)  # type: ignore[arg-type]
            except TypeError:
                total = 0
        t0 = time.monotonic()
        last = 0.0
        for i, item in enumerate(items):
            now = time.monotonic()
            if now - last > 0.1:
                last = now
                frac = (i / total) if total else 0.0
                bar = "#" * int(30 * frac)
                print(f"\r{self.prog}: {label} [{bar:<30}] {i}/{total or '?'} "
                      f"{now - t0:5.1f}s", end="", file=self.stream, flush=True)
            yield item
        print(f"\r{self.prog}: {label} done in {time.monotonic() - t0:.1f}s" + " " * 30,
              file=self.stream)


@dataclass
class Input:
    """An input file read whole, with the digest that provenance records."""

    name: str
    data: bytes
    sha256: str = field(init=False)

    def __post_init__(self):
        self.sha256 = hashlib.sha256(self.data).hexdigest()

    def text(self) -> str:
        try:
            return self.data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise StageError(f"{self.name}: not UTF-8 text (byte {exc.start})") from None

    def provenance(self) -> dict:
        return {"path": self.name, "sha256": self.sha256}


# Every input read by this run of a stage (for the internal-error line's
# report and the check that inputs belong together), the provenance of each
# one read with its format, and whether that check is skipped
_READ: list[Input] = []
_MADE_FROM: list[tuple[Input, list]] = []
_TRUST = {"inputs": False}


def read_input(name: str) -> Input:
    """Read a file argument (`-` is stdin) whole; an unreadable one is EXIT_IO."""
    try:
        if name == "-":
            if sys.stdin is None:
                raise StageError("stdin: cannot read: it is closed", EXIT_IO)
            inp = Input("-", sys.stdin.buffer.read())
        else:
            with open(name, "rb") as f:
                inp = Input(name, f.read())
    except OSError as exc:
        where = "stdin" if name == "-" else name
        raise StageError(f"{where}: cannot read: {exc.strerror}", EXIT_IO) from None
    _READ.append(inp)
    return inp


def read_format(module, source: Input, context: str = "", **options):
    """The file `source` read by the format module `module` (formats/NAME.py),
    with the reader's keyword `options` if any.

    A file that breaks its format raises FormatError, naming the file, the
    line and the field; run_stage reports it in one line with EXIT_DATA.
    `context` says why the file was read when its name alone does not (a
    file named inside another); it is added to that line in parentheses.
    The file is then checked against the other inputs of this run
    (`check_together`).
    """
    try:
        parsed = module.read(source.data, source.name, **options)
    except FormatError as exc:
        if not context:
            raise
        raise StageError(f"{exc} ({context})") from None
    provenance = getattr(parsed, "provenance", None)
    if isinstance(provenance, list):
        _MADE_FROM.append((source, provenance))
    if not _TRUST["inputs"]:
        check_together()
    return parsed


def let_go(*inputs: Input) -> None:
    """Drop the bytes of inputs already parsed (their digests stay, for provenance):
    a stage reading a large file need not hold it beside what it made of it."""
    for inp in inputs:
        if inp is not None:
            inp.data = b""


def file_kind(name: str) -> str:
    """What kind of chain file a name is, by its extension: ".poly", ".cell",
    ".0.patch", ".1.patch" (patch files of both levels share one extension)."""
    base = os.path.basename(name).lower()
    stem, ext = os.path.splitext(base)
    if ext == ".patch":
        level = os.path.splitext(stem)[1]
        return level + ext if level in (".0", ".1") else ext
    return ext


def _last_of_each_kind(provenance: list, made: Input) -> dict[str, dict]:
    """Kind -> the latest file of that kind in a file's making: the input
    record of the last program in its provenance that read one, or the file
    itself for its own kind (stdin and unnamed kinds left out)."""
    out: dict[str, dict] = {}
    for step in provenance:
        for inp in step.get("inputs", []) if isinstance(step, dict) else []:
            if isinstance(inp, dict) and inp.get("path") not in (None, "-"):
                kind = file_kind(str(inp["path"]))
                if kind:
                    out[kind] = inp
    if made.name != "-" and file_kind(made.name):
        out[file_kind(made.name)] = made.provenance()
    return out


def check_together() -> None:
    """Every input whose provenance names another input of this run was made
    from that very file.

    For a file A read with its provenance and another input B, the last
    program in A's provenance that read a file of B's kind (by extension)
    must have read B's bytes (same SHA-256): a .cell made from another
    .partition, a .0.patch from another .1.patch, or a .poly from another
    DXF is refused in one line naming both files. Two inputs whose
    provenances both name a kind (the .poly behind a .cell and behind a
    .1.patch) must name the same file as the last of it. Inputs read from
    stdin, and kinds a provenance does not mention, are not checked.
    """
    for (a, pa), (b, pb) in ((x, y) for i, x in enumerate(_MADE_FROM) for y in _MADE_FROM[i + 1:]):
        last_a, last_b = _last_of_each_kind(pa, a), _last_of_each_kind(pb, b)
        # two files of one kind (shards to merge, levels of one solution) are
        # compared by what they were made from, not by themselves
        same = {file_kind(a.name)} & {file_kind(b.name)}
        for kind in sorted(set(last_a) & set(last_b) - same):
            da, db = last_a[kind], last_b[kind]
            if da.get("sha256") != db.get("sha256"):
                raise StageError(
                    f"{a.name} and {b.name} were made from different {kind} files "
                    f"({da.get('path')}@{str(da.get('sha256'))[:12]} and {db.get('path')}@"
                    f"{str(db.get('sha256'))[:12]}); the inputs do not belong together "
                    "(--trust-inputs skips this check)")
    for made, provenance in _MADE_FROM:
        for other in _READ:
            if other is made or other.name == "-":
                continue
            kind = file_kind(other.name)
            recorded = None
            for step in reversed(provenance):
                for inp in step.get("inputs", []) if isinstance(step, dict) else []:
                    if isinstance(inp, dict) and file_kind(str(inp.get("path", ""))) == kind:
                        recorded = recorded or inp
                if recorded is not None:
                    break
            if recorded is None or recorded.get("sha256") in (None, other.sha256):
                continue
            raise StageError(
                f"{made.name}: made from another {kind} than {other.name} ({recorded.get('path')}"
                f"@{str(recorded.get('sha256'))[:12]} in its provenance, {other.name}@"
                f"{other.sha256[:12]} given); the inputs do not belong together "
                "(--trust-inputs skips this check)")


def write_output(name: str, data: bytes | Iterable[bytes]) -> None:
    """Write the finished output, whole or not at all.

    data is the bytes, or an iterable of chunks of them (a file written
    line by line as it is made: it is never held whole in memory; to a
    file it still appears whole or not at all).

    `-` is stdout. A regular file (or a new name) is written to a temporary
    file beside it and renamed into place, so a failure leaves the old file
    as it was; a symbolic link is followed and its target replaced the same
    way. Anything else that already exists (a device such as /dev/null, a
    FIFO, a socket, /dev/stdout) is written through, never replaced; a
    directory is refused. Every failure is EXIT_IO with one line.
    """
    if name == "-":
        if sys.stdout is None:
            raise StageError("stdout: cannot write: it is closed", EXIT_IO)
        try:
            out = sys.stdout.buffer
            for chunk in _chunks(data):
                out.write(chunk)
            out.flush()
        except BrokenPipeError:
            _silence_stdout()
            raise StageError(f"stdout: cannot write: {BROKEN_PIPE}", EXIT_IO) from None
        except OSError as exc:
            _silence_stdout()
            raise StageError(f"stdout: cannot write: {exc.strerror or exc}", EXIT_IO) from None
        return
    target = os.path.realpath(name)     # a symlink's target; the path itself otherwise
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise StageError(f"{name}: cannot write: {exc.strerror}", EXIT_IO) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise StageError(f"{name}: cannot write: is a directory", EXIT_IO)
    if mode is not None and not stat.S_ISREG(mode):
        try:                            # a device or FIFO: written through, never replaced
            with open(target, "wb", buffering=0) as f:
                for chunk in _chunks(data):
                    view = memoryview(chunk)
                    while view:
                        view = view[f.write(view):]
        except OSError as exc:
            raise StageError(f"{name}: cannot write: {exc.strerror}", EXIT_IO) from None
        return
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=".", suffix=".tmp", dir=os.path.dirname(target))
        with os.fdopen(fd, "wb") as f:
            for chunk in _chunks(data):
                f.write(chunk)
        publish(tmp, target)
        tmp = None
    except OSError as exc:
        raise StageError(f"{name}: cannot write: {exc.strerror}", EXIT_IO) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _chunks(data: bytes | Iterable[bytes]) -> Iterable[bytes]:
    """write_output's data as chunks: bytes is one."""
    return (data,) if isinstance(data, (bytes, bytearray, memoryview)) else data


class StagedFiles:
    """Many output files that appear together or not at all (a frame sequence).

    `path(final)` names a file in a staging folder (a hidden folder in the
    final file's own folder, so a rename is atomic); `commit()` renames every
    staged file into place once the whole sequence is written. Leaving the
    `with` block without a commit (an error, Ctrl-C) removes the staging
    folders, so an interrupted run leaves no partial sequence behind.
    """

    def __init__(self, prefix: str = ".staged-"):
        self.prefix = prefix
        self.folders: dict[str, str] = {}
        self.files: list[tuple[str, str]] = []

    def path(self, final: str) -> str:
        folder = os.path.dirname(os.path.abspath(final))
        if folder not in self.folders:
            try:
                os.makedirs(folder, exist_ok=True)
                self.folders[folder] = tempfile.mkdtemp(prefix=self.prefix, dir=folder)
            except OSError as exc:
                raise StageError(f"{final}: cannot write: {exc.strerror}", EXIT_IO) from None
        staged = os.path.join(self.folders[folder], os.path.basename(final))
        self.files.append((staged, final))
        return staged

    def commit(self) -> None:
        try:
            for staged, final in self.files:
                os.replace(staged, final)
        except OSError as exc:
            raise StageError(f"{exc.filename}: cannot write: {exc.strerror}", EXIT_IO) from None
        self.files = []

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        for folder in self.folders.values():
            shutil.rmtree(folder, ignore_errors=True)


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null, so that the interpreter's last flush of a
    broken stdout adds no second message."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def publish(tmp: str, name: str) -> None:
    """Move a finished temporary file into place, with the mode a plain
    open() would have given it (mkstemp makes it 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, name)


def _report_line(prog: str, argv: Sequence[str]) -> str:
    """How to report a bug: the command and the digests of the inputs read."""
    inputs = ", ".join(f"{i.name}@{i.sha256[:12]}" for i in _READ) or "none read"
    return (f"(a bug: please report it with the command `{shlex.join([prog, *argv])}` and "
            f"the inputs {inputs}; WALK_TRACEBACK=1 shows the trace)")


def run_stage(prog: str, doc: str, options: Sequence[Opt],
              work: Callable[[argparse.Namespace, Messages], int | None],
              argv: Sequence[str] | None = None) -> int:
    """Parse argv, run `work(args, messages)` and turn failures into exit codes.

    `work` reads its inputs, computes, and writes its output with
    `write_output` only at the end, so a failure leaves nothing behind. An
    input that breaks its format (FormatError, from any reader of formats/)
    is bad data: its message is the one line, the status EXIT_DATA.
    """
    argv = list(sys.argv[1:] if argv is None else argv)

    class Parser(argparse.ArgumentParser):
        def error(self, message):  # one line, exit 2
            print(f"{prog}: {message} (see {prog} --help)", file=sys.stderr)
            raise SystemExit(EXIT_USAGE)

    parser = Parser(prog=prog, add_help=False)
    for opt in list(options) + COMMON_OPTS:
        opt.add_to(parser)
    if "-h" in argv or "--help" in argv:
        sys.stdout.write(manual(doc, options))
        return EXIT_OK
    args = parser.parse_args(argv)
    args.argv = argv
    _READ.clear()
    _MADE_FROM.clear()
    _TRUST["inputs"] = args.trust_inputs
    msgs = Messages(prog, quiet=args.quiet)
    try:
        status = work(args, msgs)
        msgs.summarise()
    except StageError as exc:
        msgs.error(str(exc))
        return exc.status
    except FormatError as exc:
        msgs.error(str(exc))
        return EXIT_DATA
    except KeyboardInterrupt:
        msgs.error("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        msgs.error(f"stdout: cannot write: {BROKEN_PIPE}")
        return EXIT_IO
    except MemoryError:
        msgs.error("out of memory " + _report_line(prog, argv))
        return EXIT_INTERNAL
    except OSError as exc:     # a file the stage opened itself: not found, full disk, ...
        where = exc.filename if exc.filename is not None else "a file"
        msgs.error(f"{where}: {exc.strerror or exc}")
        return EXIT_IO
    except Exception as exc:  # a bug: say so in one line, keep the trace on demand
        if os.environ.get("WALK_TRACEBACK"):
            raise
        msgs.error(f"internal error: {type(exc).__name__}: {exc} " + _report_line(prog, argv))
        return EXIT_INTERNAL
    return EXIT_OK if status is None else status


def memory_budget(text: str) -> int:
    """The bytes a stage may use (its --max-memory option), from its text.

    A size with K, M, G or T (binary multiples, an optional B or iB: 512M,
    4G, 1.5TiB) or a plain number of bytes; 'auto' is half the memory
    available now: the least of MemAvailable in /proc/meminfo, what the
    control group's memory.max leaves, and the address-space limit
    (ulimit -v); 4 GiB where none can be read. Stages whose work grows
    with a setting or with the model (radiosity's patches, render's
    --size, mkdisplay's inputs) estimate their peak memory before the work
    and stop with one line when it is over this budget, rather than grow
    until the machine swaps or kills them. A bad size is a usage error.
    """
    if text == "auto":
        room = []
        with contextlib.suppress(OSError, KeyError, ValueError, IndexError):
            with open("/proc/meminfo") as f:
                fields = dict(line.split(":", 1) for line in f if ":" in line)
            room.append(int(fields["MemAvailable"].split()[0]) * 1024)
        with contextlib.suppress(OSError, ValueError):
            with open("/sys/fs/cgroup/memory.max") as f, open("/sys/fs/cgroup/memory.current") as g:
                room.append(int(f.read()) - int(g.read()))
        limit = resource.getrlimit(resource.RLIMIT_AS)[0]
        if limit != resource.RLIM_INFINITY:
            room.append(limit)
        return max(min(room), 0) // 2 if room else 4 << 30
    scale = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    number = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = number[-1:] if number[-1:] in "KMGT" else ""
    try:
        value = float(number[:len(number) - len(unit)]) * scale[unit]
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise StageError(f"--max-memory {text!r}: expected auto or a size such as 512M, "
                         "4G or 1.5T", EXIT_USAGE)
    return int(value)


# Options that change where output and messages go, never the data itself:
# left out of provenance so the same inputs give the same bytes.
# Options that cannot change an output's bytes (--jobs: how many processes;
# --max-memory: whether the stage runs, not what it writes)
_NOT_PROVENANCE = {"-o": True, "--output": True, "-q": False, "--quiet": False,
                   "--jobs": True, "--trust-inputs": False, "--max-memory": True}


def provenance_entry(prog: str, argv: Sequence[str], inputs: Sequence[Input]) -> dict:
    """What this run adds to a header's provenance list.

    The arguments are recorded as given, less the output file, --quiet and --jobs.
    """
    from walklib import __version__
    args: list[str] = []
    skip = False
    for a in argv:
        if skip:
            skip = False
            continue
        flag = a.split("=", 1)[0]
        if flag in _NOT_PROVENANCE:
            skip = _NOT_PROVENANCE[flag] and "=" not in a
            continue
        args.append(a)
    return {"program": prog, "version": __version__, "args": args,
            "inputs": [i.provenance() for i in inputs]}


def chain_provenance(upstream: Iterable[Sequence[dict]], own: dict) -> list[dict]:
    """Upstream provenance lists joined (each step once, in order) plus this run."""
    seen: set[str] = set()
    out: list[dict] = []
    import json
    for prov in upstream:
        for step in prov:
            key = json.dumps(step, sort_keys=True)
            if key not in seen:
                seen.add(key)
                out.append(step)
    out.append(own)
    return out


__all__ = [
    "EXIT_OK", "EXIT_DATA", "EXIT_USAGE", "EXIT_NO_3D", "EXIT_IO", "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "StageError", "Opt", "Messages", "Input", "read_input", "read_format", "write_output",
    "StagedFiles",
    "run_stage", "manual", "provenance_entry", "chain_provenance", "memory_budget",
]
