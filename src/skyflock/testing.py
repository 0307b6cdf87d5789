"""Helpers to test a controller kernel: one call, equivariance, a plain-Python reference.

Used by skyflock's own tests over every registered controller, and meant for the authors of
outside controllers (docs/controllers.md). A view is (own_pos (D,), own_vel (D,), nb_pos
(k, D), nb_vel (k, D)) in m and m/s; ``params`` is the packed parameter row.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

NO_ARENA = np.zeros(3)


def mission_array(target=None, radius: float = 10.0, width: float = 50.0) -> np.ndarray:
    """A mission array (controllers.base layout): no target, or a static one (m)."""
    out = np.zeros(9)
    if target is not None:
        out[:3] = [1.0, radius, width]
        out[3 : 3 + len(target)] = target
    return out


def call(kernel: Callable, own_pos, own_vel, nb_pos, nb_vel, params, arena=None, mission=None,
         ages=None, ctx=None) -> np.ndarray:  # fmt: skip
    """The kernel's command (D,) for one view; ages default to 1 s, ctx to (0, 0, 1)."""
    own_pos, own_vel = np.asarray(own_pos, float), np.asarray(own_vel, float)
    dim = own_pos.shape[0]
    nb_pos = np.asarray(nb_pos, float).reshape(-1, dim)
    nb_vel = np.asarray(nb_vel, float).reshape(-1, dim)
    ages = np.full(len(nb_pos), 1.0) if ages is None else np.asarray(ages, float)
    ctx = np.array([0, 0, 1], np.int64) if ctx is None else np.asarray(ctx, np.int64)
    arena = NO_ARENA if arena is None else np.asarray(arena, float)
    mission = mission_array() if mission is None else np.asarray(mission, float)
    out = np.empty(dim)
    kernel(own_pos, own_vel, nb_pos, nb_vel, ages, np.asarray(params, float), arena, mission, ctx,
           out)  # fmt: skip
    return out


def random_view(rng: np.random.Generator, dim: int, k: int, reach: float = 60.0,
                speed: float = 4.0):  # fmt: skip
    """Own state and k neighbours, uniform within ``reach`` (m) and ``speed`` (m/s)."""
    own_pos = rng.uniform(-reach, reach, dim)
    return (
        own_pos,
        rng.uniform(-speed, speed, dim),
        own_pos + rng.uniform(-reach, reach, (k, dim)),
        rng.uniform(-speed, speed, (k, dim)),
    )


def random_rotation(rng: np.random.Generator, dim: int) -> np.ndarray:
    """A uniformly random orthogonal matrix (dim, dim)."""
    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    return q * np.sign(np.diag(r))


def check_equivariance(kernel: Callable, params, dims=(2, 3), trials: int = 50, seed: int = 0,
                       target: bool = True, atol: float = 1e-7) -> None:  # fmt: skip
    """Assert translation invariance and rotation and permutation equivariance, with and
    without a static target, in free space (no walls), over random views."""
    rng = np.random.default_rng(seed)
    for trial in range(trials):
        dim = dims[trial % len(dims)]
        q, p, nq, nv = random_view(rng, dim, int(rng.integers(0, 9)))
        aim = rng.uniform(-80, 80, dim)
        miss = mission_array(aim) if target and trial % 2 else mission_array()
        base = call(kernel, q, p, nq, nv, params, mission=miss)
        shift = rng.uniform(-500, 500, dim)
        moved = mission_array(aim + shift) if target and trial % 2 else miss
        np.testing.assert_allclose(call(kernel, q + shift, p, nq + shift, nv, params,
                                        mission=moved), base, atol=atol,
                                   err_msg="translation")  # fmt: skip
        rot = random_rotation(rng, dim)
        turned = mission_array(rot @ aim) if target and trial % 2 else miss
        np.testing.assert_allclose(call(kernel, rot @ q, rot @ p, nq @ rot.T, nv @ rot.T, params,
                                        mission=turned), rot @ base, atol=atol,
                                   err_msg="rotation")  # fmt: skip
        order = rng.permutation(len(nq))
        np.testing.assert_allclose(call(kernel, q, p, nq[order], nv[order], params, mission=miss),
                                   base, atol=atol, err_msg="permutation")  # fmt: skip


def check_reference(kernel: Callable, reference: Callable, params, dims=(2, 3), trials: int = 100,
                    seed: int = 0, rtol: float = 1e-9, atol: float = 1e-9) -> None:  # fmt: skip
    """Assert that the kernel equals ``reference(own_pos, own_vel, nb_pos, nb_vel, mission)``,
    a plain-Python (or numpy) version of the same law, over random views."""
    rng = np.random.default_rng(seed)
    for trial in range(trials):
        dim = dims[trial % len(dims)]
        q, p, nq, nv = random_view(rng, dim, int(rng.integers(0, 9)))
        miss = mission_array(rng.uniform(-80, 80, dim)) if trial % 2 else mission_array()
        np.testing.assert_allclose(call(kernel, q, p, nq, nv, params, mission=miss),
                                   reference(q, p, nq, nv, miss), rtol=rtol, atol=atol)  # fmt: skip
