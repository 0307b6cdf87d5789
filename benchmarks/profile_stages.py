"""Where a run's time goes: thread CPU time per stage of the step, over a whole run.

numba has no profiler, so this runs a copy of ``step.advance``'s loop whose stages are the
library's own kernels, bracketed by ``clock_gettime(CLOCK_THREAD_CPUTIME_ID)`` (called from
compiled code through ctypes, about 0.5 us a call: at N = 100 that adds ~5 ns per
agent-step to every stage). Single thread, no prefetch: the outer-noise and GPS draws
(numpy) are timed apart. CPU time, not wall time, so other jobs on the machine matter less.
Counters: refreshes, Verlet rebuilds, mean Verlet pairs, mean neighbours in range.

    .venv/bin/python benchmarks/profile_stages.py olfati2006 --set run.duration=60
    .venv/bin/python benchmarks/profile_stages.py default --set swarm.count=10000 \\
        --set arena.size=4600 --set swarm.extent=2000 --set run.duration=2 \\
        --set 'comms.link="sinr"'
"""

from __future__ import annotations

import argparse
import ctypes
import json
import time

import numpy as np
from numba import literally, njit

from skyflock.config import load_scenario
from skyflock.record.recording import ACC_SIZE
from skyflock.sim import controllers, step
from skyflock.sim import run as loop
from skyflock.sim.collisions import collision_candidates, count_collisions, needs_rebuild
from skyflock.sim.comms import SINR, new_link_state, schedule_frame
from skyflock.sim.init import arena_array, initial_state, mission_array

_clock = ctypes.CDLL("libc.so.6").clock_gettime
_clock.argtypes = [ctypes.c_int, ctypes.c_void_p]
_clock.restype = ctypes.c_int
STAGES = ("sense (GPS, broadcast)", "grid", "schedule (sinr)", "refresh (views, controller)",
          "vehicle", "outer noise", "positions", "Verlet check", "Verlet rebuild",
          "collision count")  # fmt: skip


@njit
def cpu_ns():
    """Thread CPU time in ns."""
    buf = np.empty(2, np.int64)
    _clock(3, buf.ctypes.data)  # CLOCK_THREAD_CPUTIME_ID
    return buf[0] * 1_000_000_000 + buf[1]


_LOOPS: dict = {}


def timed_loop(ident):
    """``step.advance`` with a CPU clock around each stage (no faults, wind, estimator,
    battery or moving target: the profiled cases use none); one compilation per controller."""
    if ident not in _LOOPS:
        _LOOPS[ident] = _timed_loop(ident)
    return _LOOPS[ident]


def _timed_loop(ident):

    @njit
    def chunk(model, links, st, link_state, k0, n_steps, params, arena, mission, noise, gps,
              ii, jj, acc, spent, counts):  # fmt: skip
        core, cp = model.core, model.collisions
        used = 0
        for s in range(n_steps):
            k = k0 + s
            t = cpu_ns()
            used = step.sense(core, model.gps, st, k, gps, used)
            t, spent[0] = cpu_ns(), spent[0] + cpu_ns() - t
            if k % core.refresh_steps == 0:
                refresh = k // core.refresh_steps
                sent_pos, sent_vel, grid = step.refresh_view(core, st, refresh)
                t, spent[1] = cpu_ns(), spent[1] + cpu_ns() - t
                if links is not None and links.link == SINR:
                    schedule_frame(core, links, link_state, st, refresh)
                t, spent[2] = cpu_ns(), spent[2] + cpu_ns() - t
                got = step.refresh_agents(literally(ident), core, links, link_state, st,
                                          sent_pos, sent_vel, grid, 0, st.pos.shape[0],
                                          refresh, params, arena, mission,
                                          st.command)  # fmt: skip
                step.count_links(acc, got[0], got[1], got[2], got[3])
                t, spent[3] = cpu_ns(), spent[3] + cpu_ns() - t
                counts[0] += 1
            step.vehicle_step(model.vehicle, st)
            t, spent[4] = cpu_ns(), spent[4] + cpu_ns() - t
            if noise.shape[0] > 0:
                step.outer_noise(core, st, noise[s])
            t, spent[5] = cpu_ns(), spent[5] + cpu_ns() - t
            step.move_positions(core, st)
            step.copy_into(st.vel, st.new_vel)
            t, spent[6] = cpu_ns(), spent[6] + cpu_ns() - t
            rebuild = needs_rebuild(cp, st)
            t, spent[7] = cpu_ns(), spent[7] + cpu_ns() - t
            if rebuild:
                ii, jj = collision_candidates(cp, st)
                counts[1] += 1
            t, spent[8] = cpu_ns(), spent[8] + cpu_ns() - t
            count_collisions(cp, st, ii, jj, acc, (k + 1) * cp.dt)
            spent[9] += cpu_ns() - t
            counts[2] += ii.shape[0]
        return ii, jj

    return chunk


def profile(sc) -> dict:
    """Run ``sc`` once (single thread) and return ns per agent-step of each stage."""
    model = step.build_model(sc)
    st = initial_state(sc, model)
    spec = controllers.for_scenario(sc)
    params = controllers.agent_params(sc)
    arena, mission = arena_array(sc), mission_array(sc)
    n, dim = st.pos.shape
    every = round(sc.run.record_interval / sc.run.dt)
    chunks = loop.chunk_plan(sc.steps, every, max(1, loop.NOISE_BUDGET // (n * dim)), sc.steps)
    ii, jj = collision_candidates(model.collisions, st)
    acc = np.zeros(ACC_SIZE, dtype=np.int64)
    link_state = new_link_state(model.links, n)
    chunk = timed_loop(spec.ident)
    spent, counts = np.zeros(len(STAGES), np.int64), np.zeros(3, np.int64)
    draws = loop._noise_chunks(sc, model.core, chunks, n, dim)
    draw_s, cpu0 = 0.0, time.thread_time()
    for k, n_steps in chunks:
        t0 = time.thread_time()
        noise, gps = next(draws)[:2]
        draw_s += time.thread_time() - t0
        ii, jj = chunk(model, model.links, st, link_state, k, n_steps, params, arena, mission,
                       noise, gps, ii, jj, acc, spent, counts)  # fmt: skip
        if link_state is not None and link_state.report[0] > 0:
            raise SystemExit("the neighbour table grew: not handled by this profiler")
    cpu = time.thread_time() - cpu0
    steps = n * sc.steps
    per = {name: spent[i] / steps for i, name in enumerate(STAGES)}
    per["noise draws (numpy)"] = draw_s / steps * 1e9
    per["Python, chunk calls"] = (cpu - spent.sum() / 1e9 - draw_s) / steps * 1e9
    per["total"] = cpu / steps * 1e9
    return {"N": n, "steps": sc.steps, "cpu_s": round(cpu, 3), "refreshes": int(counts[0]),
            "verlet_rebuilds": int(counts[1]), "mean_verlet_pairs": counts[2] / sc.steps,
            "mean_in_range": acc[0] / max(1, acc[2]) / n,
            "ns_per_agent_step": {k: round(v, 1) for k, v in per.items()}}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("preset")
    ap.add_argument("--set", action="append", default=[], dest="extra")
    args = ap.parse_args()
    sc = load_scenario(args.preset, args.extra)
    profile(load_scenario(args.preset, [*args.extra, f"run.duration={sc.run.record_interval}"]))
    print(json.dumps(profile(sc), indent=1))


if __name__ == "__main__":
    main()
