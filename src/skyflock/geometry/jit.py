"""The one decorator for compiled kernels.

``cache=True``: compiled once, loaded from disk afterwards (see ``skyflock.kernel_cache``).
``error_model="numpy"``: a division by zero gives inf/nan instead of a Python exception,
which removes a check from every division (it halved the controller's cost per neighbour).
Kernels must therefore guard their divisions themselves, as they do.
"""

from __future__ import annotations

from numba import njit


def kernel(func=None, **options):
    """``numba.njit`` with skyflock's defaults; use as ``@kernel`` or ``@kernel(nogil=True)``."""
    opts = {"cache": True, "error_model": "numpy", **options}
    return njit(**opts) if func is None else njit(**opts)(func)
