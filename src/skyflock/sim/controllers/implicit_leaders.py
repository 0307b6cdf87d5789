"""Multiple implicit leaders (Su, Wang and Lin 2009), the comparison scheme of the paper's
Fig. 4, as an acceleration kernel.

u_i = (Olfati-Saber alpha-lattice + consensus)_i + [i informed] w_track f_gamma(q_i, p_i; q_r,g)

Each agent's parameter row is the Olfati-Saber vector followed by [informed, x_r, y_r, z_r,
vx_r, vy_r, vz_r]: the roles live only in the agents' own parameters, never in the
messages. Without ``leader_targets`` the informed agents track the mission's target (static
or moving), read from the mission array.
"""

from __future__ import annotations

import numpy as np

from skyflock import rng
from skyflock.config.controllers import ImplicitLeaders
from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.sim.controllers.base import TARGET
from skyflock.sim.controllers.olfati_saber import SIZE, W_TRACK, lattice, navigation, obstacles
from skyflock.sim.controllers.olfati_saber import pack as pack_lattice

INFORMED = SIZE  # index of the role flag; a static target follows it (position, velocity)
USE_MISSION = 2.0  # role flag value: informed, tracking the mission's (possibly moving) target


def informed_agents(sc: Scenario) -> np.ndarray:
    """Indices of the informed agents (sorted)."""
    c = sc.controller
    return rng.pick_agents(sc.run.seed, sc.swarm.count, c.informed_fraction, c.informed_count,
                           c.selection)  # fmt: skip


def pack_agents(sc: Scenario) -> np.ndarray:
    """(N, SIZE + 7) rows: lattice parameters, then [role, target x, y, z, vx, vy, vz].

    role 0: uninformed; 1: informed with its group's static target; 2: informed, tracking
    the mission's target.
    """
    cfg: ImplicitLeaders = sc.controller
    n = sc.swarm.count
    rows = np.zeros((n, INFORMED + 7))
    rows[:, :INFORMED] = pack_lattice(cfg)
    targets = cfg.leader_targets
    for k, agent in enumerate(informed_agents(sc)):
        if not targets:
            rows[agent, INFORMED] = USE_MISSION
            continue
        point = targets[k % len(targets)]
        rows[agent, INFORMED] = 1.0
        rows[agent, INFORMED + 1 : INFORMED + 1 + len(point)] = point
    return rows


def pack(cfg: ImplicitLeaders) -> np.ndarray:
    """A row for an uninformed agent (roles need the scenario: see ``pack_agents``)."""
    return np.concatenate([pack_lattice(cfg), np.zeros(7)])


@kernel(inline="always")
def acceleration(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Control input u (D,) in m/s^2 of one agent; see the module docstring."""
    lattice(own_pos, own_vel, nb_pos, nb_vel, prm, out)
    obstacles(own_pos, own_vel, prm, arena, out)
    if prm[W_TRACK] > 0.0:
        if prm[INFORMED] == 1.0:
            navigation(own_pos, own_vel, prm[INFORMED + 1 :], prm, out)
        elif prm[INFORMED] == USE_MISSION and mission[0] == TARGET:
            navigation(own_pos, own_vel, mission[3:], prm, out)


Params = ImplicitLeaders
kernel = acceleration
