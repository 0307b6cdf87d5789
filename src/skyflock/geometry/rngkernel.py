"""Counter-based uniform draws for compiled kernels.

A draw is a pure function of (stream key, counters), so it does not depend on the order
in which threads visit agents: the run is bit-identical whatever the thread count.
The mixer is SplitMix64's finaliser.
"""

from __future__ import annotations

import numpy as np

from skyflock.geometry.jit import kernel

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@kernel(inline="always")
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@kernel
def hash_uniform(key, a, b, c):
    """Uniform draw on [0, 1) from a 63-bit ``key`` and three non-negative counters."""
    z = _mix(np.uint64(key) + _GOLDEN * (np.uint64(a) + np.uint64(1)))
    z = _mix(z ^ (np.uint64(b) * _GOLDEN))
    z = _mix(z ^ (np.uint64(c) * _M1 + np.uint64(1)))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
