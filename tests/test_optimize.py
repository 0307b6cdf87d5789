"""PSO and CMA-ES through the Dask executor: they improve the fitness, and resume replays."""

from __future__ import annotations

import json

import pytest

from skyflock.errors import ConfigError
from skyflock.optimize import (
    MIN_GENERATIONS,
    Problem,
    check_budget,
    check_fitness,
    optimize,
    parse_param,
    population,
    resume,
    stale_evaluations,
)

SPEED = "-(phi_vel - 3)**2"  # best: a mean speed of 3 m/s
# A smooth, deterministic problem: one drone alone (no arena, noise or delay) for 20 s with
# the rotary-wing power model. Its steady speed phi_vel is v_flock and the energy it uses
# grows with the profile power P0, so the fitness has one maximum, near v_flock = 3 m/s and
# P0 = 72 W (E = 20 s (P0 + 77 W) = 3000 J).
ALONE = ("swarm.count=1", 'arena.shape="none"', "sensing.gps_noise=0", "noise.outer=0",
         "comms.delay=0", 'swarm.heading="aligned"', "run.duration=20",
         'vehicle.power_model="rotary_wing"')  # fmt: skip
SPEED_AND_ENERGY = "-(phi_vel - 3)**2 - ((energy_used_mean_J - 3000) / 400)**2"


def _problem(name: str, budget: int) -> Problem:
    return Problem("tiny", ("run.duration=10",), (parse_param("controller.v_flock=1:8"),),
                   SPEED, name, budget, 1, 3, 2, 4 if name == "pso" else None)  # fmt: skip


def _fitness(directory) -> list[float]:
    files = sorted((directory / "evaluations").glob("*.json"))
    return [json.loads(f.read_text())["fitness"] for f in files]


@pytest.mark.parametrize("name", ["pso", "cma"])
def test_optimizers_improve_the_fitness_over_their_budget(tmp_path, name):
    best = optimize(_problem(name, 12), tmp_path, workers=2)
    fitness = _fitness(tmp_path)
    assert len(fitness) == 12
    assert best["fitness"] == max(fitness) > max(fitness[:2])  # better than the first batch
    assert abs(best["params"]["controller.v_flock"] - 3.5) < 1.5
    assert (tmp_path / "best.toml").read_text().count("v_flock") == 1
    assert (tmp_path / "convergence.png").stat().st_size > 0


def test_cma_beats_random_search_with_the_same_budget(tmp_path):
    """CMA-ES against nevergrad's RandomSearch with the same 24 evaluations and the same seed
    tree (the problem's seed seeds the parametrisation and the replicate runs). On this
    problem CMA-ES found the better maximum for every seed 0-11 tried when this test was
    written."""
    params = (parse_param("controller.v_flock=1:8"), parse_param("vehicle.profile_power=20:200"))
    best = {}
    for name in ("cma", "random"):
        problem = Problem("default", ALONE, params, SPEED_AND_ENERGY, name, 24, 1, 0, 2)
        best[name] = optimize(problem, tmp_path / name, workers=2)
        assert len(_fitness(tmp_path / name)) == 24
    assert best["cma"]["fitness"] > best["random"]["fitness"]
    assert abs(best["cma"]["params"]["controller.v_flock"] - 3.0) < 0.2
    assert abs(best["cma"]["params"]["vehicle.profile_power"] - 72.0) < 8.0


def test_resume_continues_without_re_evaluating(tmp_path):
    short, full = tmp_path / "short", tmp_path / "full"
    optimize(_problem("cma", 6), short, workers=2)
    stamps = {f.name: f.stat().st_mtime_ns for f in (short / "evaluations").iterdir()}
    resume(short, budget=10, workers=2)
    after = {f.name: f.stat().st_mtime_ns for f in (short / "evaluations").iterdir()}
    assert len(after) == 10 and all(after[k] == v for k, v in stamps.items())
    optimize(_problem("cma", 10), full, workers=2)
    assert _fitness(short) == _fitness(full)  # the same run as without the interruption
    assert stale_evaluations(short) == 0  # every evaluation names this code
    first, second = sorted((short / "evaluations").iterdir())[:2]
    older = json.loads(first.read_text()) | {"codes": ["skyflock 0.1.0, sources 0"]}
    first.write_text(json.dumps(older))
    before_codes = json.loads(second.read_text())
    del before_codes["codes"]  # as evaluations were recorded before they kept their code
    second.write_text(json.dumps(before_codes))
    assert stale_evaluations(short) == 2


@pytest.mark.parametrize(
    ("make", "field"),
    [(lambda: parse_param("controller.p_rep=a:b"), "--param"),
     (lambda: parse_param("controller.p_rep=0:1", log=True), "--log-param"),
     (lambda: check_fitness("__import__('os').getcwd()"), "--fitness"),
     (lambda: check_fitness("phi_corr +"), "--fitness")],
)  # fmt: skip
def test_bad_optimisation_input_is_a_config_error(make, field):
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.field.startswith(field)


def test_unknown_parameter_path_is_a_config_error(tmp_path):
    problem = Problem("tiny", (), (parse_param("controller.speediness=1:2"),))
    with pytest.raises(ConfigError, match="speediness"):
        optimize(problem, tmp_path)


def test_a_budget_of_fewer_than_a_few_generations_is_refused(tmp_path):
    """nevergrad's PSO evaluates its 40 random initial particles first: a budget of 40 (the
    old ``weights`` experiment) never moved a particle. Such a budget is refused in one line
    naming --budget; a population that fits is accepted, and random search has none."""
    params = (parse_param("controller.v_flock=1:8"), parse_param("controller.p_rep=0.05:0.5"))
    pso = Problem("tiny", (), params, SPEED, "pso", 40, 1, 0, 2)
    assert population(pso) == 40
    with pytest.raises(ConfigError) as info:
        optimize(pso, tmp_path / "pso")
    assert info.value.field == "--budget" and "generations of 40" in str(info.value)
    assert not (tmp_path / "pso").exists()  # refused before anything is written
    check_budget(Problem("tiny", (), params, SPEED, "pso", 40, 1, 0, 2, 8))  # 5 generations
    assert population(Problem("tiny", (), params, SPEED, "cma", 20)) == 4  # 4 + floor(ln 2)
    with pytest.raises(ConfigError, match="--budget"):
        check_budget(Problem("tiny", (), params, SPEED, "cma", MIN_GENERATIONS * 4 - 1))
    check_budget(Problem("tiny", (), params[:1], SPEED, "cma", 2))  # 1-D: a (1+1) search
    optimize(Problem("tiny", ("run.duration=2",), params, SPEED, "cma", 6, 1, 0, 1, 2),
             tmp_path / "cma", workers=1)  # a resized CMA-ES runs  # fmt: skip
    assert len(list((tmp_path / "cma" / "evaluations").iterdir())) == 6
    check_budget(Problem("tiny", (), params, SPEED, "random", 4))
    with pytest.raises(ConfigError, match="--population"):
        check_budget(Problem("tiny", (), params, SPEED, "pso", 40, population=1))


def test_pso_moves_its_particles_after_the_first_generation(tmp_path):
    """With 4 particles and 16 evaluations the later generations sit nearer the best point
    than the random first one (the particles converge), which a random search would not."""
    optimize(_problem("pso", 16), tmp_path, workers=1)
    files = sorted((tmp_path / "evaluations").glob("*.json"))
    v = [json.loads(f.read_text())["params"]["controller.v_flock"] for f in files]
    best = v[max(range(16), key=lambda k: _fitness(tmp_path)[k])]
    first = sum(abs(x - best) for x in v[:4]) / 4
    last = sum(abs(x - best) for x in v[-4:]) / 4
    assert last < 0.5 * first
