"""Did the flock hold together, and did it track? The status that every experiment reads
before it counts a run.

A run is evidence for or against a claim about a flock (its arrival time, its tracking error)
only if there was a flock. Each run gets one status, the first that applies (E = collision
events over the run, N drones):

- ``collapsed``: E >= N, at least one collision event per drone: the formation broke down into
  repeated contacts (an Olfati-Saber lattice far past its delay margin reaches 10^4-10^5);
- ``colliding``: E >= 0.1 N, one event per ten drones or more: too many contacts to call the
  run a flock, though it did not collapse;
- ``fragmented``: more than 1.5 clusters on average over the steady window (the flock split;
  clusters are the connected components of the graph of pairs within the communication range);
- ``deaf``: fewer than 20 % of the in-range links delivered (``link_success < 0.2``): the
  drones flew nearly blind, whatever the geometry says;
- ``lost`` (tracking runs, those that report ``off_target_share``): the centroid was farther
  than R + d from the target at every record of the steady window: a flock that does not track;
- ``collisions``: 0 < E < 0.1 N: a flock, with contacts that the finding must report;
- ``ok``: none of these.

Only ``ok`` and ``collisions`` runs count as a flock (``is_flock``). The thresholds are choices,
stated here and in docs/model.md (section 11), not results.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import pandas as pd

COLLAPSE_EVENTS_PER_DRONE = 1.0
COLLIDING_EVENTS_PER_DRONE = 0.1
FRAGMENT_CLUSTERS = 1.5
DEAF_LINK_SUCCESS = 0.2
LOST_OFF_TARGET = 1.0  # share of the steady window off target
STATUSES = ("ok", "collisions", "lost", "deaf", "fragmented", "colliding", "collapsed")
FLOCK = ("ok", "collisions")


def run_status(row: Mapping, n: int) -> str:
    """The status of one run from its summary metrics (``row``) and its number of drones.

    ``row`` must hold ``collision_events_total`` (or ``collision_events``) and ``n_clusters``;
    ``link_success`` and ``off_target_share`` are optional (without them no run is called
    deaf, or lost).
    """
    key = "collision_events_total" if "collision_events_total" in row else "collision_events"
    if key not in row or "n_clusters" not in row:
        raise KeyError(
            "run_status needs collision_events_total (or collision_events) and "
            f"n_clusters; got {sorted(row.keys())}"
        )
    events = float(row[key])
    clusters = float(row["n_clusters"])
    links = float(row.get("link_success", float("nan")))
    off = float(row.get("off_target_share", float("nan")))
    if events >= COLLAPSE_EVENTS_PER_DRONE * n:
        return "collapsed"
    if events >= COLLIDING_EVENTS_PER_DRONE * n:
        return "colliding"
    if math.isfinite(clusters) and clusters > FRAGMENT_CLUSTERS:
        return "fragmented"
    if math.isfinite(links) and links < DEAF_LINK_SUCCESS:
        return "deaf"
    if math.isfinite(off) and off >= LOST_OFF_TARGET:
        return "lost"
    if events > 0:
        return "collisions"
    return "ok"


def add_status(table: pd.DataFrame, n: pd.Series | int) -> pd.DataFrame:
    """``table`` (one row per run, summary columns) with a ``status`` column."""
    counts = n if isinstance(n, pd.Series) else pd.Series(n, index=table.index)
    status = [run_status(row, int(counts[k])) for k, row in table.iterrows()]
    return table.assign(status=status)


def is_flock(status: pd.Series) -> pd.Series:
    """True where a run's status lets it count as a flock."""
    return status.isin(FLOCK)


def tally(status: pd.Series) -> str:
    """'12 ok, 3 collapsed' in the order of ``STATUSES`` (only those that occur)."""
    counts = status.value_counts()
    return ", ".join(f"{int(counts[s])} {s}" for s in STATUSES if s in counts)


def is_intact(status: pd.Series) -> pd.Series:
    """True where the formation held (not collapsed, colliding or fragmented), whether or not
    it heard its neighbours or tracked its target: the flock-integrity criterion of fig4."""
    return ~status.isin(("collapsed", "colliding", "fragmented"))
