"""The links the link model delivered, read from the neighbour table at a record point.

A lossy link model with ``comms.max_age`` >= the refresh period keeps, per receiver, the
senders it heard and the refresh at which it last heard each (``sim.comms.LinkState``). The
entries stamped with the last refresh before a record are the links delivered then:
``run.record_links`` records their number per drone ("counts") and who ("lists"). Only
arrays are read here: nothing imports the simulator.
"""

from __future__ import annotations

import numpy as np


def last_refresh(step: int, refresh_steps: int) -> int:
    """Index of the last refresh made before step ``step`` (-1: none yet, at step 0)."""
    return (step - 1) // refresh_steps if step > 0 else -1


def heard(held_id, held_at, held_count, active, refresh: int):
    """(counts (N,) int32, senders (M,) int32): for each active receiver, the senders it
    heard at refresh ``refresh``, receiver after receiver in table order (an inactive
    receiver's table is stale: none)."""
    n, k = held_id.shape
    if refresh < 0 or k == 0:
        return np.zeros(n, np.int32), np.zeros(0, np.int32)
    mask = (np.arange(k)[None, :] < held_count[:, None]) & (held_at == refresh)
    mask &= np.asarray(active, bool)[:, None]
    return mask.sum(axis=1).astype(np.int32), held_id[mask].astype(np.int32)


def split(counts: np.ndarray, senders: np.ndarray) -> list[np.ndarray]:
    """The flat senders of several records (counts (T, N)) as one array per record."""
    ends = np.cumsum(counts.sum(axis=1))
    return np.split(senders, ends[:-1])
