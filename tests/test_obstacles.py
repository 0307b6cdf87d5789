"""Olfati-Saber 2006 beta-agents: obstacles and arena walls."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_rotation
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import OlfatiSaber
from skyflock.errors import ConfigError
from skyflock.metrics.order import obstacle_clearance, phi_wall
from skyflock.sim.controllers.olfati_saber import obstacles, pack

CFG = OlfatiSaber()


def reference_beta(q, p, qb, pb, cfg=CFG):
    """One beta-agent's term (Olfati-Saber 2006, Eq. 59), written from the paper."""
    eps, h = cfg.epsilon, cfg.h
    d_prime = cfg.obstacle_clearance
    if np.linalg.norm(qb - q) >= 1.2 * d_prime:
        return np.zeros_like(q)

    def snorm(z):
        return (np.sqrt(1 + eps * np.dot(z, z)) - 1) / eps

    def rho(z):
        if z < h:
            return 1.0
        return 0.5 * (1 + np.cos(np.pi * (z - h) / (1 - h))) if z <= 1 else 0.0

    d_b = snorm(np.array([d_prime]))
    z = snorm(qb - q)
    y = z - d_b
    phi = rho(z / d_b) * (y / np.sqrt(1 + y * y) - 1)
    n_ib = (qb - q) / np.sqrt(1 + eps * np.dot(qb - q, qb - q))
    return cfg.c1_beta * phi * n_ib + cfg.obstacle_damping * rho(z / d_b) * (pb - p)


def sphere_agent(q, p, centre, radius):
    """Olfati-Saber's beta-agent of a ball: q_b = mu q + (1 - mu) y, p_b = mu P p."""
    mu = radius / np.linalg.norm(q - centre)
    a = (q - centre) / np.linalg.norm(q - centre)
    return mu * q + (1 - mu) * centre, mu * (p - np.dot(a, p) * a)


def run_obstacles(q, p, arena):
    out = np.zeros(len(q))
    obstacles(q, p, pack(CFG), arena, out)
    return out


def arena_with(shape=0.0, size=0.0, balls=()):
    """Arena array with spheres given as (centre (3,), radius)."""
    rows = [[1.0, *c, r] for c, r in balls]
    return np.array([shape, size, len(rows), *np.ravel(rows)], dtype=float)


@pytest.mark.parametrize("dim", [2, 3])
def test_sphere_term_matches_the_paper(dim):
    rng = np.random.default_rng(5)
    for _ in range(50):
        centre, radius = rng.uniform(-10, 10, dim), rng.uniform(1, 8)
        direction = rng.normal(size=dim)
        q = centre + (radius + rng.uniform(0.05, 6.0)) * direction / np.linalg.norm(direction)
        p = rng.normal(0, 2, dim)
        arena = arena_with(balls=[(np.resize(np.append(centre, [0.0] * (3 - dim)), 3), radius)])
        want = reference_beta(q, p, *sphere_agent(q, p, centre, radius))
        np.testing.assert_allclose(run_obstacles(q, p, arena), want, atol=1e-10)


def test_square_walls_are_four_planes():
    rng = np.random.default_rng(6)
    half = 50.0
    for _ in range(50):
        q, p = rng.uniform(-half + 0.05, half - 0.05, 2), rng.normal(0, 2, 2)
        want = np.zeros(2)
        for axis in range(2):
            for side in (-1, 1):
                qb, pb = q.copy(), p.copy()
                qb[axis], pb[axis] = side * half, 0.0
                want += reference_beta(q, p, qb, pb)
        np.testing.assert_allclose(run_obstacles(q, p, arena_with(1.0, 2 * half)), want,
                                   atol=1e-10)  # fmt: skip


def test_beta_term_pushes_away_and_vanishes_beyond_the_sensing_range():
    arena = arena_with(balls=[(np.zeros(3), 10.0)])
    at_rest = np.zeros(2)
    near = run_obstacles(np.array([12.0, 0.0]), at_rest, arena)
    assert near[0] > 0 and abs(near[1]) < 1e-12
    far = run_obstacles(np.array([10.0 + 1.2 * CFG.obstacle_clearance + 0.01, 0.0]), at_rest, arena)
    assert np.all(far == 0.0)
    inside = run_obstacles(np.array([9.0, 0.0]), at_rest, arena)  # wrong side: pushed out
    assert inside[0] > 0


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 9999), st.floats(1, 10), st.floats(0.1, 5),
       st.tuples(st.floats(-50, 50), st.floats(-50, 50)))  # fmt: skip
def test_obstacle_term_is_equivariant(seed, radius, gap, shift):
    rng = np.random.default_rng(seed)
    centre, p = rng.uniform(-20, 20, 2), rng.normal(0, 2, 2)
    direction = rng.normal(size=2)
    assume(np.linalg.norm(direction) > 1e-3)
    q = centre + (radius + gap) * direction / np.linalg.norm(direction)
    rot, shift = random_rotation(seed, 2), np.array(shift)

    def term(q, p, c):
        return run_obstacles(q, p, arena_with(balls=[(np.append(c, 0.0), radius)]))

    base = term(q, p, centre)
    np.testing.assert_allclose(term(q + shift, p, centre + shift), base, atol=1e-9)
    np.testing.assert_allclose(term(rot @ q, rot @ p, rot @ centre), rot @ base, atol=1e-9)


# bounded gamma: the approach speed stays near c1 / c2 = 0.87 m/s (see docs/model.md 9b)
OBSTACLE_RUN = ['controller.gamma="bounded"', "controller.c1=3", "run.record_interval=0.01"]


def test_a_sphere_on_the_path_is_never_entered_and_the_target_is_reached():
    """The obstacle sits on the straight line from the flock to the target."""
    traj = simulate("olfati2006", ['arena.obstacles=[{centre=[75.0, 50.0], radius=15.0}]',
                                   "run.duration=400", *OBSTACLE_RUN], metrics=False)  # fmt: skip
    assert obstacle_clearance(traj).values.min() > 0.0  # every step is recorded
    centroid = traj.pos.values[-1].mean(axis=0)
    assert np.linalg.norm(centroid - [150.0, 100.0]) < 2.0


def test_a_cylinder_in_3d_is_never_entered():
    traj = simulate("olfati2006", ["run.dims=3", "mission.target=[150.0, 100.0, 0.0]",
                                   'arena.obstacles=[{shape="cylinder", centre=[75.0, 50.0], '
                                   "radius=15.0}]", "run.duration=150", *OBSTACLE_RUN],
                    metrics=False)  # fmt: skip
    assert obstacle_clearance(traj).values.min() > 0.0


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_arena_walls_keep_the_flock_inside(shape):
    traj = simulate("olfati2006", [f'arena.shape="{shape}"', "arena.size=90",
                                   'mission.kind="none"', "swarm.speed=4", "run.duration=60",
                                   "run.record_interval=0.01"], metrics=False)  # fmt: skip
    assert phi_wall(traj).values.max() == 0.0
    reach = np.abs(traj.pos.values[..., :2]).max() if shape == "square" else (
        np.linalg.norm(traj.pos.values[..., :2], axis=-1).max())  # fmt: skip
    assert reach > 45.0 - 1.2 * CFG.obstacle_clearance  # they did meet the wall


@pytest.mark.parametrize(
    ("preset", "overrides", "field"),
    [("default", [], "arena.obstacles.*olfati_saber, implicit_leaders"),
     ("olfati2006", ["run.dims=3", "mission.target=[1.0, 1.0, 1.0]"],
      r"arena.obstacles\[0\].centre"),
     ("olfati2006", ['arena.obstacles=[{centre=[0.0, 0.0], radius=5.0}]'],
      r"arena.obstacles\[0\].*starts inside")],
)  # fmt: skip
def test_bad_obstacles_are_config_errors(preset, overrides, field):
    base = ["arena.obstacles=[{centre=[75.0, 50.0], radius=15.0}]"]
    with pytest.raises(ConfigError, match=field):
        sc = load_scenario(preset, base + overrides)
        simulate(sc, metrics=False)  # a drone starting inside is found at the start
