"""Every tyre model against the ``ringmap`` reference: f1..f12 on the study's bump and on a 20 mm
cleat at 30, 45 and 60 km/h, the ratio to ringmap of the objectives the default is chosen on, the
ringmap passes and each model's microseconds per step.

    python scripts/tyre_decision.py [--models point,envelope,cam,ring,rig] [--speeds 30,45,60]
                                    [--json FILE]

Prints markdown tables (the manual's tyre page and the changelog quote them).
"""

from __future__ import annotations

import argparse
import json
import time

from ridesim.params import load_vehicle
from ridesim.sim.config import SimConfig
from ridesim.sim.simulate import simulate
from ridesim.summary import study_objectives
from roads.courses import make_course
from roads.obstacles import obstacle

CRITERIA = ("f1", "f2", "f5", "f6", "f9", "f10")  # what the default must hold within +-10 % of ringmap
OBSTACLES = {"bump 60 mm": obstacle("trapezoid"), "cleat 20 mm": obstacle("cleat")}


def measure(vehicle, road, model: str, speed: float, scale: dict | None = None) -> dict:
    cfg = SimConfig(speed_kmh=speed, tyre_model=model)
    t0 = time.perf_counter()
    result = simulate(vehicle, road, cfg)
    wall = time.perf_counter() - t0
    if not result.ok:
        return {"ok": False, "error": result.error}
    objectives, _ = study_objectives(result, vehicle, cfg)
    passes = len(result.tyre_passes) if result.tyre_passes else 1
    return {"ok": True, "objectives": objectives, "us_per_step": 1e6 * result.wall_time_s / (result.steps * passes),
            "wall_s": wall, "passes": result.tyre_passes, "lift_off": result.lift_off}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="point,envelope,cam,ring,rig")
    ap.add_argument("--speeds", default="30,45,60")
    ap.add_argument("--vehicle", default="baseline")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    vehicle = load_vehicle(args.vehicle)
    models = args.models.split(",")
    speeds = [float(s) for s in args.speeds.split(",")]
    out = {}
    for name, obs in OBSTACLES.items():
        road = make_course("bump", bump=obs)
        for v in speeds:
            ref = measure(vehicle, road, "ringmap", v)
            row = {"ringmap": ref}
            for model in models:
                row[model] = measure(vehicle, road, model, v)
            out[f"{name} @ {v:g} km/h"] = row
            print(f"\n### {name}, {v:g} km/h (ringmap: {len(ref['passes'] or [])} passes, "
                  f"force residual {100 * ref['passes'][-1]['force_residual']:.2f} %, "
                  f"f1 {ref['objectives']['f1']:.3f} m/s^2)", flush=True)
            print("| model | " + " | ".join(f"{k} ratio" for k in CRITERIA) + " | worst | us/step |")
            print("|---|" + "---|" * (len(CRITERIA) + 2))
            for model in models:
                m = row[model]
                if not m["ok"]:
                    print(f"| {model} | failed: {m['error']} |")
                    continue
                ratios = [m["objectives"][k] / ref["objectives"][k] for k in CRITERIA]
                worst = max(ratios, key=lambda r: abs(r - 1.0))
                print(f"| {model} | " + " | ".join(f"{r:.3f}" for r in ratios) + f" | {worst:.3f} | "
                      f"{m['us_per_step']:.1f} |", flush=True)
            print("| ringmap | " + " | ".join("1" for _ in CRITERIA) + f" | 1 | {ref['us_per_step']:.1f} "
                  f"(x{len(ref['passes'])} passes) |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
