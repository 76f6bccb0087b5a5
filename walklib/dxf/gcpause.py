"""Python's cycle collector held off while a drawing's objects are made.

Reading a DXF (or loading it from the parse cache) and walking it make
hundreds of thousands of objects that all live to the end of the program;
the generational collector would scan them again and again as they pile
up, for nothing: about a fifth of dxf2poly's time on a 200,000-face model.
`paused()` disables it for the block and restores the state it found, so
garbage with cycles made meanwhile is collected afterwards as usual.
"""
from __future__ import annotations

import gc
from contextlib import contextmanager


@contextmanager
def paused():
    """Disable the cycle collector for the block (re-enabled after it, if it was on)."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


__all__ = ["paused"]
