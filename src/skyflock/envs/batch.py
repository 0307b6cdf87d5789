"""``BatchedSwarms``: B independent swarms of one scenario, stepped together.

Swarm b runs with run.seed = the b-th child of ``numpy.random.SeedSequence(root_seed)``
(its first 32-bit word), so one root seed fixes the whole batch and swarm b is the plain
run of that seed. The batch is split into ``threads`` contiguous blocks, and each block is
stepped by one compiled call (``_batch_step``: the swarms' ``envs.core`` step in a loop;
it releases the GIL, so the blocks run in parallel). Scenarios with link models (a
neighbour table that may have to grow) step swarm by swarm instead.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np
from numba import typed

from skyflock.config.schema import Scenario
from skyflock.envs.core import Swarm, _step_function, as_command, hold, with_seed
from skyflock.envs.rewards import RewardWeights, combine, reward_weights, terms
from skyflock.geometry.jit import kernel as compiled
from skyflock.sim.run import default_threads


def batch_seeds(root_seed: int, batch: int) -> list[int]:
    """The run seeds of B swarms from one root seed (SeedSequence children)."""
    kids = np.random.SeedSequence(root_seed).spawn(batch)
    return [int(kid.generate_state(1, np.uint32)[0]) for kid in kids]


@cache
def _batch_step():
    step = _step_function()

    @compiled(nogil=True)
    def batch_step(models, states, lo, hi, k0, n_steps, params, arena, missions, noise, gps,
                   iis, jjs, accs, command, accel):  # fmt: skip
        """Swarms lo..hi-1 hold ``command[b]`` (``envs.core.hold``) for one refresh
        (``envs.core`` step, disk links only)."""
        for b in range(lo, hi):
            st = states[b]
            hold(st.command, st.active, params[b], command[b], models[b].core.tau, accel)
            ii, jj, _ = step(models[b], st, None, k0, n_steps, params[b], arena, missions[b],
                             noise[b], gps[b], iis[b], jjs[b], accs[b], False)  # fmt: skip
            iis[b] = ii
            jjs[b] = jj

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

    def reset(self) -> np.ndarray:
        """The observations at t = 0 (B, N, obs_size)."""
        obs = np.stack([sw.reset() for sw in self.swarms])
        sws = self.swarms
        self.compiled = all(sw.model.links is None for sw in sws)
        if self.compiled:  # the swarms' arrays become views of batch arrays
            self.params = np.stack([sw.params for sw in sws])
            self.missions = np.stack([sw.mission for sw in sws])
            self.accs = np.stack([sw.acc for sw in sws])
            self.actives = np.stack([sw.st.active for sw in sws])
            for b, sw in enumerate(sws):
                sw.params, sw.mission, sw.acc = self.params[b], self.missions[b], self.accs[b]
                sw.st = sw.st._replace(active=self.actives[b])
            self.models = typed.List([sw.model for sw in sws])
            self.states = typed.List([sw.st for sw in sws])
            self.iis = typed.List([sw.ii for sw in sws])
            self.jjs = typed.List([sw.jj for sw in sws])
            n, dim, r = (*sws[0].st.pos.shape, sws[0].refresh_steps)
            rows = r if sws[0].model.core.outer_gain > 0 else 0
            self.noise = np.empty((len(sws), rows, n, dim))
            self.gps = np.empty((len(sws), 1, 2, n, dim))
        return obs

    def step(self, command: np.ndarray) -> np.ndarray:
        """Hold ``command`` (B, N, D) for one refresh period; the next observations."""
        if not self.compiled:  # swarm by swarm (a neighbour table may grow)

            def swarms(lo, hi):
                return [self.swarms[b].step(command[b]) for b in range(lo, hi)]

            return np.stack([obs for block in self._run(swarms) for obs in block])
        sws = self.swarms
        cmd = as_command(command, (len(sws), *sws[0].st.command.shape), sws[0].accel)
        step, k, r, accel = _batch_step(), sws[0].k, sws[0].refresh_steps, sws[0].accel

        def block(lo, hi):
            for b in range(lo, hi):  # the same streams, in the same order, as Swarm.step
                sws[b].noise_gen.standard_normal(out=self.noise[b])
                sws[b].gps_gen.standard_normal(out=self.gps[b])
            step(self.models, self.states, lo, hi, k, r, self.params, sws[0].arena,
                 self.missions, self.noise, self.gps, self.iis, self.jjs, self.accs, cmd,
                 accel)  # fmt: skip

        self._run(block)
        for sw in sws:  # (their ii, jj live in self.iis, self.jjs)
            sw.k += r
        return np.where(self.actives[:, :, None], self.params[:, :, 1:], 0.0)

    @property
    def active(self) -> np.ndarray:
        """(B, N) which drones fly."""
        return self.actives.copy() if self.compiled else np.stack(
            [sw.st.active for sw in self.swarms])  # fmt: skip

    @property
    def done(self) -> bool:
        return self.swarms[0].done

    def rewards(self) -> np.ndarray:
        """(B, N) the drones' rewards now (``envs.rewards``)."""
        out = []
        for sw in self.swarms:
            st = sw.st
            parts = terms(sw.sc, st.pos, st.vel, st.active, sw.mission, sw.arena,
                          self.weights.v_flock)  # fmt: skip
            out.append(combine(self.weights, parts, st.active))
        return np.stack(out)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
