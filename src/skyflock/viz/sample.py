"""Figures at any N: which drones a figure draws one by one, and the density of all of them.

Up to MAX_TRAJECTORIES drones, the overview and the animation draw every drone. Above it
they draw the trajectories, arrows and links of MAX_TRAJECTORIES drones only, the agents
``round(linspace(0, N - 1, MAX_TRAJECTORIES))`` (every N/K-th index, the first and the last
included: the same drones on every call, no random numbers; the placement numbers the drones
in random order, so for random placements this is an unbiased sample, and for a grid an even
one), under a density image of every drone: a DENSITY_BINS x DENSITY_BINS histogram of the
horizontal positions of all N drones (active or not) at the records drawn, so that it sums to
N times their number. The figure says so in a caption (:func:`sample_note`).

Whatever N, the overview draws a trajectory as straight segments between at most
TRAJECTORY_RECORDS evenly spaced records (the first and the last included; all of them in
runs with fewer): in the 600 s default run every third record, 12 m apart at 4 m/s, which is
below what the figure resolves and a third of the drawing time.
"""

from __future__ import annotations

import numpy as np

MAX_TRAJECTORIES = 500  # drones drawn one by one; above it: this many and a density image
DENSITY_BINS = 200  # histogram bins per axis of the density image
DENSITY_RECORDS = 200  # records the overview's density image sums over, at most
TRAJECTORY_RECORDS = 200  # records a drawn trajectory runs through, at most (evenly spaced)


def evenly_spaced(count: int, most: int = MAX_TRAJECTORIES) -> np.ndarray:
    """Indices (K,) of ``count`` drones (or records) to draw: all of them, or ``most``
    evenly spaced, round(linspace(0, count - 1, most)), the first and the last included."""
    if count <= most:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, most).round().astype(np.int64))


def density(xy: np.ndarray, lo: np.ndarray, hi: np.ndarray, bins: int = DENSITY_BINS):
    """Drones per bin of the box [lo, hi] (m): a (bins, bins) int64 count indexed [y, x].

    ``xy`` (..., 2) in m holds every position to count; a position outside the box counts in
    the nearest edge bin, so the image sums to the number of positions.
    """
    flat = xy.reshape(-1, 2)
    width = np.maximum(hi - lo, 1e-9) / bins
    cell = ((flat - lo) / width).astype(np.int64)
    np.clip(cell, 0, bins - 1, out=cell)
    counts = np.bincount(cell[:, 1] * bins + cell[:, 0], minlength=bins * bins)
    return counts.reshape(bins, bins)


def count_text(n: int) -> str:
    """1000000 -> '1 000 000' (thin groups of three, as the docs write large counts)."""
    return f"{n:,}".replace(",", " ")


def sample_note(n: int, shown: int, what: str = "trajectories") -> str:
    """The caption of a sampled figure, e.g. 'trajectories of 500 of 1 000 000 drones;
    density of all'; empty when every drone is drawn."""
    if shown >= n:
        return ""
    return f"{what} of {count_text(shown)} of {count_text(n)} drones; density of all"
