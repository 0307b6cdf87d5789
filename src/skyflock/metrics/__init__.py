"""Metrics: pure functions of a trajectory."""

from skyflock.metrics.graph import components, graph_metrics
from skyflock.metrics.mission import (
    centroid_arrival,
    centroid_distance,
    path_length,
    time_to_target,
    tracking_error,
)
from skyflock.metrics.order import phi_coll, phi_corr, phi_vel, phi_wall
from skyflock.metrics.summary import add_time_series, fitness, steady_window, summary

__all__ = [
    "add_time_series",
    "centroid_arrival",
    "centroid_distance",
    "components",
    "fitness",
    "graph_metrics",
    "path_length",
    "phi_coll",
    "phi_corr",
    "phi_vel",
    "phi_wall",
    "steady_window",
    "summary",
    "time_to_target",
    "tracking_error",
]
