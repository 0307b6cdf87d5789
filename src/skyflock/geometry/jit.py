"""The one decorator for compiled kernels.

``cache=True``: compiled once, loaded from disk afterwards (see ``skyflock.kernel_cache``).
``error_model="numpy"``: a division by zero gives inf/nan instead of a Python exception,
which removes a check from every division (it halved the controller's cost per neighbour).
Kernels must therefore guard their divisions themselves, as they do.
"""

from __future__ import annotations

import re

from numba import njit


def kernel(func=None, **options):
    """``numba.njit`` with skyflock's defaults; use as ``@kernel`` or ``@kernel(nogil=True)``."""
    opts = {"cache": True, "error_model": "numpy", **options}
    return njit(**opts) if func is None else njit(**opts)(func)


def one_line(exc: BaseException) -> str:
    """The line of an error that says what is wrong, at most 200 characters: for a numba
    error, not its pipeline banner, source excerpt or file positions (numba's colours off)."""
    skip = ("Failed in ", "During: ", "File ", "^", "Internal error at", "<", ">")
    for line in str(exc).splitlines():
        text = re.sub(r"\x1b\[[0-9;]*m", "", line).strip()
        if text and not text.startswith(skip):
            return text[:200]
    return type(exc).__name__
