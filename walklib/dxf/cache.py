"""The parse cache of the DXF front end: each drawing is parsed once.

dxf2poly, dxf2sc, dxf2circuit and dxf2template each read the same DXF; the
first to parse it keeps the drawing ezdxf made (pickled, with the
warnings its reading counted and what it expands to at the arc angle
that program used) in the cache folder, under a name made from
the SHA-256 of the file's bytes, and the others load it from there instead
of parsing again. The programs stay separate and write the same bytes as
without the cache.

The folder is $WALK_CACHE (unset, empty or `off`: no cache); the Makefile
sets it to build/cache. An entry is written to a temporary file and
renamed into place, so programs run side by side (make -j) never see half
of one; an entry that cannot be read (cut short, another ezdxf or Python)
is ignored and replaced, and a changed DXF has another digest and a
changed reader (dxfscene.py) another stamp, so no entry goes stale; the folder keeps the KEEP most recent entries. Because a
pickle is code to Python, an entry is loaded only from a folder and file
of the user's own that no one else may write.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import stat
import sys
import tempfile

ENV = "WALK_CACHE"
KEEP = 32            # entries kept in the folder, the most recently written
VERSION = 2          # of what an entry holds


def folder() -> str | None:
    """The cache folder ($WALK_CACHE), or None for no cache."""
    env = os.environ.get(ENV, "").strip()
    return None if env in ("", "off") else env


@functools.lru_cache(maxsize=None)
def _stamp() -> tuple:
    """What an entry was made with: this format, ezdxf, Python and the reader
    (dxfscene.py, whose loading the cache stands in for)."""
    import ezdxf
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "dxfscene.py"),
              "rb") as f:
        reader = hashlib.sha256(f.read()).hexdigest()
    return (VERSION, ezdxf.__version__, sys.version_info[:2], reader)


def _entry(folder: str, sha256: str) -> str:
    return os.path.join(folder, f"dxf-{sha256[:40]}.pickle")


def _private(path: str) -> bool:
    """Owned by this user and writable by no one else."""
    try:
        st = os.stat(path)
    except OSError:
        return False
    return st.st_uid == os.getuid() and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def load(folder: str | None, sha256: str):
    """(drawing, warnings counted while reading it) from the cache, or None."""
    hit = load_sized(folder, sha256)
    return None if hit is None else hit[:2]


def load_sized(folder: str | None, sha256: str):
    """(drawing, warnings counted while reading it, sizes) from the cache, or
    None; sizes: what the drawing expands to, by arc angle, as the program
    that stored it measured (walklib.dxf.dxfscene.read_dxf)."""
    if folder is None:
        return None
    path = _entry(folder, sha256)
    if not (_private(folder) and _private(path)):
        return None
    try:
        with open(path, "rb") as f:
            stamp, digest, counts, doc, sizes = pickle.load(f)
    except Exception:     # cut short, another version, too deep: parse afresh
        return None
    if stamp != _stamp() or digest != sha256 or type(sizes) is not dict:
        return None
    return doc, counts, sizes


def store(folder: str | None, sha256: str, doc, counts: dict[str, int],
          sizes: dict | None = None) -> None:
    """Keep a drawing (with its sizes, see load_sized) for the next program;
    a cache that cannot be written is no error (the drawing is parsed again
    next time)."""
    if folder is None:
        return
    tmp = None
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        if not _private(folder):
            return
        fd, tmp = tempfile.mkstemp(prefix=".", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as f:
            pickle.dump((_stamp(), sha256, counts, doc, dict(sizes or {})), f,
                        protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, _entry(folder, sha256))
        tmp = None
        _prune(folder)
    except Exception:     # no room, no permission, a drawing too deep to pickle
        pass
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _prune(folder: str) -> None:
    """Remove all but the KEEP most recently written entries."""
    entries = []
    for name in os.listdir(folder):
        if name.startswith("dxf-") and name.endswith(".pickle"):
            with contextlib.suppress(OSError):
                entries.append((os.stat(os.path.join(folder, name)).st_mtime, name))
    for _, name in sorted(entries, reverse=True)[KEEP:]:
        with contextlib.suppress(OSError):
            os.unlink(os.path.join(folder, name))
