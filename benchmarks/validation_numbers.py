"""Print the measured numbers quoted in docs/validation.md (physics checks and behaviour).

Usage:  python benchmarks/validation_numbers.py      (about a minute on 2 cores)
"""

from __future__ import annotations

import numpy as np

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.metrics import summary
from skyflock.sim.sensing import gps_step, stationary_covariance


def relaxation() -> None:
    base = ["swarm.count=1", 'arena.shape="none"', "sensing.gps_noise=0", "noise.outer=0",
            "comms.delay=0", 'swarm.heading="aligned"', "swarm.speed=0.5", "vehicle.tau=2",
            "run.duration=10", "run.record_interval=0.5"]  # fmt: skip
    traj = simulate(load_scenario("default", base), metrics=False)
    speed = np.linalg.norm(traj.vel.values[:, 0], axis=-1)
    t = traj.time.values
    cont = 4.0 - 3.5 * np.exp(-t / 2.0)
    print(f"relaxation: max |v - continuous closed form| = {np.abs(speed - cont).max():.2e} m/s")


def outer_noise() -> None:
    for dt in (0.01, 0.002):
        sc = load_scenario("default", [
            "swarm.count=2000", 'swarm.placement="grid"', "swarm.extent=20000",
            'arena.shape="none"', "comms.range=0.001", "comms.delay=0", "sensing.gps_noise=0",
            "swarm.speed=0", "vehicle.tau=1e9", "noise.outer=0.2", f"run.dt={dt}",
            "run.duration=2", "run.record_interval=1"])  # fmt: skip
        traj = simulate(sc, metrics=False)
        var = traj.vel.sel(time=2.0).values.var(axis=0)
        print(f"outer noise dt={dt}: Var(v) at t=2 s per axis = {var.round(4)} (2 sigma t = 0.8)")


def gps() -> None:
    rng = np.random.default_rng(5)
    err, rate = np.zeros((4000, 2)), np.zeros((4000, 2))
    gain = np.sqrt(2 * 0.1 * 0.005 * 0.2)
    for _ in range(1500):
        gps_step(err, rate, rng.standard_normal((4000, 2)), 0.2, 0.1, 0.005, gain)
    p = stationary_covariance(0.2, 0.1, 0.005, 0.005)
    print(f"GPS: Var(err) {err.var():.4f} m^2 (exact {p[0, 0]:.4f}), "
          f"Var(rate) {rate.var():.6f} m^2/s^2 (exact {p[1, 1]:.6f})")  # fmt: skip


def behaviour() -> None:
    rows = []
    for seed in range(10):
        s = summary(simulate("default", [f"run.seed={seed}"]))
        rows.append((seed, s["phi_corr"], s["collision_events_total"], s["min_distance_run"],
                     s["n_clusters"], s["fitness"]))  # fmt: skip
    for r in rows:
        print(f"default seed {r[0]}: phi_corr {r[1]:.3f}, collisions {r[2]}, "
              f"min distance {r[3]:.2f} m, clusters {r[4]:.2f}, fitness {r[5]:.3f}")  # fmt: skip
    for seed in (0, 1):
        s = summary(simulate("default", [f"run.seed={seed}", "controller.r0_frict=10"]))
        print(f"default r0_frict=10 seed {seed}: phi_corr {s['phi_corr']:.3f}")
    s = summary(simulate("free"))
    print(f"free seed 0: phi_corr {s['phi_corr']:.3f}, clusters {s['n_clusters']:.2f}")


if __name__ == "__main__":
    relaxation()
    outer_noise()
    gps()
    behaviour()
