"""walkdiff as git's external diff driver (diff.<driver>.command).

git runs the driver once per changed path that its attributes give to the
driver, with 7 arguments:

    PATH OLD-FILE OLD-HEX OLD-MODE NEW-FILE NEW-HEX NEW-MODE

(OLD-FILE or NEW-FILE is /dev/null, its hex and mode `.`, for a file added
or deleted; a working-tree file's hex is all zeros), with 9 where git has
paired two paths (a rename, a copy, `git diff --no-index A B`): then NEW-PATH
and the header lines git would print (similarity index, rename from/to, or
an index line) follow. An unmerged path comes alone.

`external` turns one such call into what git's own diff would print for the
path, a `diff --git` header, followed by walkdiff's findings instead of the
hunks: the Report's text for a file changed, the file's provenance and
summary for a file added or deleted, and for two files walkdiff refuses to
compare (two formats, two models, a file that is not of the chain) that one
line and a unified diff of the two files' --textconv texts.
"""
from __future__ import annotations

import difflib
import hashlib
from dataclasses import dataclass

from formats import registry
from formats.jsonl import FormatError
from walklib import diff as _diff
from walklib.diff import header
from walklib.diff.report import Tolerances

NULL = "/dev/null"
ABBREV = 7          # hex digits of an abbreviated object name, as git prints them


@dataclass
class Side:
    """One side of git's call: the file git wrote (or the working-tree file),
    its object name and mode; `data` is None for the side of an added or
    deleted file (/dev/null)."""

    name: str                   # as walkdiff writes it: a/PATH or b/PATH
    data: bytes | None
    hex: str
    mode: str


def blob_hex(data: bytes, width: int = 40) -> str:
    """git's object name of a blob of these bytes (SHA-1, or SHA-256 for a
    64-digit repository)."""
    h = hashlib.sha256() if width == 64 else hashlib.sha1()
    h.update(b"blob %d\0" % len(data))
    h.update(data)
    return h.hexdigest()


def _hex(side: Side) -> str:
    """The side's abbreviated object name; git passes zeros for a working-tree
    file, whose name is then computed as git would."""
    if side.data is None:
        return "0" * ABBREV
    if side.hex and set(side.hex) == {"0"}:
        return blob_hex(side.data, len(side.hex))[:ABBREV]
    return side.hex[:ABBREV]


def git_header(path: str, new_path: str, old: Side, new: Side,
               message: str | None) -> list[str]:
    """The lines git prints above a file's hunks: `diff --git a/PATH b/PATH`,
    then git's own lines where it passed them (a rename, a copy), else the new
    or deleted file's mode, a mode change and the index line."""
    lines = [f"diff --git a/{path} b/{new_path}"]
    if message is not None:
        return lines + [line for line in message.splitlines() if line]
    index = f"index {_hex(old)}..{_hex(new)}"
    if old.data is None:
        return lines + [f"new file mode {new.mode}", index]
    if new.data is None:
        return lines + [f"deleted file mode {old.mode}", index]
    if old.mode != new.mode:
        lines += [f"old mode {old.mode}", f"new mode {new.mode}"]
        return lines + ([index] if old.data != new.data else [])
    return lines + ([f"{index} {new.mode}"] if old.data != new.data else [])


def shown(data: bytes, name: str, tol: Tolerances) -> str:
    """The --textconv text of one file; a file its reader rejects is its
    reader's message and its text (its size and digest where it is binary)."""
    try:
        return _diff.textconv(data, name, tol)
    except (_diff.Refused, FormatError) as exc:
        try:
            body = data.decode("utf-8")
        except UnicodeDecodeError:
            body = f"({len(data)} bytes, sha256 {hashlib.sha256(data).hexdigest()})\n"
        return f"walkdiff: not read: {exc}\n{body}"


def describe(side: Side, what: str) -> list[str]:
    """A file added or deleted: its format, each program run that made it and
    its walkinfo summary."""
    try:
        fmt, head, obj = _diff.read(side.data, side.name)
    except (_diff.Refused, FormatError) as exc:
        return [f"{side.name}: {what}; walkdiff does not read it: {exc}"]
    lines = [f"{_diff.kind(fmt, obj)}: {side.name}: {what}"]
    runs = [line for line in header.render(head) if line.startswith("by ")]
    lines += ["  " + line for line in runs]
    lines += ["  " + line for line in registry.module(fmt).summary(obj)]
    return lines


def body(old: Side, new: Side, tol: Tolerances, any_model: bool = False) -> list[str]:
    """walkdiff's findings from the old side to the new."""
    if old.data is None and new.data is None:
        return []
    if old.data is None:
        return describe(new, "added")
    if new.data is None:
        return describe(old, "deleted")
    try:
        report = _diff.compare(old.data, old.name, new.data, new.name, tol, any_model)
    except (_diff.Refused, FormatError) as exc:
        text_a, text_b = (shown(s.data, s.name, tol).splitlines() for s in (old, new))
        unified = difflib.unified_diff(text_a, text_b, old.name, new.name, lineterm="")
        return [f"walkdiff: not compared: {exc}"] + list(unified)
    return report.text().splitlines()


def external(argv: list[str], read, tol: Tolerances, any_model: bool = False) -> str:
    """What walkdiff prints for one call of git's external diff: `argv` are
    git's 1, 7 or 9 arguments, `read(path)` the bytes of a file git names.

    A ValueError where the arguments are not git's.
    """
    if len(argv) == 1:
        return f"* Unmerged path {argv[0]}\n"
    if len(argv) not in (7, 9):
        raise ValueError(f"git passes 1, 7 or 9 arguments, not {len(argv)}")
    path, old_file, old_hex, old_mode, new_file, new_hex, new_mode = argv[:7]
    new_path, message = (argv[7], argv[8]) if len(argv) == 9 else (path, None)

    def side(prefix: str, name: str, file: str, hex_: str, mode: str) -> Side:
        data = None if file == NULL and mode == "." else read(file)
        return Side(f"{prefix}/{name}", data, hex_, mode)

    old = side("a", path, old_file, old_hex, old_mode)
    new = side("b", new_path, new_file, new_hex, new_mode)
    lines = git_header(path, new_path, old, new, message)
    if old.data is not None and new.data is not None and old.data == new.data:
        return "\n".join(lines) + "\n"      # a mode change or a rename: nothing else changed
    return "\n".join(lines + body(old, new, tol, any_model)) + "\n"
