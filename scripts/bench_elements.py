"""Benchmark: the cost of the suspension force elements (the target: at most 1.2x the baseline's
microseconds per step with every element on).

Two measures, each the best of N interleaved repeats (the best is the least disturbed):
- per car, from the baseline to every element one group at a time: ``mujoco.rollout`` of 3,000
  steps on the flat road at rest from the settled car, thread CPU time (no road, no tyre passes);
- the baseline, tables and stops, and every element on the 30 km/h bump run, the rollout alone.

Run on one idle core: taskset -c 0 python scripts/bench_elements.py [repeats]
"""

import copy
import sys
import time

import mujoco
import numpy as np
from mujoco import rollout

from ridesim.model.build import build_car, flat_road_ctrl
from ridesim.params import load_raw, validate
from ridesim.sim.simulate import SimConfig, simulate
from roads.spec import RoadSpec

ELEMENTS = ("damper", "jounce_bumper", "rebound_stop", "top_mount", "recession")
STOPS = ("jounce_bumper", "rebound_stop")


def with_elements(*keep: str):
    """baseline_curves with only the named element groups (the rest as the baseline has them)."""
    raw = copy.deepcopy(load_raw("baseline_curves"))
    for axle in ("front", "rear"):
        for key in ELEMENTS:
            if key not in keep:
                raw[axle].pop(key, None)
    return validate(raw)


def cars() -> dict:
    return {"baseline": validate(load_raw("baseline")),
            "damper tables only": with_elements("damper"),
            "stops only": with_elements(*STOPS),
            "damper tables and stops": with_elements("damper", *STOPS),
            "... and the top mounts": with_elements("damper", *STOPS, "top_mount"),
            "... and wheel recession (no top mounts)": with_elements("damper", *STOPS, "recession"),
            "baseline_curves (every element)": with_elements(*ELEMENTS)}


def at_rest(vehicle, steps: int = 3000):
    """A rollout of the settled car on the flat road: (model, data, state, controls)."""
    m = build_car(vehicle).model
    d = mujoco.MjData(m)
    d.ctrl[:] = flat_road_ctrl(m, vehicle)
    for _ in range(500):
        mujoco.mj_step(m, d)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, state, kind)
    return m, d, state[None], np.tile(d.ctrl, (steps, 1))[None]


def main(repeats: int = 15) -> None:
    vehicles = cars()
    runs = {name: at_rest(v) for name, v in vehicles.items()}
    best = dict.fromkeys(runs, np.inf)
    for _ in range(repeats):
        for name, (m, d, state, ctrl) in runs.items():
            t = time.thread_time()
            rollout.rollout(m, d, state, ctrl)
            best[name] = min(best[name], 1e6 * (time.thread_time() - t) / ctrl.shape[1])
    base = best["baseline"]
    print("flat road at rest, mujoco.rollout, thread CPU time")
    for name, us in best.items():
        m = runs[name][0]
        print(f"  {name:42s} nv {m.nv:2d}  actuators {m.nu:2d}  {us:6.2f} us/step  {us / base:5.2f}x")

    road, cfg = RoadSpec().build(), SimConfig(speed_kmh=30.0)
    bump = {k: vehicles[k] for k in ("baseline", "damper tables and stops", "baseline_curves (every element)")}
    best = dict.fromkeys(bump, np.inf)
    for _ in range(max(3, repeats // 2)):
        for name, v in bump.items():
            r = simulate(v, road, cfg)
            assert r.ok, r.error
            best[name] = min(best[name], 1e6 * r.wall_time_s / r.steps)
    base = best["baseline"]
    print("30 km/h bump run, the rollout alone")
    for name, us in best.items():
        print(f"  {name:42s} {us:6.2f} us/step  {us / base:5.2f}x")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 15)
