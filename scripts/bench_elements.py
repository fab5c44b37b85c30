"""Benchmark: the cost of the suspension force elements (issue: at most 1.2x the baseline's
microseconds per step with every element on).

One 30 km/h bump run of each car, the rollout alone, best of N interleaved repeats (the machine
is shared: the best is the least disturbed). Run: taskset -c 0 python scripts/bench_elements.py
"""

import copy
import sys

from ridesim.params import load_raw, validate
from ridesim.sim.simulate import SimConfig, simulate
from roads.spec import RoadSpec


def cars() -> dict:
    curves = load_raw("baseline_curves")
    tables = copy.deepcopy(curves)
    for axle in ("front", "rear"):
        for key in ("top_mount", "recession"):
            tables[axle].pop(key, None)
    return {"baseline": validate(load_raw("baseline")), "tables and stops": validate(tables),
            "baseline_curves (every element)": validate(curves)}


def main(repeats: int = 7) -> None:
    road = RoadSpec().build()
    cfg = SimConfig(speed_kmh=30.0)
    best = {}
    vehicles = cars()
    for _ in range(repeats):
        for name, v in vehicles.items():
            r = simulate(v, road, cfg)
            assert r.ok, r.error
            best[name] = min(best.get(name, 1e9), 1e6 * r.wall_time_s / r.steps)
    base = best["baseline"]
    for name, us in best.items():
        print(f"{name:34s} {us:6.2f} us/step  {us / base:5.2f}x")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
