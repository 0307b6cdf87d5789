"""``BatchedSwarms``: B independent swarms of one scenario, stepped together.

Swarm b runs with run.seed = the b-th child of ``numpy.random.SeedSequence(root_seed)``
(its first 32-bit word), so one root seed fixes the whole batch and swarm b is the plain
run of that seed. The batch is split into ``threads`` contiguous blocks, and each block is
stepped by one compiled call (``_batch_step``: the swarms' ``sim.loop.advance`` in a loop,
as ``envs.core.Swarm.step`` steps one; it releases the GIL, so the blocks run in parallel).
Scenarios with link models (a neighbour table that may have to grow) step swarm by swarm.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np
from numba import typed

from skyflock.config.schema import Scenario
from skyflock.envs.core import Swarm, as_command, hold, observer_controller, with_seed
from skyflock.envs.rewards import (
    TERMS,
    RewardWeights,
    batch_rewards,
    combine,
    product,
    reward_weights,
    terms,
    weight_vector,
)
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel as compiled
from skyflock.sim.loop import STATUS_AT, STATUS_SIZE, STATUS_STOP
from skyflock.sim.run import default_threads


def batch_seeds(root_seed: int, batch: int) -> list[int]:
    """The run seeds of B swarms from one root seed (SeedSequence children)."""
    kids = np.random.SeedSequence(root_seed).spawn(batch)
    return [int(kid.generate_state(1, np.uint32)[0]) for kid in kids]


@cache
def _batch_step():
    advance = observer_controller().advance

    @compiled(nogil=True)
    def batch_step(models, states, lo, hi, ks, n_steps, params, arena, missions, noise, gps,
                   iis, jjs, accs, statuses, command, accel, skip):  # fmt: skip
        """Swarms lo..hi-1, at steps ks[b], hold ``command[b]`` (``envs.core.hold``) for one
        refresh (``loop.advance`` with ``finish``, as ``Swarm.step``; disk links only); ks
        advances by n_steps. Swarms with skip[b] are left alone; a swarm whose state turned
        non-finite stops with the reason in statuses[b] (``loop.STATUS_*``)."""
        for b in range(lo, hi):
            if skip[b]:
                continue
            st, status = states[b], statuses[b]
            hold(st.command, st.active, params[b], command[b], models[b].core.tau, accel)
            status[:] = 0
            ii, jj = advance(models[b], st, None, ks[b], n_steps, params[b], arena, missions[b],
                             noise[b], gps[b], iis[b], jjs[b], accs[b], status, True, True,
                             None)  # fmt: skip
            iis[b] = ii
            jjs[b] = jj
            if status[0] == 0:
                ks[b] += n_steps

    return batch_step


class BatchedSwarms:
    """B swarms of ``sc``: ``reset()`` -> (B, N, obs_size), ``step(command (B, N, D))`` ->
    (B, N, obs_size); ``rewards()`` -> (B, N); ``active`` (B, N); ``done``."""

    def __init__(self, sc: Scenario, batch: int, root_seed: int = 0, neighbours: int = 8,
                 accel: bool = False, reward: RewardWeights | dict | None = None,
                 threads: int | None = None):  # fmt: skip
        self.seeds = batch_seeds(root_seed, batch)
        self.swarms = [Swarm(with_seed(sc, s), neighbours, accel) for s in self.seeds]
        self.weights = reward_weights(reward, sc)
        self.threads = max(1, min(threads or default_threads(), batch))
        bounds = np.linspace(0, batch, self.threads + 1).astype(int)
        self.blocks = list(itertools.pairwise(bounds))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def _run(self, fn):
        """fn(lo, hi) on every block (threads when more than one)."""
        if self._pool is None:
            return [fn(lo, hi) for lo, hi in self.blocks]
        return list(self._pool.map(lambda block: fn(*block), self.blocks))

    def reset(self, seeds: list[int] | None = None) -> np.ndarray:
        """The observations at t = 0 (B, N, obs_size); ``seeds``: new run seeds, one per
        swarm (default: the last ones)."""
        if seeds is not None:
            self.seeds = [int(s) for s in seeds]
        obs = np.stack([sw.reset(s) for sw, s in zip(self.swarms, self.seeds, strict=True)])
        sws = self.swarms
        self.compiled = all(sw.model.links is None for sw in sws)
        if self.compiled:  # the swarms' arrays become views of batch arrays
            self.params = np.stack([sw.params for sw in sws])
            self.missions = np.stack([sw.mission for sw in sws])
            self.accs = np.stack([sw.acc for sw in sws])
            self.actives = np.stack([sw.st.active for sw in sws])
            self.ks = np.zeros(len(sws), dtype=np.int64)
            self.statuses = np.zeros((len(sws), STATUS_SIZE), dtype=np.int64)
            self.models = typed.List([sw.model for sw in sws])
            self.states = typed.List([sw.st for sw in sws])
            self.iis = typed.List([sw.ii for sw in sws])
            self.jjs = typed.List([sw.jj for sw in sws])
            for b in range(len(sws)):
                self._link(b)
            n, dim, r = (*sws[0].st.pos.shape, sws[0].refresh_steps)
            rows = r if sws[0].model.core.outer_gain > 0 else 0
            self.noise = np.empty((len(sws), rows, n, dim))
            self.gps = np.empty((len(sws), 1, 2, n, dim))
        return obs

    def reset_swarms(self, indices, seeds) -> np.ndarray:
        """Swarms ``indices`` start again at t = 0 with run seeds ``seeds`` while the others
        go on; their observations (len(indices), N, obs_size)."""
        out = []
        for b, seed in zip(indices, seeds, strict=True):
            sw = self.swarms[b]
            out.append(sw.reset(int(seed)))
            self.seeds[b] = int(seed)
            if self.compiled:
                self.params[b], self.missions[b], self.accs[b] = sw.params, sw.mission, sw.acc
                self.actives[b] = sw.st.active
                self.ks[b] = 0
                self._link(b)
        return np.stack(out) if out else np.zeros((0, *self.swarms[0].params[:, 1:].shape))

    def _link(self, b: int) -> None:
        """Swarm b's arrays become views of the batch arrays (and enter the typed lists)."""
        sw = self.swarms[b]
        sw.params, sw.mission, sw.acc = self.params[b], self.missions[b], self.accs[b]
        sw.loop.params = sw.params
        sw.st = sw.st._replace(active=self.actives[b])
        self.models[b], self.states[b] = sw.model, sw.st
        self.iis[b], self.jjs[b] = sw.ii, sw.jj

    def step(self, command: np.ndarray, skip=None) -> np.ndarray:
        """Hold ``command`` (B, N, D) for one refresh period; the next observations.
        ``skip`` (B,) bool: swarms left as they are (no step, no noise drawn; their rows of
        the result are their current observations)."""
        sws = self.swarms
        skip = np.zeros(len(sws), bool) if skip is None else np.asarray(skip, dtype=bool)
        over = [b for b in np.flatnonzero(~skip) if sws[b].done]
        if over:
            raise ConfigError("step", f"swarm {over[0]} at run.duration", "reset it first")
        cmd = as_command(command, (len(sws), *sws[0].st.command.shape), sws[0].accel)
        if not self.compiled:  # swarm by swarm (a neighbour table may grow)

            def swarms(lo, hi):
                return [sws[b].observations() if skip[b] else sws[b].step(cmd[b])
                        for b in range(lo, hi)]  # fmt: skip

            return np.stack([obs for block in self._run(swarms) for obs in block])
        step, r, accel = _batch_step(), sws[0].refresh_steps, sws[0].accel

        def block(lo, hi):
            for b in range(lo, hi):  # the same streams, in the same order, as Swarm.step
                if not skip[b]:
                    sws[b].noise_gen.standard_normal(out=self.noise[b])
                    sws[b].gps_gen.standard_normal(out=self.gps[b])
            step(self.models, self.states, lo, hi, self.ks, r, self.params, sws[0].arena,
                 self.missions, self.noise, self.gps, self.iis, self.jjs, self.accs,
                 self.statuses, cmd, accel, skip)  # fmt: skip

        self._run(block)
        stopped = np.flatnonzero(self.statuses[:, STATUS_STOP])
        if stopped.size:  # a non-finite state: the same RunError as Swarm.step gives
            b = int(stopped[0])
            sws[b].loop.status[:] = self.statuses[b]
            raise sws[b].loop.failure(int(self.ks[b] + self.statuses[b, STATUS_AT]))
        for sw, k in zip(sws, self.ks.tolist(), strict=True):  # (ii, jj: in self.iis, jjs)
            sw.k = k
        return np.where(self.actives[:, :, None], self.params[:, :, 1:], 0.0)

    @property
    def active(self) -> np.ndarray:
        """(B, N) which drones fly."""
        return self.actives.copy() if self.compiled else np.stack(
            [sw.st.active for sw in self.swarms])  # fmt: skip

    @property
    def done(self) -> bool:
        """Every swarm's run duration is over."""
        return all(sw.done for sw in self.swarms)

    @property
    def dones(self) -> np.ndarray:
        """(B,) which swarms' run durations are over."""
        return np.array([sw.done for sw in self.swarms])

    def rewards(self) -> np.ndarray:
        """(B, N) the drones' rewards now (``envs.rewards``), the swarms on the threads;
        ``terms`` (B, 7, N): their terms in ``envs.rewards.TERMS`` order."""
        sws, wt = self.swarms, self.weights
        n = sws[0].st.pos.shape[0]
        self.terms, out = np.empty((len(sws), len(TERMS), n)), np.empty((len(sws), n))
        if not self.compiled:
            for b, sw in enumerate(sws):
                st = sw.st
                parts = terms(sw.sc, st.pos, st.vel, st.active, sw.mission, sw.arena,
                              wt.preferred_speed)  # fmt: skip
                self.terms[b] = np.stack([parts[name] for name in TERMS])
                out[b] = combine(wt, parts, st.active)
            return out
        sc, w = sws[0].sc, weight_vector(wt)

        def block(lo, hi):
            batch_rewards(self.states, self.missions, lo, hi, sws[0].arena, sc.arena.period,
                          sc.comms.range, sc.vehicle.collision_distance, wt.preferred_speed,
                          sc.arena.size, w, wt.shared, product(wt), self.terms,
                          out)  # fmt: skip

        self._run(block)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
