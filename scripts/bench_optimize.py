"""Benchmark: evaluating designs in parallel (optimisation issue).

Prints the time per evaluation, the parallel efficiency of the local process pool (2 workers
vs 1, target >= 85 %), and what the alternative, one mujoco.rollout call over a batch of
models on native threads, would give, so the default can be chosen on measurements.
Run: python scripts/bench_optimize.py   (about a minute)
"""

import os
import time

import mujoco
import numpy as np
from mujoco import rollout

from ridesim.optimize import LocalRunner, StudySpec, evaluate_designs
from ridesim.params import load_vehicle
from ridesim.sim.couplings import follower
from ridesim.sim.plan import plan_run


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main():
    spec = StudySpec(load_vehicle("baseline"))
    designs = np.random.default_rng(0).uniform(0.5, 2.0, (48, 4)).tolist()
    evaluate_designs(spec, designs[:2])  # warm the caches of this process
    serial = min(timed(lambda: evaluate_designs(spec, designs)) for _ in range(2)) / len(designs)
    # parts of one evaluation: simulation (native), everything else (Python, serial)
    from ridesim.sim.simulate import simulate
    from ridesim.summary import build_summary

    road_ = spec.road.build()
    sims, posts = [], []
    for x in designs[:16]:
        v = spec.vehicle_for(x)
        t0 = time.perf_counter()
        res = simulate(v, road_, spec.config)
        build_summary(res, v, road_, spec.config)
        sims.append(res.wall_time_s)
        posts.append(time.perf_counter() - t0 - res.wall_time_s)
    single_sim, other = float(np.median(sims)), float(np.median(posts))
    pools = {}
    for workers in (1, 2):
        runner = LocalRunner(workers)
        list(runner.map(spec, [[d] for d in designs[:2 * workers]]))  # start and warm the workers
        chunks = [designs[i::4 * workers] for i in range(4 * workers)]
        pools[workers] = timed(lambda r=runner, c=chunks: [e for part in r.map(spec, c) for e in part])
        runner.close()
    efficiency = pools[1] / (2 * pools[2])

    # the alternative: one rollout call over a list of models, 2 native threads
    road = spec.road.build()
    plan = plan_run(spec.vehicle, road, spec.config)
    n = int(round(plan["t_end_s"] / spec.config.timestep_s)) + 1
    t = np.arange(n) * spec.config.timestep_s
    from ridesim.model.build import build_car

    preps = [follower.prepare(spec.vehicle_for(x), road, spec.config, t, plan,
                               build_car(spec.vehicle_for(x))) for x in designs]
    models = [p.car.model for p in preps]
    datas = [mujoco.MjData(models[0]) for _ in range(2)]
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.array([_state(p, full) for p in preps])
    controls = np.array([p.control for p in preps])
    batch = min(timed(lambda: rollout.rollout(models, datas, states, controls,
                                              control_spec=preps[0].control_spec)) for _ in range(3))
    rollout_per_eval = other + batch / len(designs)  # the rest stays serial Python

    print(f"cores: {os.cpu_count()}, mujoco {mujoco.__version__}, 48 designs, 30 km/h bump run each")
    print(f"  one evaluation in this process         : {1000 * serial:6.1f} ms "
          f"(median simulation {1000 * single_sim:.1f}, build, inputs and post-processing {1000 * other:.1f})")
    print(f"  process pool, 1 worker                  : {1000 * pools[1] / len(designs):6.1f} ms per evaluation")
    print(f"  process pool, 2 workers                 : {1000 * pools[2] / len(designs):6.1f} ms per evaluation")
    print(f"  parallel efficiency 2 vs 1 workers      : {100 * efficiency:5.1f} %   (target >= 85 %)")
    print(f"  rollout batch, 2 threads (simulation)   : {1000 * batch / len(designs):6.1f} ms per evaluation")
    print(f"  rollout route, whole evaluation         : {1000 * rollout_per_eval:6.1f} ms per evaluation "
          "(build, inputs and post-processing stay serial)")
    pick = "process pool" if pools[2] / len(designs) <= rollout_per_eval else "rollout batch"
    print(f"  faster: {pick}; study scale (5,000 evaluations) at this rate: "
          f"{5000 * min(pools[2] / len(designs), rollout_per_eval):.0f} s")


def _state(prep, spec):
    s = np.empty(mujoco.mj_stateSize(prep.car.model, spec))
    mujoco.mj_getState(prep.car.model, prep.data, s, spec)
    return s


if __name__ == "__main__":
    main()
