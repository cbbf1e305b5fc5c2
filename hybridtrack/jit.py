"""Per-cycle loops compiled with numba on first use.

A few loops run every control cycle over a handful of points (the map projection, Pure
pursuit's target search, Stanley's nearest sample); in Python each costs microseconds, and a
numpy call on so few points costs as much. ``jit`` compiles such a loop with numba the first time
it is called (numba is imported then, and the machine code is cached on disk), while the function
stays plain Python under ``.py`` for tests and reading.
"""

from __future__ import annotations

import functools
from collections.abc import Callable


def jit(fn: Callable) -> Callable:
    """``fn`` compiled by numba (nopython, cached) when first called; ``.py`` is ``fn`` itself."""
    compiled = None

    @functools.wraps(fn)
    def call(*args):
        nonlocal compiled
        if compiled is None:
            from numba import njit

            compiled = njit(cache=True)(fn)
        return compiled(*args)

    call.py = fn
    return call
