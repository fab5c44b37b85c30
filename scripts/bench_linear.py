"""Benchmark: the 7-DOF model as a screen (linear issue target: 10,000 designs in < 1 s, one core).

Run: taskset -c 0 python scripts/bench_linear.py
"""

import time

import numpy as np

from ridesim.linear import LinearCar, batch_rms, random_road_rms
from ridesim.model.build import build_car
from ridesim.params import load_vehicle


def main():
    p = LinearCar.from_car(build_car(load_vehicle("baseline")))
    factors = np.random.default_rng(0).uniform(0.5, 2.0, (10_000, 4))
    batch_rms(p, factors[:100], "C", 50.0)  # warm up
    best = min(_timed(lambda: batch_rms(p, factors, "C", 50.0)) for _ in range(3))
    single = min(_timed(lambda: random_road_rms(p, "C", 50.0)) for _ in range(5))
    print(f"batch_rms, 10,000 designs, class C, 50 km/h: {best:.3f} s  (target < 1 s: {1 / best:.2f}x)")
    print(f"designs per second                          : {10_000 / best:,.0f}")
    print(f"one full 7-DOF random-road RMS (400 lines)  : {1000 * single:.1f} ms")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
