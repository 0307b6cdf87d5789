"""Shared fixtures and helpers."""

from __future__ import annotations

import pytest

from skyflock.config import load_scenario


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
