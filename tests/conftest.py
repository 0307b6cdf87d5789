"""Shared fixtures and helpers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from skyflock.config import load_scenario


def views(dim: int, reach: float, speed: float, most: int = 12):
    """Hypothesis strategy of one agent's view: own (pos, vel), neighbours' (pos, vel)."""
    coord, vel = st.floats(-reach, reach), st.floats(-speed, speed)
    return st.integers(0, most).flatmap(lambda n: st.tuples(
        arrays(np.float64, (dim,), elements=coord), arrays(np.float64, (dim,), elements=vel),
        arrays(np.float64, (n, dim), elements=coord), arrays(np.float64, (n, dim), elements=vel),
    ))  # fmt: skip


def random_rotation(seed: int, dim: int) -> np.ndarray:
    """A uniformly random rotation (or reflection) matrix (dim, dim)."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(dim, dim)))
    return q * np.sign(np.diag(r))


def quiet_single(extra: list[str] | None = None):
    """One drone alone: no arena, no noise, no delay — for closed-form checks."""
    base = [
        "swarm.count=1",
        'arena.shape="none"',
        "sensing.gps_noise=0",
        "noise.outer=0",
        "comms.delay=0",
        'swarm.heading="aligned"',
    ]
    return load_scenario("default", base + (extra or []))


@pytest.fixture
def tiny():
    return load_scenario("tiny")
