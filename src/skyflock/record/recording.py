"""What a run records: ``Recording``, snapshots every record interval, and the layout of the
kernel counters summed between two records.

The simulator (``skyflock.sim``) fills a Recording and its kernels add to the counters by
these indices; ``skyflock.record.trajectory`` turns it into a Dataset. Both take the layout
from here, so reading or writing a trajectory never loads the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyflock.config import Scenario

# accumulator slots filled by the kernels between two recordings: pairs within range and
# links heard (per refresh, summed), refreshes, colliding pair-steps and contact events,
# neighbours in the views (fresh and held) and the summed age of their data (in steps)
ACC_PAIRS_IN_RANGE, ACC_LINKS_OK, ACC_REFRESHES, ACC_COLL_STEPS, ACC_COLL_EVENTS = range(5)
ACC_VIEW_SIZE, ACC_VIEW_AGE_STEPS = 5, 6
ACC_SIZE = 7

# why a drone left the flock (a run's ``off_cause`` per drone): the simulator writes these
# codes, and reading a run (metrics, the viewer) takes them from here, without the engine
FLYING, BATTERY, CRASH = 0, 1, 2


@dataclass
class Recording:
    """Snapshots every record interval. T records, N agents, D axes.

    ``counters[t]`` holds the kernel accumulators (see ``ACC_*``) summed over the
    interval that ends at ``times[t]`` (zeros at t = 0).
    """

    scenario: Scenario
    times: np.ndarray  # (T,) s
    pos: np.ndarray  # (T, N, D) m
    vel: np.ndarray  # (T, N, D) m/s
    active: np.ndarray  # (T, N) bool
    counters: np.ndarray  # (T, ACC_SIZE) int64
    model: tuple  # the run's skyflock.sim.state.Model
    final: tuple  # its skyflock.sim.step.State at the end (off_time, off_cause are read)
    target: np.ndarray | None = None  # (T, D) m, the target's position at each record
    battery: np.ndarray | None = None  # (T, N) J, energy left (with a power model)
    estimate: np.ndarray | None = None  # (T, N, D + 1) fault estimates (with an estimator)
    recorded: int = 1  # records filled so far; all of them unless interrupted
    links_heard: np.ndarray | None = None  # (T, N) int32 senders heard at the last refresh
    links_from: list | None = None  # T int32 arrays: who, receiver after receiver (record.links)
    stopped: str = ""  # why the run stopped early (errors.RunError), "" if it did not
    controller: dict | None = None  # an outside controller's provenance (name, sha256, ...)

    @property
    def complete(self) -> bool:
        """True when every record of the run was made."""
        return self.recorded == self.times.shape[0]

    def filled(self) -> Recording:
        """This recording cut to the records actually made."""
        r = self.recorded
        target = None if self.target is None else self.target[:r]
        battery = None if self.battery is None else self.battery[:r]
        estimate = None if self.estimate is None else self.estimate[:r]
        heard = None if self.links_heard is None else self.links_heard[:r]
        who = None if self.links_from is None else self.links_from[:r]
        return Recording(self.scenario, self.times[:r], self.pos[:r], self.vel[:r],
                         self.active[:r], self.counters[:r], self.model, self.final, target,
                         battery, estimate, r, heard, who, self.stopped,
                         self.controller)  # fmt: skip
