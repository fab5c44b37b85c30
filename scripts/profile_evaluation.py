"""Profile of one optimiser evaluation: where its wall time goes, per tier.

Evaluates 40 random designs (factors in [0.5, 2], seed 1) of the baseline on the study's 30 km/h
bump in this process, as a worker does (``evaluate_designs``), with timers around its parts: the
design's car (its numbers written into the baseline's compiled model), the run's preparation (the
road, the controls and the steady start), the rollouts (every pass of the tyre model), the
post-processing and the objectives. The linkage at 1 ms and the reduced tier at 2 ms.
Run on one idle core: taskset -c 0 python scripts/profile_evaluation.py
"""

import time

import numpy as np
from mujoco import rollout
from profile_optimize import TIMERS, timed  # this folder's optimisation profile: the same timers

from ridesim.optimize import problem
from ridesim.optimize.problem import OptimisationSpec, evaluate_designs
from ridesim.params import load_vehicle
from ridesim.sim import iterated, runner
from ridesim.sim import simulate as simulate_module
from ridesim.sim.config import SimConfig

NESTED = "  of it: "
PARTS = ("the design's car (numbers written)", "preparation (road, controls, steady start)",
         NESTED + "the steady start", "rollouts (every pass)", "post-processing", "objectives")


def instrument() -> None:
    car, prepare, steady, rollouts, post, objectives = PARTS
    timed(problem, "car_for_numbers", car)
    timed(problem, "study_objectives", objectives)
    for module in (iterated, simulate_module):  # where the runner's steps are called from
        timed(module, "prepare_run", prepare)
        timed(module, "finish_run", post)
    timed(runner, "steady_start", steady)
    timed(rollout, "rollout", rollouts)


def main(designs: int = 40) -> None:
    instrument()
    for tier, step in (("linkage", 0.001), ("reduced", 0.002)):
        vehicle = load_vehicle("baseline").model_copy(update={"suspension_model": tier})
        config = SimConfig(speed_kmh=30.0, timestep_s=step, output_rate_hz=round(min(1000.0, 1.0 / step)))
        spec = OptimisationSpec(vehicle=vehicle, config=config)
        evaluate_designs(spec, [[1.0, 1.0, 1.0, 1.0]])  # the worker's caches (road, baseline car, maps)
        TIMERS.clear()
        xs = np.random.default_rng(1).uniform(0.5, 2.0, (designs, len(spec.variables))).tolist()
        t0 = time.perf_counter()
        evaluations = evaluate_designs(spec, xs)
        wall = time.perf_counter() - t0
        print(f"{tier} at {1000 * step:g} ms: {1000 * wall / designs:.1f} ms per evaluation "
              f"({sum(e.ok for e in evaluations)} of {designs} ok)")
        for key in PARTS:
            print(f"  {key:46s} {1000 * TIMERS.get(key, 0.0) / designs:6.1f} ms")
        rest = wall - sum(s for k, s in TIMERS.items() if not k.startswith(NESTED))
        print(f"  {'the rest (the tyre passes, glue)':46s} {1000 * rest / designs:6.1f} ms")


if __name__ == "__main__":
    main()
