"""Did the flock hold together? The status that every experiment reads before it counts a run.

A run is evidence for or against a claim about a flock (its arrival time, its tracking error)
only if there was a flock. Each run gets one status, the first that applies:

- ``collapsed``: at least one collision event per drone (``collision_events_total >= N``): the
  formation broke down into repeated contacts (an Olfati-Saber lattice far past its delay
  margin reaches 10^4-10^5 events);
- ``fragmented``: more than 1.5 clusters on average over the steady window (the flock split;
  clusters are the connected components of the graph of pairs within the communication range);
- ``deaf``: fewer than 20 % of the in-range links delivered (``link_success < 0.2``): the
  drones flew nearly blind, whatever the geometry says;
- ``collisions``: some collision events, fewer than one per drone: a flock, with contacts that
  the finding must report;
- ``ok``: none of these.

Only ``ok`` and ``collisions`` runs count as a flock (``is_flock``). The thresholds are choices,
stated here and in docs/model.md (section 11), not results.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import pandas as pd

COLLAPSE_EVENTS_PER_DRONE = 1.0
FRAGMENT_CLUSTERS = 1.5
DEAF_LINK_SUCCESS = 0.2
STATUSES = ("ok", "collisions", "deaf", "fragmented", "collapsed")
FLOCK = ("ok", "collisions")


def run_status(row: Mapping, n: int) -> str:
    """The status of one run from its summary metrics (``row``) and its number of drones.

    ``row`` must hold ``collision_events_total`` (or ``collision_events``) and ``n_clusters``;
    ``link_success`` is optional (without it no run is called deaf).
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
    if events >= COLLAPSE_EVENTS_PER_DRONE * n:
        return "collapsed"
    if math.isfinite(clusters) and clusters > FRAGMENT_CLUSTERS:
        return "fragmented"
    if math.isfinite(links) and links < DEAF_LINK_SUCCESS:
        return "deaf"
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
