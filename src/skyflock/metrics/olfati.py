"""Olfati-Saber 2006 metrics of a trajectory: lattice energy, velocity mismatch,
relative connectivity (IEEE TAC 51(3), Sec. VIII), computed from true positions and
velocities with the controller's own parameters.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from skyflock.config.controllers import ImplicitLeaders, OlfatiSaber
from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import pairs_within
from skyflock.metrics.graph import _snapshots
from skyflock.sim.controllers.implicit_leaders import informed_agents
from skyflock.sim.controllers.olfati_saber import action, pack
from skyflock.sim.mission import informed_flags

if TYPE_CHECKING:
    import xarray as xr

    from skyflock.config import Scenario
    from skyflock.record import Trajectory


def _checked(sc: Scenario) -> Scenario:
    if not isinstance(sc.controller, OlfatiSaber):  # implicit_leaders is one too
        raise ValueError(f"needs an Olfati-Saber lattice run, not {sc.controller.name!r}")
    return sc


def _params(traj: Trajectory):
    from skyflock.record import scenario_of

    sc = _checked(scenario_of(traj))
    return sc, pack(sc.controller)


def _over_time(traj: Trajectory, values: np.ndarray, **attrs) -> xr.DataArray:
    import xarray as xr

    return xr.DataArray(values, coords={"time": traj.time}, attrs=attrs)


def _tracking_agents(sc) -> np.ndarray:
    """(N,) bool: the agents whose gamma term pulls them to the mission's target."""
    if not isinstance(sc.controller, ImplicitLeaders):
        return informed_flags(sc)
    if sc.controller.leader_targets:
        raise ValueError("lattice_energy is defined for one target, not leader groups")
    flags = np.zeros(sc.swarm.count, dtype=np.bool_)
    flags[informed_agents(sc)] = True
    return flags


def pair_potential(prm: np.ndarray, samples: int = 20001):
    """psi_alpha(z) = integral of phi_alpha from d_alpha to z, tabulated on [0, r_alpha].

    Returns (z grid, psi values); psi is 0 at d_alpha and constant beyond r_alpha.
    """
    r_alpha, d_alpha = prm[5], prm[4]
    z = np.linspace(0.0, r_alpha, samples)
    phi = _actions(z, prm)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (phi[1:] + phi[:-1]) * np.diff(z))])
    return z, cum - np.interp(d_alpha, z, cum)


@kernel
def _actions(z, prm):
    """phi_alpha at every sigma-norm distance of z (K,)."""
    out = np.empty(z.shape[0])
    for k in range(z.shape[0]):
        out[k] = action(z[k], prm)
    return out


@kernel(nogil=True)
def _lattice_energies(pos, vel, active, reach, period, eps, grid, psi, target, knows, w_c1,
                      bounded, tracking):  # fmt: skip
    """H (T,) of records pos, vel (T, N, D), active (T, N); see ``lattice_energy``. The
    sums run in pair and agent order."""
    n_t, n, dim = pos.shape
    out = np.empty(n_t)
    for t in range(n_t):
        _, _, rr = pairs_within(pos[t], active[t], reach, period)
        m = 0
        potential = 0.0
        for p in range(rr.shape[0]):
            potential += np.interp((np.sqrt(1.0 + eps * rr[p] ** 2) - 1.0) / eps, grid, psi)
        kinetic, pull = 0.0, 0.0
        for i in range(n):
            if not active[t, i]:
                continue
            m += 1
            off2 = 0.0
            for a in range(dim):
                kinetic += vel[t, i, a] ** 2
                off2 += (pos[t, i, a] - target[a]) ** 2
            if tracking and knows[i]:
                pull += np.sqrt(1.0 + off2) - 1.0 if bounded else off2
        potential += (m * (m - 1) // 2 - rr.shape[0]) * psi[-1]
        energy = potential + 0.5 * kinetic
        if tracking:
            energy += w_c1 * pull if bounded else 0.5 * w_c1 * pull
        out[t] = energy
    return out


def lattice_energies(sc: Scenario, pos: np.ndarray, vel: np.ndarray,
                     active: np.ndarray) -> np.ndarray:  # fmt: skip
    """H (T,) in m^2/s^2 of records pos, vel (T, N, D) and active (T, N) of a run of ``sc``:
    see :func:`lattice_energy` (compiled, one pass over each record's pairs)."""
    prm = pack(_checked(sc).controller)
    grid, psi = pair_potential(prm)
    if sc.mission.kind not in ("none", "target"):
        raise ValueError("lattice_energy is defined for a static target (or none)")
    tracking = sc.mission.kind == "target" and sc.controller.tracking_weight > 0
    target = np.zeros(pos.shape[-1])
    if sc.mission.kind == "target":
        target[:] = sc.mission.target
    return _lattice_energies(np.ascontiguousarray(pos), np.ascontiguousarray(vel),
                             np.ascontiguousarray(active), float(sc.controller.r),
                             float(sc.arena.period), float(sc.controller.epsilon), grid, psi,
                             target, _tracking_agents(sc),
                             sc.controller.tracking_weight * sc.controller.c1,
                             sc.controller.gamma == "bounded", tracking)  # fmt: skip


def lattice_energy(traj: Trajectory) -> xr.DataArray:
    """H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma(q), in m^2/s^2 (unit mass).

    V = sum over pairs within r of psi_alpha(||q_j - q_i||_sigma). U_gamma is the potential of
    the navigational term (w c1/2 sum |q_i - q_r|^2, or w c1 sum (sqrt(1 + |q_i - q_r|^2) - 1)
    when bounded), present with a target; without it H is the paper's Algorithm 1 energy.
    With symmetric links, no delay and no noise, dH/dt <= 0.
    """
    sc, _ = _params(traj)
    out = lattice_energies(sc, traj.pos.values, traj.vel.values, traj.active.values)
    return _over_time(traj, out, units="m^2/s^2")


def mismatch_of(vel: np.ndarray, active: np.ndarray) -> np.ndarray:
    """(1/N) sum_i |p_i - mean p|^2 (T,) of the active agents of records vel (T, N, D),
    active (T, N), in m^2/s^2."""
    v = np.where(active[..., None], vel, np.nan)
    dev = v - np.nanmean(v, axis=1, keepdims=True)
    return np.nanmean((dev**2).sum(axis=-1), axis=1)


def velocity_mismatch(traj: Trajectory) -> xr.DataArray:
    """(1/N) sum_i |p_i - mean p|^2 of the active agents, in m^2/s^2."""
    return _over_time(traj, mismatch_of(traj.vel.values, traj.active.values))


def connectivity_of(sc: Scenario, pos: np.ndarray, vel: np.ndarray,
                    active: np.ndarray) -> np.ndarray:  # fmt: skip
    """rank(L) / (N - 1) (T,) of records (T, N, D) of a run of ``sc``: see
    :func:`relative_connectivity`."""
    r = float(_checked(sc).controller.r)
    out_i = np.zeros((pos.shape[0], 4), np.int64)
    out_f = np.full((pos.shape[0], 4), np.nan)
    _snapshots(np.ascontiguousarray(pos), np.ascontiguousarray(vel),
               np.ascontiguousarray(active), r, float(sc.arena.period), out_i, out_f)  # fmt: skip
    n = active.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (n - out_i[:, 0]) / (n - 1)


def relative_connectivity(traj: Trajectory) -> xr.DataArray:
    """rank(L) / (N - 1) of the graph of pairs within the interaction range r.

    rank(L) = N - (number of connected components), so 1 means one connected flock.
    """
    sc, _ = _params(traj)
    val = connectivity_of(sc, traj.pos.values, traj.vel.values, traj.active.values)
    return _over_time(traj, val)


@kernel(nogil=True)
def _deviation_energies(pos, active, d, reach, period):
    n_t = pos.shape[0]
    out = np.empty(n_t)
    for t in range(n_t):
        _, _, rr = pairs_within(pos[t], active[t], reach, period)
        total = 0.0
        for p in range(rr.shape[0]):
            total += (rr[p] - d) ** 2
        out[t] = total / (d * d) / (rr.shape[0] + 1)
    return out


def deviation_of(sc: Scenario, pos: np.ndarray, active: np.ndarray) -> np.ndarray:
    """E (T,) of records pos (T, N, D), active (T, N) of a run of ``sc``: see
    :func:`deviation_energy` (compiled; the sum runs in pair order)."""
    c = _checked(sc).controller
    return _deviation_energies(np.ascontiguousarray(pos), np.ascontiguousarray(active),
                               float(c.d), float(c.r), float(sc.arena.period))  # fmt: skip


def deviation_energy(traj: Trajectory) -> xr.DataArray:
    """Normalised deviation energy of the lattice (Olfati-Saber 2006, Sec. VIII):

    E(t) = 1/(|E| + 1) sum over edges (i < j, |q_ij| <= r) of (|q_ij| - d)^2 / d^2,
    0 for a perfect alpha-lattice (dimensionless).
    """
    sc, _ = _params(traj)
    return _over_time(traj, deviation_of(sc, traj.pos.values, traj.active.values))


def cohesion_radius(traj: Trajectory) -> xr.DataArray:
    """max_i |q_i - q_centroid| over the active agents, in m (the flock's cohesion radius)."""
    act = traj.active.values
    pos = np.where(act[..., None], traj.pos.values, np.nan)
    centre = np.nanmean(pos, axis=1, keepdims=True)
    radius = np.nanmax(np.linalg.norm(pos - centre, axis=-1), axis=1)
    return _over_time(traj, radius, units="m")


def lattice_summary(window: Trajectory) -> dict[str, float]:
    """Means over ``window`` (the steady window) of Olfati-Saber 2006's lattice metrics:
    ``relative_connectivity`` (rank(L)/(N - 1), dimensionless), ``velocity_mismatch_m2_s2``
    and ``deviation_energy`` (dimensionless). Olfati-Saber-family runs only (raises else)."""
    return {
        "relative_connectivity": float(relative_connectivity(window).mean()),
        "velocity_mismatch_m2_s2": float(velocity_mismatch(window).mean()),
        "deviation_energy": float(deviation_energy(window).mean()),
    }
