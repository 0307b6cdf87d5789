"""One root seed -> a ``numpy.random.SeedSequence`` tree -> named, independent streams.

A stream is identified by its name (and optional extra keys such as a replicate index),
never by the order in which streams are requested, so adding a stage or running on more
workers never changes the numbers another stage sees.
"""

from __future__ import annotations

import zlib

import numpy as np


def _name_key(name: str) -> int:
    return zlib.crc32(name.encode())


def seed_sequence(root_seed: int, name: str, *keys: int) -> np.random.SeedSequence:
    """The SeedSequence of stream ``name`` (and sub-keys) under ``root_seed``."""
    return np.random.SeedSequence(root_seed, spawn_key=(_name_key(name), *keys))


def stream(root_seed: int, name: str, *keys: int) -> np.random.Generator:
    """A PCG64 generator for stream ``name`` under ``root_seed``."""
    return np.random.Generator(np.random.PCG64(seed_sequence(root_seed, name, *keys)))


def stream_key(root_seed: int, name: str) -> int:
    """A 63-bit integer key for counter-based draws inside compiled kernels."""
    return int(seed_sequence(root_seed, name).generate_state(1, np.uint64)[0] >> np.uint64(1))


def pick_agents(
    root_seed: int, n: int, fraction: float, count: int | None, selection: str
) -> np.ndarray:
    """Sorted indices of ``count`` agents (else round(fraction * n)) out of n.

    ``selection`` "index" takes the first ones; "random" draws them from stream "roles".
    """
    k = count if count is not None else round(fraction * n)
    if selection == "index":
        return np.arange(k)
    return np.sort(stream(root_seed, "roles").choice(n, size=k, replace=False))
