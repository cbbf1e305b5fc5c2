"""Per-cycle loops compiled with numba on first use.

A few loops run every control cycle or simulator tick over a handful of numbers (the map
projection, Pure pursuit's target search, Stanley's nearest sample, the corridor check, the
vehicle model's integration, the oracle camera's line outlines); in Python each costs
microseconds, and a
numpy call on so few points costs as much. ``jit`` compiles such a loop with numba the first time
it is called (numba is imported then, and the machine code is cached on disk), while the function
stays plain Python under ``.py`` for tests and reading.
"""

from __future__ import annotations

import functools
from collections.abc import Callable


def jit(fn: Callable | None = None, *, nogil: bool = False) -> Callable:
    """``fn`` compiled by numba (nopython, cached) when first called; ``.py`` is ``fn`` itself.
    ``@jit(nogil=True)``: the compiled function runs without Python's lock (for a loop long enough
    to run on a thread of its own: the PNG encoder, bags/png.py); the per-cycle loops keep it, as
    releasing it costs more than they do.

    A compiled function may call other ``jit`` functions of its module: they are compiled first
    and take their names' places in the module (numba resolves them there)."""
    if fn is None:
        return functools.partial(jit, nogil=nogil)

    @functools.wraps(fn)
    def call(*args):
        d = call.dispatcher
        return (d if d is not None else _compiled(call))(*args)

    call.py = fn
    call.dispatcher = None
    call.nogil = nogil
    return call


def _compiled(wrapper: Callable):
    if wrapper.dispatcher is None:
        from numba import njit

        names = wrapper.py.__globals__
        for name in wrapper.py.__code__.co_names:  # the jit functions it calls
            dep = names.get(name)
            if hasattr(dep, "dispatcher") and hasattr(dep, "py"):
                names[name] = _compiled(dep)
        dispatcher = njit(cache=True, nogil=wrapper.nogil)(wrapper.py)
        dispatcher.py, dispatcher.dispatcher = wrapper.py, dispatcher  # it may stand in for the wrapper
        wrapper.dispatcher = dispatcher
    return wrapper.dispatcher
