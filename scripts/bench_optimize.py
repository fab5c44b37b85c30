"""Benchmark: what one optimiser evaluation costs and how designs are evaluated in parallel
(optimisation issue, issue 14).

Prints, for the default model (baseline, 30 km/h bump course, default tyre model and start):
  - ms per evaluation in one process, and its split: build (the optimiser's: the baseline car
    with the design's numbers written into its arrays, ridesim.optimize.problem.design_car; the
    render + compile of build_car is printed beside it), inputs (the coupling's road inputs and
    controls), the steady start, the simulation (rollout) and the post-processing (signals and
    summary);
  - the local process pool with 1 and 2 workers, the parallel efficiency 2 vs 1 (target
    >= 90 %) and the overhead ratio: pool wall x workers / the evaluations' own summed wall
    time (target <= 1.10);
  - the batched alternative: one mujoco.rollout call over a chunk of designs (a list of
    MjModel) on native threads, measured on whole evaluations (build, inputs, start,
    simulation, post-processing: everything but the rollout stays serial Python);
  - the study-scale estimate (5,000 evaluations; target <= 120 s, stretch 60 s).
The machine is shared and noisy: every figure is the minimum over REPEATS runs.
Run: python scripts/bench_optimize.py [--former]   (one to three minutes; --former: the former
default start, static with a 1 s lead, for a before/after on the same machine)
"""

import dataclasses
import os
import sys
import time

import mujoco
import numpy as np
from mujoco import rollout

from ridesim.model.build import build_car
from ridesim.optimize import LocalRunner, OptimisationSpec, evaluate_designs
from ridesim.optimize.problem import design_car
from ridesim.params import load_vehicle
from ridesim.sim.simulate import _rollout_chunked, finish_run, prepare_run
from ridesim.sim.steady import steady_start
from ridesim.summary import build_summary

REPEATS = 3
N_DESIGNS = 48
STUDY_EVALUATIONS = 5000


def timed(fn):
    """Wall time of one call, s."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def split(spec, designs, road):
    """Median time of each part of one evaluation, s."""
    parts = {"build": [], "inputs": [], "steady start": [], "simulation": [], "post-processing": []}
    cfg = spec.config
    full = []
    for x in designs:
        v = spec.vehicle_for(x)
        full.append(timed(lambda v=v: build_car(v, timestep_s=cfg.timestep_s)))
        t0 = time.perf_counter()
        car = design_car(spec, v) or build_car(v, timestep_s=cfg.timestep_s)
        t1 = time.perf_counter()
        setup = prepare_run(v, road, cfg, car)  # inputs, controls and the start
        t2 = time.perf_counter()
        prep = setup.prep
        steady = 0.0
        if setup.start is not None:  # the start's own cost, measured again on the same inputs
            steady = timed(lambda p=prep: steady_start(p.car, p.data.qvel.copy(), p.inputs_at, p.road_control,
                                                       cfg.timestep_s, cfg.output_rate_hz))
        m, d = prep.car.model, prep.data
        t3 = time.perf_counter()
        states, sensordata, stopped = _rollout_chunked(m, d, setup.state0, prep.control, prep.control_spec, cfg, t3)
        t4 = time.perf_counter()
        result = finish_run(setup, states, sensordata, t4 - t3, [], stopped)
        build_summary(result, v, road, cfg)
        t5 = time.perf_counter()
        for key, value in zip(parts, (t1 - t0, t2 - t1 - steady, steady, t4 - t3, t5 - t4)):
            parts[key].append(value)
    return {k: float(np.median(v)) for k, v in parts.items()}, float(np.median(full))


def pool(spec, designs, workers):
    """(wall s, summed evaluation wall s) of the designs on a local pool, chunked as the driver does."""
    runner = LocalRunner(workers)
    try:
        list(runner.map(spec, [[d] for d in designs[: 2 * workers]]))  # start and warm the workers
        n_chunks = min(len(designs), 4 * runner.parallelism)
        chunks = [designs[i::n_chunks] for i in range(n_chunks)]
        best = (np.inf, np.inf)
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            evals = [e for part in runner.map(spec, chunks) for e in part]
            wall = time.perf_counter() - t0
            assert all(e.ok for e in evals)
            best = min(best, (wall, sum(e.wall_s for e in evals)))
        return best
    finally:
        runner.close()


def batched(spec, designs, road, threads, chunk):
    """Whole evaluations with one rollout call per chunk of designs on the native threads of
    ``threads`` (a mujoco.rollout.Rollout); returns the wall time per evaluation, s, and the
    objectives (MuJoCo warnings cannot be told apart per design in one call: none checked)."""
    cfg = spec.config
    objectives = []
    t0 = time.perf_counter()
    for a in range(0, len(designs), chunk):
        part = designs[a : a + chunk]
        vehicles = [spec.vehicle_for(x) for x in part]
        setups = [prepare_run(v, road, cfg, build_car(v, timestep_s=cfg.timestep_s)) for v in vehicles]
        models = [s.prep.car.model for s in setups]
        datas = [mujoco.MjData(models[0]) for _ in range(threads.nthread)]
        states, sensordata = threads.rollout(models, datas, np.array([s.state0 for s in setups]),
                                             np.array([s.prep.control for s in setups]),
                                             control_spec=setups[0].prep.control_spec)
        for i, (s, v) in enumerate(zip(setups, vehicles)):
            result = finish_run(s, states[i : i + 1], sensordata[i : i + 1], 0.0, [])
            objectives.append(build_summary(result, v, road, cfg)["objectives"])
    return (time.perf_counter() - t0) / len(designs), objectives


def main(former: bool = False):
    spec = OptimisationSpec(load_vehicle("baseline"))
    if former:
        spec = dataclasses.replace(spec, config=dataclasses.replace(spec.config, start="static", lead_s=1.0))
    road = spec.road.build()
    designs = np.random.default_rng(0).uniform(0.5, 2.0, (N_DESIGNS, 4)).tolist()
    evaluate_designs(spec, designs[:2])  # warm this process's caches (geometry, road envelopes)
    serial = min(timed(lambda: evaluate_designs(spec, designs)) for _ in range(REPEATS)) / len(designs)
    parts, full_build = split(spec, designs[:16], road)
    pools = {w: pool(spec, designs, w) for w in (1, 2)}
    efficiency = pools[1][0] / (2 * pools[2][0])
    overhead = pools[2][0] * 2 / pools[2][1]
    nthread = 2
    with rollout.Rollout(nthread=nthread) as threads:
        batch = {}
        for chunk in (8, 16):
            batch[chunk] = min(batched(spec, designs, road, threads, chunk)[0] for _ in range(REPEATS))
        _, batch_obj = batched(spec, designs[:8], road, threads, 8)
    reference = evaluate_designs(spec, designs[:8])
    same = all(e.objectives == o for e, o in zip(reference, batch_obj))
    per_eval = {"process pool, 2 workers": pools[2][0] / len(designs),
                **{f"batched rollout, chunks of {c}": t for c, t in batch.items()}}
    best = min(per_eval, key=per_eval.get)
    total = sum(parts.values())

    print(f"cores: {os.cpu_count()}, mujoco {mujoco.__version__}, {N_DESIGNS} designs (factors in [0.5, 2]), "
          f"30 km/h bump run each, {spec.config.tyre_model} tyre, {spec.config.resolved_start} start, "
          f"lead {spec.config.lead} s; minimum of {REPEATS} runs")
    print(f"  one evaluation in this process           : {1000 * serial:6.1f} ms")
    print("  split of one evaluation (median)          : " + ", ".join(
        f"{k} {1000 * v:.1f} ms ({100 * v / total:.0f} %)" for k, v in parts.items()))
    print(f"  build_car (render + compile), for that    : {1000 * full_build:6.1f} ms")
    print(f"  process pool, 1 worker                    : {1000 * pools[1][0] / len(designs):6.1f} ms per evaluation")
    print(f"  process pool, 2 workers                   : {1000 * pools[2][0] / len(designs):6.1f} ms per evaluation")
    print(f"  parallel efficiency 2 vs 1 workers        : {100 * efficiency:5.1f} %   (target >= 90 %)")
    print(f"  overhead ratio (wall x 2 / summed evals)  : {overhead:5.3f}    (target <= 1.10)")
    for c, t in batch.items():
        print(f"  batched rollout, {nthread} threads, chunks of {c:2d} : {1000 * t:6.1f} ms per whole evaluation")
    print(f"  batched objectives equal the pool's        : {same}")
    print(f"  faster: {best}; study scale ({STUDY_EVALUATIONS} evaluations): "
          f"{STUDY_EVALUATIONS * per_eval[best]:.0f} s (target <= 120 s, stretch 60 s)")


if __name__ == "__main__":
    main("--former" in sys.argv[1:])
