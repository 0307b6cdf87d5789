"""``export_policy``: a trained torch MLP or Stable-Baselines3 policy as the weights file that
``controller.name = "policy"`` flies in its compiled kernel (``sim.controllers.policy``).

The file holds the layers (any number and widths; tanh, ReLU or none between them), the
observation map the policy was trained with (the env's scale and clip, ``envs.spaces``, and
SB3's ``VecNormalize`` when given) and the action map (clip to the Box, then the env's units),
so the kernel computes, in float64, what the env + network compute in float32 (tested to
1e-6 against torch). The policy sees one drone's observation, so it flies any N (with the
K neighbour slots it was trained with).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skyflock.envs.spaces import DroneSpaces
from skyflock.errors import ConfigError

NO_CLIP = 1e30  # obs_clip without a VecNormalize


def find_spaces(env) -> DroneSpaces:
    """The ``DroneSpaces`` of a skyflock env, through the wrappers of Gymnasium, PettingZoo,
    SuperSuit, SB3 and TorchRL (``.flock``, ``.env``, ``.venv``, ``.par_env``, ``._env``,
    ``.vec_envs[0]``, ``.unwrapped``)."""
    seen = 0
    while seen < 32:
        seen += 1
        if isinstance(env, DroneSpaces):
            return env
        if hasattr(env, "flock"):
            return env.flock.spaces
        for name in ("venv", "env", "par_env", "_env", "unwrapped"):
            inner = getattr(env, name, None)
            if inner is not None and inner is not env:
                env = inner
                break
        else:
            kids = getattr(env, "vec_envs", None)
            if not kids:
                break
            env = kids[0]
    raise ConfigError("env", type(env).__name__, "a skyflock env (or a wrapper of one)")


def layers_of(model) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[int]]:
    """The (W, b) of each Linear layer and the activation code after each
    (``config.controllers.MLP_ACTIVATIONS``) of a torch module or an SB3 model / policy."""
    import torch
    from torch import nn

    policy = getattr(model, "policy", model)  # an SB3 algorithm: its policy
    if hasattr(policy, "mlp_extractor") and hasattr(policy, "action_net"):  # SB3 actor-critic
        if getattr(policy, "squash_output", False):
            raise ConfigError("model", type(policy).__name__,
                              "an SB3 policy without squashed output (no gSDE)")  # fmt: skip
        extractor = getattr(policy, "pi_features_extractor", policy.features_extractor)
        if type(extractor).__name__ != "FlattenExtractor":
            raise ConfigError("model", type(extractor).__name__,
                              "an SB3 policy with the default FlattenExtractor")  # fmt: skip
        modules = [*flat(policy.mlp_extractor.policy_net), policy.action_net]
    elif isinstance(policy, nn.Module):
        modules = flat(policy)
    else:
        raise ConfigError("model", type(model).__name__,
                          "a torch MLP (Linear, Tanh, ReLU) or an SB3 PPO/A2C model")  # fmt: skip
    out, acts = [], []
    for m in modules:
        if isinstance(m, nn.Linear):
            if out and len(acts) < len(out):
                acts.append(0)
            with torch.no_grad():
                b = m.bias if m.bias is not None else torch.zeros(m.out_features)
                out.append((m.weight.detach().double().numpy().copy(),
                            b.detach().double().numpy().copy()))  # fmt: skip
        elif isinstance(m, nn.Tanh | nn.ReLU):
            if not out or len(acts) == len(out):
                raise ConfigError("model", type(m).__name__,
                                  "one activation after each hidden Linear layer")  # fmt: skip
            acts.append(1 if isinstance(m, nn.Tanh) else 2)
        elif not isinstance(m, nn.Identity | nn.Flatten):
            raise ConfigError("model", f"a {type(m).__name__} layer",
                              "Linear, Tanh, ReLU, Identity or Flatten layers")  # fmt: skip
    if not out:
        raise ConfigError("model", type(model).__name__, "at least one Linear layer")
    if len(acts) < len(out):  # a linear output layer (else its tanh / ReLU is kept)
        acts.append(0)
    return out, acts


def flat(module) -> list:
    """The leaf modules of nested Sequentials, in order."""
    from torch import nn

    if isinstance(module, nn.Sequential):
        return [leaf for child in module for leaf in flat(child)]
    if isinstance(module, nn.Linear | nn.Tanh | nn.ReLU | nn.Identity | nn.Flatten):
        return [module]
    children = list(module.children())
    if not children:
        return [module]
    raise ConfigError("model", type(module).__name__,
                      "an nn.Sequential of Linear / Tanh / ReLU layers")  # fmt: skip


def export_policy(model, path: str | Path, env, normalizer=None) -> Path:
    """Write ``model`` (a torch MLP mapping one observation (S,) to one action (D,), or an
    SB3 PPO / A2C model or policy: its deterministic action) to ``path`` (.npz) for
    ``controller = {name = "policy", weights = path}``. ``env``: the skyflock env it was
    trained on (or a wrapper of it: it gives the observation and action maps);
    ``normalizer``: SB3's ``VecNormalize`` if the observations went through one (found in
    ``env`` too). Returns the path."""
    sp = find_spaces(env)
    layers, acts = layers_of(model)
    if layers[0][0].shape[1] != sp.obs_size or layers[-1][0].shape[0] != sp.dim:
        raise ConfigError("model", f"{layers[0][0].shape[1]} inputs, "
                          f"{layers[-1][0].shape[0]} outputs",
                          f"{sp.obs_size} inputs (the observation), {sp.dim} outputs")  # fmt: skip
    normalizer = normalizer or _vec_normalize(env)
    mean, std, clip = np.zeros(sp.obs_size), np.ones(sp.obs_size), NO_CLIP
    if normalizer is not None and getattr(normalizer, "norm_obs", False):
        rms = normalizer.obs_rms
        mean = np.asarray(rms.mean, dtype=np.float64)
        std = np.sqrt(np.asarray(rms.var, dtype=np.float64) + normalizer.epsilon)
        clip = float(normalizer.clip_obs)
    arrays = {
        "format": np.array("mlp"), "neighbours": sp.neighbours, "dims": sp.dim,
        "layers": len(layers), "action": int(sp.action == "acceleration"),
        "act": np.array(acts, dtype=np.int64),
        "obs_mul": 1.0 / sp.obs_scale if sp.normalise else np.ones(sp.obs_size),
        "obs_low": sp.obs_low.astype(np.float64), "obs_high": sp.obs_high.astype(np.float64),
        "obs_mean": mean, "obs_std": std, "obs_clip": clip,
        "out_clip": 1.0 if sp.normalise else sp.limit,
        "out_mul": sp.limit if sp.normalise else 1.0,
    }  # fmt: skip
    for i, (W, b) in enumerate(layers):
        arrays[f"W{i}"], arrays[f"b{i}"] = W, b
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def _vec_normalize(env):
    """SB3's VecNormalize among the wrappers of ``env``, or None."""
    seen = 0
    while env is not None and seen < 32:
        seen += 1
        if type(env).__name__ == "VecNormalize":
            return env
        env = getattr(env, "venv", None)
    return None
