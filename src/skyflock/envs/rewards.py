"""Rewards from named terms (the Vásárhelyi et al. 2018 fitness terms and mission terms).

Each term is computed per drone from the true state after the step (SI units):

- ``speed``: -| |v_i| - v_flock | / v_flock (0 at the preferred speed v_flock,
  ``reward.preferred_speed``);
- ``collisions``: -(other drones closer than vehicle.collision_distance);
- ``disconnection``: -1 when no other flying drone is within comms.range;
- ``walls``: -(distance outside the arena's wall), in m (0 inside);
- ``correlation``: mean cos(v_i, v_j) over the drones within comms.range (0: none);
- ``target_distance``: -|x_i - x_target| / arena.size (0 without a target);
- ``arrival``: 1 within the mission's radius of the target.

A drone's own reward r_i is, with the weights w of the scenario's ``[reward]`` section
(``config.schema.Reward``):

- ``form = "product"`` (default): prod_t f_t^w_t over the five flocking factors in [0, 1]
  (``factor``: f_speed = max(0, 1 + speed), f_coll = 1 / (1 - collisions), f_disc = 1 +
  disconnection, f_wall = exp(-(walls / R_TOL)^2), f_corr = (1 + correlation) / 2), plus
  w_target_distance target_distance + w_arrival arrival;
- ``form = "sum"``: sum_t w_t term_t.

Then (1 - shared) r_i + shared mean_j r_j, the mean over the flying drones (``shared`` = 1:
one team reward).
"""

from __future__ import annotations

import numpy as np
from pydantic import ValidationError

from skyflock.config.schema import Reward, Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel as compiled
from skyflock.geometry.layout import TARGET
from skyflock.geometry.neighbors import separation2
from skyflock.sim.controllers.policy import wall_distance

TERMS = ("speed", "collisions", "disconnection", "walls", "correlation", "target_distance",
         "arrival")  # fmt: skip
FACTORS = 5  # the first five terms are the product form's factors
R_TOL = 10.0  # m, the wall factor's scale (metrics.summary.R_TOL, Vasarhelyi's r_tol)


RewardWeights = Reward  # the scenario's [reward] section (config.schema.Reward)


def reward_weights(value: Reward | dict | None, sc: Scenario) -> Reward:
    """The weights in use: ``sc.reward`` with the fields of ``value`` (a table) in place of
    its own, or ``value`` itself (a Reward); a ConfigError naming reward.<field>."""
    if isinstance(value, Reward):
        return value
    if not isinstance(value, dict | None):
        raise ConfigError("reward", value, "a table of weights (the [reward] section's fields)")
    try:
        return Reward.model_validate({**sc.reward.model_dump(), **(value or {})})
    except ValidationError as exc:  # name the first bad field
        err = exc.errors()[0]
        cross = err.get("ctx", {}).get("error")
        if isinstance(cross, ValueError) and hasattr(cross, "allowed"):  # a rule of the section
            raise ConfigError(cross.field, cross.value, cross.allowed) from None
        field = ".".join(str(p) for p in err["loc"])
        got = (value or {}).get(err["loc"][0], "?") if err["loc"] else value
        allowed = err["msg"] if field in Reward.model_fields else (
            f"one of the fields {', '.join(Reward.model_fields)}")  # fmt: skip
        raise ConfigError(f"reward.{field}", got, allowed) from None


def terms(sc: Scenario, pos, vel, active, mission, arena, v_flock) -> dict[str, np.ndarray]:
    """Every term (N,) for the drones (inactive ones: 0). pos, vel (N, D): the true state;
    mission, arena: the controller protocol's arrays."""
    out = np.empty((len(TERMS), pos.shape[0]))
    term_values(pos, vel, active, sc.arena.period, sc.comms.range, sc.vehicle.collision_distance,
                v_flock, arena, mission, sc.arena.size, out)  # fmt: skip
    return dict(zip(TERMS, out, strict=True))


@compiled(nogil=True)
def term_values(pos, vel, active, period, r_comm, d_coll, v_flock, arena, mission, size, out):
    """out (7, N): the terms in ``TERMS`` order, over all pairs of flying drones (O(N^2):
    for the swarm sizes of learning). Distances are minimum-image in a periodic arena; the
    walls term is clipped at 1000 m outside (``policy.wall_distance``)."""
    n, dim = pos.shape
    out[:] = 0.0
    speed = np.sqrt((vel * vel).sum(axis=1))
    inv = 1.0 / np.maximum(speed, 1e-12)
    count = np.zeros(n)
    for i in range(n):
        if not active[i]:
            continue
        for j in range(i + 1, n):
            if not active[j]:
                continue
            d2 = separation2(pos[i], pos[j], period)
            if d2 < d_coll * d_coll:
                out[1, i] -= 1.0
                out[1, j] -= 1.0
            if d2 <= r_comm * r_comm:
                cos = 0.0
                for a in range(dim):
                    cos += vel[i, a] * inv[i] * (vel[j, a] * inv[j])
                count[i] += 1.0
                count[j] += 1.0
                out[4, i] += cos
                out[4, j] += cos
    for i in range(n):
        if not active[i]:
            out[:, i] = 0.0
            continue
        out[0, i] = -abs(speed[i] - v_flock) / v_flock
        out[2, i] = -1.0 if count[i] == 0 else 0.0
        out[3, i] = min(0.0, wall_distance(pos[i], arena))
        out[4, i] = out[4, i] / count[i] if count[i] > 0 else 0.0
        if mission[0] == TARGET:
            d2 = 0.0
            for a in range(dim):
                d2 += (pos[i, a] - mission[3 + a]) ** 2
            out[5, i] = -np.sqrt(d2) / size
            out[6, i] = 1.0 if np.sqrt(d2) <= mission[1] else 0.0


def combine(weights: Reward, parts: dict[str, np.ndarray], active) -> np.ndarray:
    """The drones' rewards (N,) from the terms (inactive drones: 0)."""
    out = np.empty(active.shape[0])
    combine_values(np.stack([parts[name] for name in TERMS]), active, weight_vector(weights),
                   weights.shared, product(weights), out)  # fmt: skip
    return out


def weight_vector(weights: Reward) -> np.ndarray:
    """(7,) the weights in ``TERMS`` order."""
    return np.array([getattr(weights, name) for name in TERMS])


def product(weights: Reward) -> bool:
    return weights.form == "product"


@compiled(nogil=True)
def mean_active(x, active):
    """The mean of x (N,) over the flying drones (0 when none flies), summed in order."""
    total, count = 0.0, 0
    for i in range(x.shape[0]):
        if active[i]:
            total += x[i]
            count += 1
    return total / count if count > 0 else 0.0


@compiled(nogil=True, inline="always")
def factor(t, value):
    """The product form's factor in [0, 1] of term t (< FACTORS) of value ``value``."""
    if t == 0:
        return max(0.0, 1.0 + value)
    if t == 1:
        return 1.0 / (1.0 - value)
    if t == 2:
        return 1.0 + value
    if t == 3:
        return np.exp(-((value / R_TOL) ** 2))
    return 0.5 * (1.0 + value)


@compiled(nogil=True)
def combine_values(values, active, w, shared, prod, out):
    """out (N,): (1 - shared) r_i + shared mean_j r_j with r_i from values (7, N) in
    ``TERMS`` order (``prod``: the product form, else w . values[:, i]); 0 when inactive."""
    for i in range(out.shape[0]):
        own = 0.0
        if prod:
            own = 1.0
            for t in range(FACTORS):
                if w[t] != 0.0:
                    own *= factor(t, values[t, i]) ** w[t]
            for t in range(FACTORS, w.shape[0]):
                own += w[t] * values[t, i]
        else:
            for t in range(w.shape[0]):
                own += w[t] * values[t, i]
        out[i] = own
    team = mean_active(out, active)
    for i in range(out.shape[0]):
        out[i] = (1.0 - shared) * out[i] + shared * team if active[i] else 0.0


@compiled(nogil=True)
def batch_rewards(states, missions, lo, hi, arena, period, r_comm, d_coll, v_flock, size, w,
                  shared, prod, values, out):  # fmt: skip
    """out[b] (N,): the rewards of swarms lo..hi-1 (``values`` (B, 7, N): their terms)."""
    for b in range(lo, hi):
        st = states[b]
        term_values(st.pos, st.vel, st.active, period, r_comm, d_coll, v_flock, arena,
                    missions[b], size, values[b])  # fmt: skip
        combine_values(values[b], st.active, w, shared, prod, out[b])
