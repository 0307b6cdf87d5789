"""Where a run's time goes: thread CPU time per stage of the step, over a whole run.

numba has no profiler, so this runs the library's own time loop (``sim.loop.Loop``) with a
timer: ``loop.advance`` then brackets each stage with ``clock_gettime(CLOCK_THREAD_CPUTIME_ID)``
called from compiled code (about 0.5 us a call: at N = 100 that adds ~5 ns per agent-step to
every stage); without a timer the same loop compiles with no clock call. Single thread, no
prefetch: the outer-noise and GPS draws (numpy) are timed apart. CPU time, not wall time, so
other jobs on the machine matter less. Counters: refreshes, table growths and mean
neighbours in range.

    .venv/bin/python benchmarks/profile_stages.py olfati2006 --set run.duration=60
    .venv/bin/python benchmarks/profile_stages.py default --set swarm.count=10000 \\
        --set arena.size=4600 --set swarm.extent=2000 --set run.duration=2 \\
        --set 'comms.link="sinr"'
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from skyflock.config import load_scenario
from skyflock.record.recording import ACC_SIZE
from skyflock.sim import controllers, step
from skyflock.sim import run as runs
from skyflock.sim.collisions import collision_candidates
from skyflock.sim.comms import new_link_state
from skyflock.sim.init import arena_array, initial_state, mission_array
from skyflock.sim.loop import STAGES, Loop


def profile(sc) -> dict:
    """Run ``sc`` once (single thread) and return ns per agent-step of each stage."""
    model = step.build_model(sc)
    st = initial_state(sc, model)
    spec = controllers.for_scenario(sc)
    loop = Loop(spec, model, controllers.agent_params(sc), arena_array(sc), threads=1)
    mission = mission_array(sc)
    n, dim = st.pos.shape
    every = round(sc.run.record_interval / sc.run.dt)
    chunks = runs.chunk_plan(sc.steps, every, max(1, runs.NOISE_BUDGET // (n * dim)), sc.steps)
    ii, jj = collision_candidates(model.collisions, st)
    acc = np.zeros(ACC_SIZE, dtype=np.int64)
    link_state = new_link_state(model.links, n)
    spent = np.zeros(len(STAGES), np.int64)
    draws = runs._noise_chunks(sc, model.core, chunks, n, dim)
    draw_s, growths, cpu0 = 0.0, 0, time.thread_time()
    for k, n_steps in chunks:
        t0 = time.thread_time()
        noise, gps = next(draws)[:2]
        draw_s += time.thread_time() - t0
        table = None if link_state is None else link_state.held_id.shape[1]
        ii, jj, link_state = loop.steps(st, link_state, k, n_steps, mission, noise, gps, ii, jj,
                                        acc, timer=spent)  # fmt: skip
        growths += table is not None and link_state.held_id.shape[1] != table
    cpu = time.thread_time() - cpu0
    steps = n * sc.steps
    per = {name: spent[i] / steps for i, name in enumerate(STAGES)}
    per["noise draws (numpy)"] = draw_s / steps * 1e9
    per["Python, chunk calls"] = (cpu - spent.sum() / 1e9 - draw_s) / steps * 1e9
    per["total"] = cpu / steps * 1e9
    return {"N": n, "steps": sc.steps, "cpu_s": round(cpu, 3), "refreshes": int(acc[2]),
            "table_growths": int(growths), "mean_in_range": acc[0] / max(1, acc[2]) / n,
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
