"""A learned policy as a controller: ``controller.name = "policy"`` with a weights file.

The policy sees exactly the observation of ``skyflock.envs`` (``observation`` below, the
one kernel both use), turns it into F = 6 vector features and S = 7 scalars, and
outputs a desired velocity (m/s) as a rotation-equivariant tiny MLP:

    h = tanh(W1 s + b1)            (H,)     H = 0: no hidden layer (a linear policy)
    c = W2 h + b2                  (F,)
    v_d = sum_f c_f feature_f      (D,)     then capped at v_max

Features (each (D,)), with r_j, u_j the distance and unit vector to received neighbour j:

0. own measured velocity (m/s);
1. alignment: mean_j (v_j - v_own) (m/s);
2. repulsion: -sum_j u_j max(0, 1 - r_j / r_rep) (dimensionless);
3. cohesion: mean_j (x_j - x_own) / r_rep (dimensionless);
4. wall: the inward normal of the nearest wall times max(0, 1 - d_wall / r_wall);
5. target: the unit vector to the target, if the agent knows it (else 0).

Scalars: the norms of the six features and n_heard / K. The weights file is a NumPy
``.npz`` with ``w1`` (H, 7), ``b1`` (H,), ``w2`` (6, H), ``b2`` (6,); without a file the
default linear policy ``DEFAULT_B2`` flies.

Or any MLP on the whole observation, as ``skyflock.envs.export_policy`` writes it (``format``
= "mlp", ``config.controllers.check_mlp``): x = the observation mapped as the training env
mapped it (scale, clip, then an optional running normalisation), y = W_L-1 g(... g(W_0 x +
b_0) ...) + b_L-1 with g tanh, ReLU or identity per layer, the action u = clip(y) times its
scale, as the env takes it: a desired velocity v_d = u (m/s), or with an acceleration policy
v_d = v_meas + tau u (vehicle.tau). The file's K is the observation's (controller.neighbours
must then be the same or left out); v_max does not cap it (the env does not either).

Observation of one agent (``obs_size(K, D)`` floats, SI units):
``[own_pos (D) m, own_vel (D) m/s, target_known (0/1), target_rel (D) m, wall_dist m,
n_heard, then K slots of (present 0/1, rel_pos (D) m, vel (D) m/s, age s)]``. Positions
are measured (GPS error included), neighbours' data are as received (delayed, relative to
the agent's own measured position; velocities as sent). With more than K neighbours heard
the K nearest are kept, in the order received. ``wall_dist``: signed distance to the
arena's wall (negative outside), clipped to +-NO_WALL; NO_WALL without walls.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import N_FEATURES, N_SCALARS, load_weights
from skyflock.config.controllers import Policy as Params
from skyflock.geometry.jit import kernel as compiled
from skyflock.geometry.layout import CIRCLE, SQUARE, TARGET
from skyflock.geometry.shapes import cap_speed

NO_WALL = 1000.0  # m, the wall distance reported without walls (and the clip)
K_AT, VMAX_AT, RREP_AT, RWALL_AT, HIDDEN_AT, WEIGHTS_AT = range(6)
DEFAULT_B2 = np.array([1.2, 0.6, 6.0, 1.0, 8.0, 4.0])  # a hand-set linear flocking law


def head_size(dim: int) -> int:
    """Floats of an observation before the neighbour slots."""
    return 3 * dim + 3


def slot_size(dim: int) -> int:
    return 2 * dim + 2


def obs_size(k_slots: int, dim: int) -> int:
    """Floats of one agent's observation with K neighbour slots in D axes."""
    return head_size(dim) + k_slots * slot_size(dim)


def pack_weights(cfg: Params, w: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """The parameter row: [K, v_max, r_rep, r_wall, H, w1, b1, w2, b2 (flattened)] (an
    exported MLP: ``pack_mlp``)."""
    if w is None:
        w = load_weights(cfg.weights) if cfg.weights else default_weights()
    if is_mlp(w):
        return pack_mlp(cfg, w)
    head = [cfg.neighbours, cfg.v_max, cfg.r_rep, cfg.r_wall, w["b1"].shape[0]]
    return np.concatenate([np.array(head, dtype=np.float64),
                           *(w[k].ravel() for k in ("w1", "b1", "w2", "b2"))])  # fmt: skip


def default_weights(hidden: int = 0) -> dict[str, np.ndarray]:
    """The default policy (linear: DEFAULT_B2) with ``hidden`` zero-weight hidden units."""
    return {"w1": np.zeros((hidden, N_SCALARS)), "b1": np.zeros(hidden),
            "w2": np.zeros((N_FEATURES, hidden)), "b2": DEFAULT_B2.copy()}  # fmt: skip


def n_weights(hidden: int) -> int:
    """Numbers in a weights set with H hidden units."""
    return hidden * N_SCALARS + hidden + N_FEATURES * hidden + N_FEATURES


def unflatten(theta: np.ndarray, hidden: int) -> dict[str, np.ndarray]:
    """A weights dict from a flat vector (w1, b1, w2, b2 in this order)."""
    sizes = [hidden * N_SCALARS, hidden, N_FEATURES * hidden, N_FEATURES]
    parts = np.split(np.asarray(theta, dtype=np.float64), np.cumsum(sizes)[:-1])
    return {"w1": parts[0].reshape(hidden, N_SCALARS), "b1": parts[1],
            "w2": parts[2].reshape(N_FEATURES, hidden), "b2": parts[3]}  # fmt: skip


pack = pack_weights

MLP = -1.0  # HIDDEN_AT of an exported MLP's row; its layout after WEIGHTS_AT (``pack_mlp``)


def pack_mlp(cfg: Params, w: dict, tau: float = 1.0) -> np.ndarray:
    """The row of an exported MLP: [K, 0, 0, 0, MLP, S, D, L, accel, tau, out_clip,
    out_mul, obs_clip, obs_mul, obs_low, obs_high, obs_mean, obs_std (S each), then per
    layer: n_out, n_in, act (after it), W (n_out n_in), b (n_out)]."""
    size = w["obs_mul"].shape[0]
    head = [w["neighbours"], 0.0, 0.0, 0.0, MLP, size, w["dims"], w["layers"], w["action"],
            tau, float(w["out_clip"]), float(w["out_mul"]), float(w["obs_clip"])]  # fmt: skip
    parts = [np.array(head, dtype=np.float64)]
    parts += [w[key] for key in ("obs_mul", "obs_low", "obs_high", "obs_mean", "obs_std")]
    acts = w["act"].tolist()
    for i in range(w["layers"]):
        W = w[f"W{i}"]
        parts += [np.array([W.shape[0], W.shape[1], acts[i]], dtype=np.float64), W.ravel(),
                  w[f"b{i}"]]  # fmt: skip
    return np.concatenate(parts)


def is_mlp(w: dict) -> bool:
    return w.get("format") == "mlp"


def pack_agents(sc) -> np.ndarray:
    """(N, P) rows: the policy's row for every drone (an exported MLP: with the scenario's
    vehicle.tau, checked against run.dims)."""
    from skyflock.errors import ConfigError

    cfg = sc.controller
    w = load_weights(cfg.weights) if cfg.weights else default_weights()
    if is_mlp(w):
        if w["dims"] != sc.run.dims:
            raise ConfigError("controller.weights", cfg.weights,
                              f"a policy of run.dims = {sc.run.dims} axes (it has "
                              f"{w['dims']})")  # fmt: skip
        if "neighbours" in cfg.model_fields_set and cfg.neighbours != w["neighbours"]:
            allowed = f"{w['neighbours']}, the K of {cfg.weights}, or left out"
            raise ConfigError("controller.neighbours", cfg.neighbours, allowed)
        row = pack_mlp(cfg, w, sc.vehicle.tau)
    else:
        row = pack_weights(cfg, w)
    return np.tile(row, (sc.swarm.count, 1))


@compiled(inline="always")
def wall_distance(own_pos, arena):
    """Signed distance (m) to the arena's wall, negative outside, clipped to +-NO_WALL."""
    half = 0.5 * arena[1]
    if arena[0] == SQUARE:
        d = half - max(abs(own_pos[0]), abs(own_pos[1]))
    elif arena[0] == CIRCLE:
        d = half - np.sqrt(own_pos[0] ** 2 + own_pos[1] ** 2)
    else:
        d = NO_WALL
    return min(max(d, -NO_WALL), NO_WALL)


@compiled
def observation(own_pos, own_vel, nb_pos, nb_vel, nb_age, arena, mission, k_slots, obs):
    """One agent's observation into obs (obs_size(K, D),); see the module docstring."""
    dim = own_pos.shape[0]
    k = nb_pos.shape[0]
    obs[:] = 0.0
    for a in range(dim):
        obs[a] = own_pos[a]
        obs[dim + a] = own_vel[a]
    if mission[0] == TARGET:
        obs[2 * dim] = 1.0
        for a in range(dim):
            obs[2 * dim + 1 + a] = mission[3 + a] - own_pos[a]
    obs[3 * dim + 1] = wall_distance(own_pos, arena)
    obs[3 * dim + 2] = k
    keep = np.ones(k, np.bool_)
    if k > k_slots:  # the K nearest, in the order received
        d2 = np.empty(k)
        for j in range(k):
            d2[j] = 0.0
            for a in range(dim):
                d2[j] += (nb_pos[j, a] - own_pos[a]) ** 2
        keep[:] = False
        keep[np.argsort(d2, kind="mergesort")[:k_slots]] = True
    at = 3 * dim + 3
    for j in range(k):
        if keep[j]:
            obs[at] = 1.0
            for a in range(dim):
                obs[at + 1 + a] = nb_pos[j, a] - own_pos[a]
                obs[at + 1 + dim + a] = nb_vel[j, a]
            obs[at + 1 + 2 * dim] = nb_age[j]
            at += 2 * dim + 2


@compiled
def features(obs, dim, k_slots, r_rep, r_wall, shape, feat):
    """The policy's features (F, D) into feat from one observation (module docstring);
    shape: the arena's shape code (arena[0]). Returns the neighbours observed."""
    feat[:] = 0.0
    n = 0
    at = 3 * dim + 3
    for _ in range(k_slots):
        if obs[at] == 1.0:
            n += 1
            r2 = 0.0
            for a in range(dim):
                r2 += obs[at + 1 + a] ** 2
            r = np.sqrt(r2)
            push = max(0.0, 1.0 - r / r_rep) / r if r > 0.0 else 0.0
            for a in range(dim):
                feat[1, a] += obs[at + 1 + dim + a] - obs[dim + a]
                feat[2, a] -= push * obs[at + 1 + a]
                feat[3, a] += obs[at + 1 + a] / r_rep
        at += 2 * dim + 2
    for a in range(dim):
        feat[0, a] = obs[dim + a]
        if n > 0:
            feat[1, a] /= n
            feat[3, a] /= n
    wall = max(0.0, 1.0 - obs[3 * dim + 1] / r_wall)
    if wall > 0.0:
        x, y = obs[0], obs[1]
        rho = np.sqrt(x * x + y * y)
        if shape == CIRCLE and rho > 0.0:
            feat[4, 0], feat[4, 1] = -wall * x / rho, -wall * y / rho
        elif abs(x) >= abs(y):  # a square's nearest wall
            feat[4, 0] = -wall if x > 0 else wall
        else:
            feat[4, 1] = -wall if y > 0 else wall
    if obs[2 * dim] == 1.0:
        d2 = 0.0
        for a in range(dim):
            d2 += obs[2 * dim + 1 + a] ** 2
        if d2 > 0.0:
            for a in range(dim):
                feat[5, a] = obs[2 * dim + 1 + a] / np.sqrt(d2)
    return n


@compiled
def mlp_act(obs, prm, out):
    """An exported MLP's desired velocity (D,) in m/s into out (``pack_mlp``'s row)."""
    size, dim, layers = int(prm[5]), int(prm[6]), int(prm[7])
    accel, tau, out_clip, out_mul, obs_clip = prm[8], prm[9], prm[10], prm[11], prm[12]
    at = 13
    x = np.empty(size)
    for c in range(size):
        v = min(max(obs[c] * prm[at + c], prm[at + size + c]), prm[at + 2 * size + c])
        v = (v - prm[at + 3 * size + c]) / prm[at + 4 * size + c]
        x[c] = min(max(v, -obs_clip), obs_clip)
    at += 5 * size
    for _ in range(layers):
        n_out, n_in, g = int(prm[at]), int(prm[at + 1]), int(prm[at + 2])
        w0 = at + 3
        b0 = w0 + n_out * n_in
        y = np.empty(n_out)
        for r in range(n_out):
            z = prm[b0 + r]
            for c in range(n_in):
                z += prm[w0 + r * n_in + c] * x[c]
            y[r] = np.tanh(z) if g == 1 else (max(z, 0.0) if g == 2 else z)
        x = y
        at = b0 + n_out
    for a in range(dim):
        u = min(max(x[a], -out_clip), out_clip) * out_mul
        out[a] = obs[dim + a] + tau * u if accel == 1.0 else u


@compiled
def act(obs, dim, prm, shape, feat, out):
    """The policy's desired velocity (D,) in m/s into out, from one observation."""
    if prm[HIDDEN_AT] == MLP:
        mlp_act(obs, prm, out)
        return
    k_slots = int(prm[K_AT])
    n = features(obs, dim, k_slots, prm[RREP_AT], prm[RWALL_AT], shape, feat)
    hidden = int(prm[HIDDEN_AT])
    w1 = WEIGHTS_AT
    b1 = w1 + hidden * N_SCALARS
    w2 = b1 + hidden
    b2 = w2 + N_FEATURES * hidden
    s = np.empty(N_SCALARS)
    for f in range(N_FEATURES):
        s[f] = np.sqrt(np.sum(feat[f] ** 2))
    s[N_FEATURES] = n / k_slots
    h = np.empty(hidden)
    for u in range(hidden):
        z = prm[b1 + u]
        for q in range(N_SCALARS):
            z += prm[w1 + u * N_SCALARS + q] * s[q]
        h[u] = np.tanh(z)
    out[:] = 0.0
    for f in range(N_FEATURES):
        c = prm[b2 + f]
        for u in range(hidden):
            c += prm[w2 + f * hidden + u] * h[u]
        for a in range(dim):
            out[a] += c * feat[f, a]
    cap_speed(out, prm[VMAX_AT])


@compiled
def kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s: the policy on the agent's observation."""
    dim = own_pos.shape[0]
    k_slots = int(params[K_AT])
    obs = np.empty(obs_size_kernel(k_slots, dim))
    observation(own_pos, own_vel, nb_pos, nb_vel, nb_age, arena, mission, k_slots, obs)
    feat = np.empty((N_FEATURES, dim))
    act(obs, dim, params, arena[0], feat, out)


@compiled(inline="always")
def obs_size_kernel(k_slots, dim):
    return 3 * dim + 3 + k_slots * (2 * dim + 2)


@compiled
def act_all(obs, dim, prm, shape, active, out):
    """The policy's desired velocities (N, D) in m/s into out, for observations (N, S) of
    the flying drones (``active`` (N,)); the environments' way to run a policy."""
    feat = np.empty((N_FEATURES, dim))
    for i in range(obs.shape[0]):
        if active[i]:
            act(obs[i], dim, prm, shape, feat, out[i])
