"""One swarm stepped a sensor refresh at a time, on the simulator's own time loop.

``Swarm`` holds what ``sim.run.snapshots`` carries (state, link state, collision list,
mission) and draws its noise from the same named streams in the same order, so a swarm
whose actions are the commands a controller computes from its observations reproduces
``sim.run.run`` bit for bit. A step is ``sim.loop.Loop.steps`` with ``finish``: the motion
of the refresh just done, the steps up to the next refresh, and stages 1-5 of that refresh
with the observer controller (``envs.observer``), whose "command" is the observation.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.envs import observer
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel as compiled
from skyflock.record.recording import ACC_SIZE
from skyflock.sim import step
from skyflock.sim.collisions import collision_candidates
from skyflock.sim.comms import new_link_state
from skyflock.sim.controllers import registry
from skyflock.sim.controllers.policy import obs_size
from skyflock.sim.init import arena_array, initial_state, mission_array
from skyflock.sim.loop import Loop
from skyflock.sim.mission import track_target


def as_command(command, shape: tuple, accel: bool) -> np.ndarray:
    """``command`` as a contiguous float64 array of ``shape``, finite; else a ConfigError."""
    cmd = np.ascontiguousarray(command, dtype=np.float64)
    if cmd.shape != tuple(shape) or not np.isfinite(cmd).all():
        unit = "m/s^2" if accel else "m/s"
        got = f"shape {cmd.shape}" if cmd.shape != tuple(shape) else "non-finite values"
        raise ConfigError("command", got, f"finite values in {unit}, shape {tuple(shape)}")
    return cmd


@compiled(nogil=True)
def hold(held, active, params, cmd, tau, accel):
    """held (N, D) := cmd (N, D) for the flying drones (``accel``: v_meas + tau cmd, v_meas
    being the observed own velocity in the observer's rows ``params``)."""
    dim = held.shape[1]
    for i in range(held.shape[0]):
        if active[i]:
            for a in range(dim):
                u = cmd[i, a]
                held[i, a] = params[i, 1 + dim + a] + tau * u if accel else u


@cache
def observer_controller():
    """The observer's registry entry (its compiled time loop: ``advance``)."""
    return registry.register(observer)


def with_seed(sc: Scenario, seed: int) -> Scenario:
    """The scenario with run.seed = seed."""
    return sc.model_copy(update={"run": sc.run.model_copy(update={"seed": int(seed)})})


class Swarm:
    """One swarm of ``sc``: ``reset()`` and ``step(command)`` return the observations
    (N, obs_size(K, D)); see ``skyflock.sim.controllers.policy`` for their layout.

    ``command`` (N, D): desired velocities in m/s (``accel``: accelerations in m/s^2,
    applied as v_d = v_meas + tau u, as the simulator does), held for one refresh period;
    rows of inactive drones are ignored.
    """

    def __init__(self, sc: Scenario, neighbours: int = 8, accel: bool = False):
        self.sc, self.neighbours, self.accel = sc, neighbours, accel
        self.dim = sc.run.dims
        self.obs_size = obs_size(neighbours, self.dim)

    def reset(self, seed: int | None = None) -> np.ndarray:
        """The observations at t = 0 (a new seed: ``run.seed`` = seed)."""
        if seed is not None:
            self.sc = with_seed(self.sc, seed)
        sc = self.sc
        self.model = model = step.build_model(sc)
        self.st = st = initial_state(sc, model)
        self.mission = mission_array(sc)
        if model.target.times.shape[0] > 0:
            track_target(model.target, self.mission, 0)
        self.arena = arena_array(sc)
        self.ii, self.jj = collision_candidates(model.collisions, st)
        self.link_state = new_link_state(model.links, st.pos.shape[0])
        self.params = observer.rows(self.neighbours, self.dim, st.pos.shape[0])
        self.acc = np.zeros(ACC_SIZE, dtype=np.int64)
        self.loop = Loop(observer_controller(), model, self.params, self.arena)
        self.noise_gen = rng.stream(sc.run.seed, "outer_noise")
        self.gps_gen = rng.stream(sc.run.seed, "gps", 1)
        self.k = 0
        self.refresh_steps, self.steps = model.core.refresh_steps, sc.steps
        self._noise = self._gps = None
        self._advance(0)
        return self.observations()

    def observations(self) -> np.ndarray:
        """(N, obs_size) of the last refresh (rows of inactive drones: zeros)."""
        obs = self.params[:, 1:]
        obs[~self.st.active] = 0.0
        return obs

    def step(self, command: np.ndarray) -> np.ndarray:
        """Hold ``command`` (N, D) for one refresh period; the next observations."""
        if self.done:
            raise ConfigError("step", f"t = {self.sc.run.duration} s (run.duration)",
                              "reset first")  # fmt: skip
        self.set_command(command)
        self._advance(self.refresh_steps)
        self.k += self.refresh_steps
        return self.observations()

    def set_command(self, command: np.ndarray) -> None:
        """The held command of the flying drones from an action (N, D)."""
        cmd = as_command(command, self.st.command.shape, self.accel)
        hold(self.st.command, self.st.active, self.params, cmd, self.model.core.tau, self.accel)

    @property
    def done(self) -> bool:
        """The run's duration is over."""
        return self.k >= self.steps

    def _advance(self, n_steps: int) -> None:
        n = self.st.pos.shape[0]
        rows = n_steps if self.model.core.outer_gain > 0 else 0
        if self._noise is None or self._noise.shape[0] != rows:  # buffers, reused
            self._noise, self._gps = np.empty((rows, n, self.dim)), np.empty((1, 2, n, self.dim))
        noise, gps = self._noise, self._gps
        self.noise_gen.standard_normal(out=noise)
        self.gps_gen.standard_normal(out=gps)
        self.ii, self.jj, self.link_state = self.loop.steps(
            self.st, self.link_state, self.k, n_steps, self.mission, noise, gps, self.ii, self.jj,
            self.acc, finish=True, sensed=n_steps > 0)  # fmt: skip
