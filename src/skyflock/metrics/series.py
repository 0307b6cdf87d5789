"""The per-time metrics of a run from its arrays, in one compiled pass over each record.

``series(sc, pos, vel, active, collision_steps)`` gives, for records (B, N, D), the variables
that ``add_time_series`` adds to a trajectory and ``skyflock run`` writes into trajectory.nc
(``SERIES``, in that order): the order parameters of ``metrics.order`` and the cluster and
distance metrics of ``metrics.graph``, with the lattice energy when ``run.record_energy``
is set. One kernel (``series_sums``) reads each record once for the headings, the distance
outside the arena and the pair scan, so the numbers are those of the separate functions to
the last bit (the same kernels and formulas), and a command loads one cached kernel for all
of them. Nothing here imports xarray: ``skyflock run`` computes the series record by record
as the run goes (``metrics.summary.RunMetrics``).
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from skyflock.config import Scenario
from skyflock.geometry.jit import kernel
from skyflock.metrics.graph import FLOAT_METRICS, INT_METRICS, _snapshot_stats, threads_for
from skyflock.metrics.order import (
    SHAPES,
    coll_ratio,
    corr_of,
    heading_sums,
    mean_speed,
    outside_sums,
    vicsek_of,
    wall_of,
)

# (name, attrs) of the per-time variables, in the order a trajectory holds them
SERIES = (
    ("n_active", {}),
    ("phi_vel", {"units": "m/s"}),
    ("phi_corr", {}),
    ("v_a", {}),
    ("phi_wall", {"units": "m"}),
    ("phi_coll", {}),
    ("energy", {"units": "m^2/s^2"}),  # with run.record_energy only
    *((name, {}) for name in INT_METRICS),
    *((name, {"units": "m"} if name in ("min_distance", "nn_mean", "nn_max") else {})
      for name in FLOAT_METRICS),
)  # fmt: skip


@kernel(nogil=True)
def series_sums(pos, vel, active, radius, period, shape, half, out_i, out_f):
    """Raw sums of records pos, vel (T, N, D) in m, m/s and active (T, N), into out_i (T, 6)
    and out_f (T, 6 + D): active agents, moving agents, then ``graph``'s four counts;
    summed speeds (m/s), summed distance outside the arena (m), then ``graph``'s four
    floats, then the summed unit velocities (D). ``radius`` (m): the cluster links;
    ``period`` (m): the periodic box (0: none); ``shape``, ``half``: the arena as
    ``order.outside_sums`` takes it."""
    count, moving, speed, unit = heading_sums(vel, active)
    outside = outside_sums(pos, active, shape, half)
    for t in range(pos.shape[0]):
        _snapshot_stats(pos[t], vel[t], active[t], radius, period, out_i[t, 2:6],
                        out_f[t, 2:6])  # fmt: skip
        out_i[t, 0], out_i[t, 1] = count[t], moving[t]
        out_f[t, 0], out_f[t, 1] = speed[t], outside[t]
        for a in range(unit.shape[1]):
            out_f[t, 6 + a] = unit[t, a]


def series(
    sc: Scenario,
    pos: np.ndarray,
    vel: np.ndarray,
    active: np.ndarray,
    collision_steps: np.ndarray,
    first: int = 0,
    threads: int | None = None,
    steps: int | None = None,
) -> dict[str, np.ndarray]:
    """The SERIES of records first .. first + B - 1 of a run of ``sc``: {name: (B,)}.

    pos, vel (B, N, D) in m and m/s, active (B, N), collision_steps (B,): the colliding
    pair-steps of each record interval (the trajectory's ``collision_steps``) of ``steps``
    steps (default: the scenario's record_interval / dt). ``energy``
    is there when ``sc.run.record_energy`` is set. From THREADED_MIN_AGENTS agents the
    records are split over ``threads`` threads (default: $SKYFLOCK_THREADS or the usable
    cores); the numbers do not depend on it.
    """
    pos, vel = np.ascontiguousarray(pos), np.ascontiguousarray(vel)
    active = np.ascontiguousarray(active)
    n_t, _, dim = pos.shape
    raw_i = np.zeros((n_t, 6), np.int64)
    raw_f = np.full((n_t, 6 + dim), np.nan)
    arena = sc.arena
    args = (float(sc.comms.range), float(arena.period), SHAPES.get(arena.shape, 0),
            0.5 * arena.size)  # fmt: skip
    threads = threads_for(pos.shape[1], n_t, threads)
    if threads == 1:
        series_sums(pos, vel, active, *args, raw_i, raw_f)
    else:  # records on threads (the kernel releases the GIL); each record is computed alone
        blocks = np.linspace(0, n_t, threads + 1).astype(np.int64)
        with ThreadPoolExecutor(max_workers=threads) as pool:
            jobs = [pool.submit(series_sums, pos[a:b], vel[a:b], active[a:b], *args, raw_i[a:b],
                                raw_f[a:b]) for a, b in itertools.pairwise(blocks)]  # fmt: skip
            for job in jobs:
                job.result()
    count, moving, unit = raw_i[:, 0], raw_i[:, 1], raw_f[:, 6:]
    steps = round(sc.run.record_interval / sc.run.dt) if steps is None else steps
    out = {
        "n_active": count,
        "phi_vel": mean_speed(count, raw_f[:, 0]),
        "phi_corr": corr_of(moving, unit),
        "v_a": vicsek_of(count, unit),
        "phi_wall": wall_of(raw_f[:, 1], count),
        "phi_coll": coll_ratio(np.asarray(collision_steps), count, steps, first),
    }
    if sc.run.record_energy:
        from skyflock.metrics.olfati import lattice_energies

        out["energy"] = lattice_energies(sc, pos, vel, active)
    out |= {name: raw_i[:, 2 + c] for c, name in enumerate(INT_METRICS)}
    out |= {name: raw_f[:, 2 + c] for c, name in enumerate(FLOAT_METRICS)}
    return out
