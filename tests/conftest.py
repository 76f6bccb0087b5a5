"""Shared fixtures: the samples' chains, built once per test session.

No test reads a file that `make` built beforehand. A test that needs a
sample's chain asks the `sample_chain` fixture for it:

    def test_x(sample_chain):
        stem = sample_chain("threeroom", "cell")   # .../threeroom/threeroom
        pf = poly.read(stem + ".poly")

`sample_chain(NAME, UPTO)` generates samples/NAME's DXF into one temporary
folder of the session and runs the stages (in this process, through their
`main`) up to the extension UPTO, building only what UPTO needs and each
file once. Under pytest-xdist the workers share the folder: each file is
built by the first worker that asks for it, under a lock, and read by the
others. The result is the stem (the folder and NAME, no extension).

The steps follow the Makefile's rules for the plain chain (not the repaired
one), with the Makefile's per-model partition flags.
"""
from __future__ import annotations

import contextlib
import fcntl
import importlib
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLES = ("threeroom", "office", "hall")
PARTITION_FLAGS = {"office": ["--threshold", "0.5"]}

# extension -> (the extensions it is made from, the stage argv builder)
_STEPS = {
    "dxf": ((), None),
    "poly": (("dxf",), lambda s: ("dxf2poly", ["--map", s + ".scmap", s + ".dxf"])),
    "sc": (("poly",), lambda s: ("dxf2sc", ["--map", s + ".scmap", s + ".dxf", s + ".poly"])),
    "circuit": (("sc",), lambda s: ("dxf2circuit", ["--schedule", s + ".lum", s + ".dxf",
                                                    s + ".poly", s + ".sc"])),
    "template": (("circuit",), lambda s: ("dxf2template", ["--circuit", s + ".circuit",
                                                           s + ".dxf", s + ".poly"])),
    "partition": (("sc",), lambda s: ("partition", ["--sc", s + ".sc",
                                                    *PARTITION_FLAGS.get(os.path.basename(s), []),
                                                    s + ".poly"])),
    "cell": (("partition",), lambda s: ("cells", ["--sc", s + ".sc", "--jobs", "1",
                                                  s + ".partition", s + ".poly"])),
    "1.patch": (("circuit",), lambda s: ("radiosity", ["--jobs", "1", s + ".poly", s + ".sc",
                                                       s + ".circuit"])),
    "0.patch": (("1.patch",), lambda s: ("coarsen", ["--poly", s + ".poly", s + ".1.patch"])),
    "display": (("0.patch", "cell", "template"),
                lambda s: ("mkdisplay", [s + ".0.patch", s + ".1.patch", s + ".partition",
                                         s + ".cell", s + ".template"])),
}


@contextlib.contextmanager
def _locked(path: str):
    with open(path + ".lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _generate(name: str, folder: str) -> None:
    importlib.import_module(f"samples.{name}.generate").generate(folder)


def build(folder: str, name: str, ext: str) -> str:
    """Build FOLDER/NAME/NAME.EXT and what it needs; return the stem."""
    if ext not in _STEPS:
        raise ValueError(f"sample_chain: no rule for .{ext} (one of {', '.join(_STEPS)})")
    here = os.path.join(folder, name)
    os.makedirs(here, exist_ok=True)
    stem = os.path.join(here, name)
    needs, step = _STEPS[ext]
    for need in needs:
        build(folder, name, need)
    target = f"{stem}.{ext}"
    with _locked(target):
        if os.path.exists(target):
            return stem
        if step is None:
            _generate(name, here)
            return stem
        program, argv = step(stem)
        module = __import__(f"stages.{program}", fromlist=["main"])
        partial = target + ".part"
        status = module.main(["-q", *argv, "-o", partial])
        if status != 0:
            raise RuntimeError(f"sample_chain: {program} {' '.join(argv)} exited {status}")
        os.replace(partial, target)
    return stem


def written_chain(folder: str, name: str, write, ext: str) -> str:
    """Build FOLDER/NAME/NAME.EXT from what write(FOLDER/NAME) writes (NAME.dxf and the
    files its steps read: .scmap, .lum); return the stem."""
    here = os.path.join(folder, name)
    os.makedirs(here, exist_ok=True)
    if not os.path.exists(os.path.join(here, name + ".dxf")):
        write(here)
    return build(folder, name, ext)


@pytest.fixture(scope="session")
def sample_chain(tmp_path_factory, worker_id):
    """sample_chain(NAME, UPTO) -> stem of samples/NAME's chain built up to .UPTO."""
    base = tmp_path_factory.getbasetemp()
    if worker_id != "master":   # one folder for all xdist workers of this run
        base = base.parent
    folder = str(base / "sample-chains")
    os.makedirs(folder, exist_ok=True)

    def chain(name: str, upto: str = "cell") -> str:
        if name not in SAMPLES:
            raise ValueError(f"sample_chain: no sample {name!r}")
        return build(folder, name, upto)

    return chain


@pytest.fixture(scope="session")
def threeroom(sample_chain) -> str:
    """The three-room sample's stem, its chain built through the display file."""
    return sample_chain("threeroom", "display")

