"""Vicsek et al. 1995 (Phys. Rev. Lett. 75:1226) in the realistic agent model.

theta_i = arg( v_i + sum_j v_j ) + xi_i,   xi_i uniform on [-eta/2, eta/2],   v_d = v0 (cos, sin)

The mean is over the received neighbours and the agent itself (headings as unit vectors).
In 3-D the noise turns the heading about the vertical axis and the vertical component of the
mean heading is kept (a documented simplification). The noise is a counter-based draw on
(stream "vicsek", refresh index, agent), independent of threads. The classic discrete model
is this kernel with ``run.mode = "classic"`` (velocity = command, no delay or noise sources)
in a periodic box; see docs/model.md section 9d.
"""

from __future__ import annotations

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario, Vicsek
from skyflock.sim import step
from skyflock.sim.controllers.base import REFRESH_INDEX, ControllerSpec, register
from skyflock.sim.jit import kernel
from skyflock.sim.rngkernel import hash_uniform

IDENT = 4
V0, ETA, KEY, AGENT = range(4)


def pack(cfg: Vicsek) -> np.ndarray:
    """A parameter row without identity (agent rows come from ``pack_agents``)."""
    return np.array([cfg.v0, cfg.eta, 0.0, 0.0], dtype=np.float64)


def pack_agents(sc: Scenario) -> np.ndarray:
    """(N, 4) rows [v0, eta, noise key, agent index]: each agent draws its own noise."""
    rows = np.tile(pack(sc.controller), (sc.swarm.count, 1))
    rows[:, KEY] = float(rng.stream_key(sc.run.seed, "vicsek") % (2**52))
    rows[:, AGENT] = np.arange(sc.swarm.count)
    return rows


@kernel
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, prm, arena, mission, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    dim = own_pos.shape[0]
    for k in range(dim):
        out[k] = 0.0
    for j in range(-1, nb_vel.shape[0]):
        v = own_vel if j < 0 else nb_vel[j]
        norm = 0.0
        for k in range(dim):
            norm += v[k] * v[k]
        norm = np.sqrt(norm)
        if norm > 1e-9:
            for k in range(dim):
                out[k] += v[k] / norm
    horizontal = np.sqrt(out[0] * out[0] + out[1] * out[1])
    total = 0.0
    for k in range(dim):
        total += out[k] * out[k]
    total = np.sqrt(total)
    if total <= 1e-12:
        return  # no heading to follow: hover
    u = hash_uniform(np.int64(prm[KEY]), np.int64(mission[REFRESH_INDEX]), np.int64(prm[AGENT]), 7)
    theta = np.arctan2(out[1], out[0]) + prm[ETA] * (u - 0.5)
    vertical = out[2] / total if dim == 3 else 0.0
    flat = horizontal / total
    out[0] = prm[V0] * flat * np.cos(theta)
    out[1] = prm[V0] * flat * np.sin(theta)
    if dim == 3:
        out[2] = prm[V0] * vertical


@kernel(nogil=True)
def advance(m, st, k0, n_steps, params, arena, mission, path_t, path_x, noise, gps, ii, jj, acc,
            used, sensed, wind, faults, estimating, power, links):  # fmt: skip
    """``step.advance`` compiled for this controller only (IDENT is a literal here)."""
    return step.advance(IDENT, m, st, k0, n_steps, params, arena, mission, path_t, path_x, noise,
                        gps, ii, jj, acc, used, sensed, wind, faults, estimating, power,
                        links)  # fmt: skip


@kernel(nogil=True)
def refresh(m, st, sent_pos, sent_vel, grid, first, last, index, params, arena, mission, cmd,
            links):  # fmt: skip
    """``step.refresh_agents`` compiled for this controller only."""
    return step.refresh_agents(IDENT, m, st, sent_pos, sent_vel, grid, first, last, index,
                               params, arena, mission, cmd, links)  # fmt: skip


SPEC = register(
    ControllerSpec(
        name="vicsek",
        ident=IDENT,
        output="velocity",
        pack=pack,
        kernel=desired_velocity,
        advance=advance,
        refresh=refresh,
        pack_agents=pack_agents,
    )
)
