"""The reduced-coordinate suspension against the linkage: convergence and agreement.

For each preset (a MacPherson and a double-wishbone front, both with the twist-beam rear),
the baseline and random designs (factors in [0.5, 2] on the study's four variables) are run on
the study's bump course at 30 km/h with the default tyre model:
- convergence: the reduced tier at 2 ms (500 Hz output: the step must divide the output
  period) against its own 0.5 ms answer, every objective f1..f12 (target: within 1 %);
- agreement: the reduced tier against the linkage, both at a converged 0.25 ms step (target:
  within 2 % on f1..f12), with each design's largest travel, whether a stop engaged and
  whether a wheel lifted off, to show where the two stop agreeing.
Prints one table per preset and writes nothing.
Run: python scripts/reduced_agreement.py [--designs 50] [--presets baseline,baseline_dw]
"""

import argparse
import dataclasses

import numpy as np

from ridesim.names import OBJECTIVE_NAMES
from ridesim.optimize import OptimisationSpec
from ridesim.params import load_vehicle, with_suspension_model
from ridesim.sim.simulate import simulate
from ridesim.summary import build_summary


def run(spec, x, road, tier, timestep_s, rate_hz):
    """(f1..f12, the summary) of one design in one tier at one step, or (None, None) if it failed."""
    cfg = dataclasses.replace(spec.config, timestep_s=timestep_s, output_rate_hz=rate_hz)
    vehicle = with_suspension_model(spec.vehicle_for(x), tier)
    res = simulate(vehicle, road, cfg)
    if not res.ok:
        return None, None
    s = build_summary(res, vehicle, road, cfg)
    return np.array([s["objectives"][o] for o in OBJECTIVE_NAMES]), s


def events(summary) -> str:
    """What the linkage run went through: its largest suspension travel, a stop engaged, the
    longest lift-off."""
    travel = max(a["susp_defl_max_m"] for a in summary["axles"].values())
    stop = any(w["time_on_s"] > 0 for c in (summary.get("stops") or {}).values() for w in c.values())
    lift = max((v["longest_s"] for v in (summary.get("lift_off") or {}).values()), default=0.0)
    return f"travel {1000 * travel:5.1f} mm, lift-off {1000 * lift:4.0f} ms" + (", on a stop" if stop else "")


def main(n_designs: int, presets: list[str]):
    rng = np.random.default_rng(0)
    for preset in presets:
        spec = OptimisationSpec(load_vehicle(preset))
        road = spec.road.build()
        designs = [[1.0] * 4] + rng.uniform(0.5, 2.0, (n_designs - 1, 4)).tolist()
        conv, agree, rows = [], [], []
        for x in designs:
            fine, _ = run(spec, x, road, "reduced", 0.0005, 1000.0)
            coarse, _ = run(spec, x, road, "reduced", 0.002, 500.0)
            red, _ = run(spec, x, road, "reduced", 0.00025, 1000.0)
            lin, s_lin = run(spec, x, road, "linkage", 0.00025, 1000.0)
            if fine is not None and coarse is not None:
                conv.append(np.abs(coarse / fine - 1))
            if red is not None and lin is not None:
                agree.append(np.abs(red / lin - 1))
                rows.append((x, agree[-1].max(), events(s_lin)))
            print(f"  {preset} design {len(rows)}/{len(designs)}", flush=True)
        print(f"\n{preset}: {len(designs)} designs (baseline + random factors in [0.5, 2]), 30 km/h bump course")
        print(f"{'largest |relative difference|, %':34s} " + " ".join(f"{o:>6s}" for o in OBJECTIVE_NAMES) + "    max")
        for label, errs in (("reduced 2 ms vs its 0.5 ms", conv), ("reduced vs linkage at 0.25 ms", agree)):
            worst = np.max(errs, axis=0)
            print(f"{label:34s} " + " ".join(f"{100 * e:6.2f}" for e in worst) + f" {100 * worst.max():6.2f}"
                  f"   ({len(errs)} designs)")
        print("designs by their largest difference (reduced vs linkage), the five largest:")
        for x, err, what in sorted(rows, key=lambda r: -r[1])[:5]:
            print(f"  {np.round(x, 2)}  {100 * err:5.2f} %  {what}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=50)
    ap.add_argument("--presets", default="baseline,baseline_dw")
    args = ap.parse_args()
    main(args.designs, args.presets.split(","))
