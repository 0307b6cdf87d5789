"""Centre estimates of a swarm: the geometric median, the point that minimises the summed
distance to the agents (the centroid, the paper's Eq. 6 least-squares point, is the mean). The
``centroid`` experiment compares the two under GPS noise and outliers.
"""

from __future__ import annotations

import numpy as np


def geometric_median(points: np.ndarray, tol: float = 1e-7, iterations: int = 500) -> np.ndarray:
    """Weiszfeld's iteration for argmin_y sum_i |x_i - y| (points (N, D), in m)."""
    y = points.mean(axis=0)
    for _ in range(iterations):
        dist = np.linalg.norm(points - y, axis=1)
        if np.any(dist < 1e-12):  # on a data point: stop there
            return y
        weights = 1.0 / dist
        nxt = (points * weights[:, None]).sum(axis=0) / weights.sum()
        if np.linalg.norm(nxt - y) < tol:
            return nxt
        y = nxt
    return y
