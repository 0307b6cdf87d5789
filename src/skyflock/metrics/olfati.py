"""Olfati-Saber 2006 metrics of a trajectory: lattice energy, velocity mismatch,
relative connectivity (IEEE TAC 51(3), Sec. VIII), computed from true positions and
velocities with the controller's own parameters.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from skyflock.config.controllers import ImplicitLeaders, OlfatiSaber
from skyflock.geometry.neighbors import pairs_within
from skyflock.metrics.graph import graph_metrics
from skyflock.record import Trajectory, scenario_of
from skyflock.sim.controllers.implicit_leaders import informed_agents
from skyflock.sim.controllers.olfati_saber import action, pack
from skyflock.sim.mission import informed_flags


def _params(traj: Trajectory):
    sc = scenario_of(traj)
    if not isinstance(sc.controller, OlfatiSaber):  # implicit_leaders is one too
        raise ValueError(f"needs an Olfati-Saber lattice run, not {sc.controller.name!r}")
    return sc, pack(sc.controller)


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
    phi = np.array([action(v, prm) for v in z])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (phi[1:] + phi[:-1]) * np.diff(z))])
    return z, cum - np.interp(d_alpha, z, cum)


def lattice_energy(traj: Trajectory) -> xr.DataArray:
    """H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma(q), in m^2/s^2 (unit mass).

    V = sum over pairs within r of psi_alpha(||q_j - q_i||_sigma). U_gamma is the potential of
    the navigational term (w c1/2 sum |q_i - q_r|^2, or w c1 sum (sqrt(1 + |q_i - q_r|^2) - 1)
    when bounded), present with a target; without it H is the paper's Algorithm 1 energy.
    With symmetric links, no delay and no noise, dH/dt <= 0.
    """
    sc, prm = _params(traj)
    grid, psi = pair_potential(prm)
    eps, reach = sc.controller.epsilon, sc.controller.r
    pos, vel, act = traj.pos.values, traj.vel.values, traj.active.values
    target = np.asarray(sc.mission.target, float)
    if sc.mission.kind not in ("none", "target"):
        raise ValueError("lattice_energy is defined for a static target (or none)")
    tracking = sc.mission.kind == "target" and sc.controller.tracking_weight > 0
    knows = _tracking_agents(sc)  # U_gamma counts the agents that track the target
    w_c1 = sc.controller.tracking_weight * sc.controller.c1
    out = np.empty(pos.shape[0])
    for t in range(pos.shape[0]):
        idx = np.flatnonzero(act[t])
        q, p = pos[t, idx], vel[t, idx]
        _, _, rr = pairs_within(q, np.ones(len(idx), np.bool_), reach, sc.arena.period)
        z = (np.sqrt(1.0 + eps * rr**2) - 1.0) / eps
        potential = np.interp(z, grid, psi).sum() + (len(idx) * (len(idx) - 1) // 2
                                                     - len(rr)) * psi[-1]  # fmt: skip
        kinetic = 0.5 * (p**2).sum()
        if tracking:
            off2 = ((q - target) ** 2).sum(axis=1) * knows[idx]
            if sc.controller.gamma == "bounded":
                kinetic += w_c1 * (np.sqrt(1.0 + off2) - 1.0).sum()
            else:
                kinetic += 0.5 * w_c1 * off2.sum()
        out[t] = potential + kinetic
    return xr.DataArray(out, coords={"time": traj.time}, attrs={"units": "m^2/s^2"})


def velocity_mismatch(traj: Trajectory) -> xr.DataArray:
    """(1/N) sum_i |p_i - mean p|^2 of the active agents, in m^2/s^2."""
    v = np.where(traj.active.values[..., None], traj.vel.values, np.nan)
    dev = v - np.nanmean(v, axis=1, keepdims=True)
    return xr.DataArray(np.nanmean((dev**2).sum(axis=-1), axis=1), coords={"time": traj.time})


def relative_connectivity(traj: Trajectory) -> xr.DataArray:
    """rank(L) / (N - 1) of the graph of pairs within the interaction range r.

    rank(L) = N - (number of connected components), so 1 means one connected flock.
    """
    sc, _ = _params(traj)
    g = graph_metrics(traj, sc.controller.r)
    n = traj.active.values.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        val = (n - g.n_clusters.values) / (n - 1)
    return xr.DataArray(val, coords={"time": traj.time})


def deviation_energy(traj: Trajectory) -> xr.DataArray:
    """Normalised deviation energy of the lattice (Olfati-Saber 2006, Sec. VIII):

    E(t) = 1/(|E| + 1) sum over edges (i < j, |q_ij| <= r) of (|q_ij| - d)^2 / d^2,
    0 for a perfect alpha-lattice (dimensionless).
    """
    sc, _ = _params(traj)
    d, reach = sc.controller.d, sc.controller.r
    out = np.empty(traj.sizes["time"])
    for t in range(traj.sizes["time"]):
        idx = np.flatnonzero(traj.active.values[t])
        _, _, rr = pairs_within(traj.pos.values[t, idx], np.ones(idx.size, np.bool_), reach,
                               sc.arena.period)  # fmt: skip
        out[t] = ((rr - d) ** 2).sum() / (d * d) / (rr.size + 1)
    return xr.DataArray(out, coords={"time": traj.time})


def cohesion_radius(traj: Trajectory) -> xr.DataArray:
    """max_i |q_i - q_centroid| over the active agents, in m (the flock's cohesion radius)."""
    act = traj.active.values
    pos = np.where(act[..., None], traj.pos.values, np.nan)
    centre = np.nanmean(pos, axis=1, keepdims=True)
    radius = np.nanmax(np.linalg.norm(pos - centre, axis=-1), axis=1)
    return xr.DataArray(radius, coords={"time": traj.time}, attrs={"units": "m"})


def lattice_summary(window: Trajectory) -> dict[str, float]:
    """Means over ``window`` (the steady window) of Olfati-Saber 2006's lattice metrics:
    ``relative_connectivity`` (rank(L)/(N - 1), dimensionless), ``velocity_mismatch_m2_s2``
    and ``deviation_energy`` (dimensionless). Olfati-Saber-family runs only (raises else)."""
    return {
        "relative_connectivity": float(relative_connectivity(window).mean()),
        "velocity_mismatch_m2_s2": float(velocity_mismatch(window).mean()),
        "deviation_energy": float(deviation_energy(window).mean()),
    }
