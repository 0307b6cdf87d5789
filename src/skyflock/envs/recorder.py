"""Episodes written as run folders that ``skyflock view``, ``animate`` and ``plot`` read.

An episode of one swarm is recorded at every env step (one record per sensor refresh: the
folder's scenario has run.record_interval = sensing.refresh_period) and written when it
ends (or at ``close()`` / the next reset, then with ``complete = 0``) as FOLDER/trajectory.nc
with the per-time metrics, metrics.json (the summary ``skyflock run`` prints) and
overview.png. A path holding ``{episode}`` records every episode (``path.format(episode=n)``,
n = 0, 1, ...); any other path records the next episode only.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from skyflock.record.recording import ACC_SIZE


class Recorder:
    """Records the episodes of swarm ``swarm`` of an environment into ``path``."""

    def __init__(self, path: str | Path, swarm: int = 0):
        self.pattern, self.swarm = str(path), swarm
        self.every = "{episode}" in self.pattern
        self.episode, self.rec, self.done = 0, None, False

    def start(self, sw) -> None:
        """A new episode of the ``envs.core.Swarm`` ``sw`` (just reset)."""
        from skyflock.sim.run import new_recording

        if self.rec is not None:
            self.write()
        if self.done:
            return
        sc = sw.sc
        sc = sc.model_copy(update={"run": sc.run.model_copy(
            update={"record_interval": sc.sensing.refresh_period})})  # fmt: skip
        count = sw.steps // sw.refresh_steps + 1
        self.rec = new_recording(sc, sw.model, 0, count)
        self.acc = np.zeros(ACC_SIZE, dtype=np.int64)
        self.add(sw)

    def add(self, sw) -> None:
        """The swarm's state after a step (or at the reset)."""
        rec = self.rec
        if rec is None or rec.recorded >= rec.times.shape[0]:
            return
        row = rec.recorded
        st = sw.st
        rec.pos[row], rec.vel[row], rec.active[row] = st.pos, st.vel, st.active
        acc = np.asarray(sw.acc, dtype=np.int64)
        rec.counters[row] = acc - self.acc if row else 0
        self.acc = acc.copy()
        if rec.battery is not None:
            rec.battery[row] = st.battery
        if rec.estimate is not None:
            rec.estimate[row] = st.est
        rec.final = st
        rec.recorded = row + 1
        if rec.recorded == rec.times.shape[0] or not st.active.any():
            self.write()

    def write(self) -> Path | None:
        """Write the episode recorded so far (nothing if none)."""
        from skyflock.metrics import add_time_series, summary
        from skyflock.record import save_trajectory, to_trajectory
        from skyflock.record.atomic import write_atomic
        from skyflock.viz.overview import overview

        rec, self.rec = self.rec, None
        if rec is None or rec.recorded < 2:
            return None
        rec.final = rec.final._replace(off_time=np.array(rec.final.off_time),
                                       off_cause=np.array(rec.final.off_cause))  # fmt: skip
        folder = Path(self.pattern.format(episode=self.episode) if self.every else self.pattern)
        folder.mkdir(parents=True, exist_ok=True)
        traj = add_time_series(to_trajectory(rec))
        save_trajectory(traj, folder / "trajectory.nc")
        record = {"summary": summary(traj), "seed": int(traj.attrs["seed"]),
                  "complete": bool(traj.attrs["complete"])}  # fmt: skip
        write_atomic(folder / "metrics.json", json.dumps(record, indent=2))
        overview(traj, folder / "overview.png")
        self.episode += 1
        self.done = not self.every
        self.written = folder
        return folder
