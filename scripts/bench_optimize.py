"""Benchmark: the optimiser's throughput targets (issue 22) and what one evaluation costs.

By default prints, on this machine, against the targets (baseline car, the study's problem):
  - the study scale (``--pop 100 --gens 50 --workers 2 --seed 1``) end to end through
    ``run_optimization`` (what ``ridesim optimize --no-report`` runs: screen, generations,
    results, plots, the three-stage run's linkage re-evaluation included) for the plain linkage
    run, the screened one (``--screen linear``) and the three-stage one (``--screen linear
    --suspension-model reduced``: NSGA-II on the reduced tier at 2 ms, the final Pareto set and
    the explored front re-evaluated on the linkage); target <= 120 s, stretch 60 s;
  - the hypervolume of each run's linkage-evaluated front (best.json ``indicator.hypervolume``,
    ridesim.optimize.indicator: every feasible linkage evaluation of the run, normalised by the
    baseline, reference 1.1) and its ratio to the plain run's; target >= 1 (the same seed);
  - the marginal wall time per evaluation at ``--pop 40`` on 2 workers: the seconds of
    generations 3 to 6 (history.json) over their 160 evaluations, so the start-up, the first
    generations and the results are left out, for the plain and the three-stage run (whose
    generations are the reduced tier's); target <= 20 ms.
The machine is shared and noisy; each figure is one run, and the machine's load (each of the
workers' processes running a spin loop at once, against one alone) is printed before and after.
``--quick``: 8 x 2 and 8 x 4 instead (to try the script, seconds not minutes; its numbers say
nothing of the targets). ``--evaluation``: the per-evaluation report instead (ms per evaluation
in one process and its split, the process pool with 1 and 2 workers, the batched rollout).
Run: python scripts/bench_optimize.py [--quick] [--workers 2] [--seed 1] [--out DIR]
     python scripts/bench_optimize.py --evaluation [--former]   (one to three minutes; --former:
     the former default start, static with a 1 s lead, for a before/after on the same machine)
"""

import argparse
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from ridesim.model.build import build_car
from ridesim.optimize import LocalRunner, OptimisationSpec, Settings, evaluate_designs, run_optimization
from ridesim.optimize.problem import design_car
from ridesim.params import load_vehicle, with_suspension_model
from ridesim.sim.simulate import _rollout_chunked, finish_run, prepare_run
from ridesim.sim.steady import steady_start
from ridesim.summary import build_summary

REPEATS = 3
N_DESIGNS = 48
STUDY_EVALUATIONS = 5000
# label -> (--screen, --suspension-model) of each study-scale run; the plain run is the reference
RUNS = {"plain linkage": ("none", "linkage"), "screened": ("linear", "linkage"),
        "three-stage": ("linear", "reduced")}
MARGINAL = ("plain linkage", "three-stage")  # the runs whose marginal cost per evaluation is measured
TARGET_S, STRETCH_S, TARGET_MS = 120.0, 60.0, 20.0


def _spin(_=None) -> float:
    """Seconds of a fixed pure-Python loop (the machine's speed for one process)."""
    t0 = time.perf_counter()
    total = 0
    for i in range(2_000_000):
        total += i * i
    return time.perf_counter() - t0


def machine_load(workers: int) -> float:
    """The speed of each of ``workers`` processes running at once, relative to one alone (1.0: the
    cores are free; a shared machine's neighbours show as less): the context of every wall time."""
    import multiprocessing

    alone = min(_spin() for _ in range(3))
    with multiprocessing.get_context("spawn").Pool(workers) as procs:
        procs.map(_spin, range(workers))  # start them
        together = max(min(procs.map(_spin, range(workers))) for _ in range(3))
    return alone / together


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


def evaluation_report(former: bool = False):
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



def optimise(folder: Path, label: str, pop: int, gens: int, seed: int, workers: int) -> tuple[dict, float, list]:
    """One run as the command line runs it: best.json, its wall time (s) and its history."""
    screen, tier = RUNS[label]
    vehicle = load_vehicle("baseline")
    spec = OptimisationSpec(vehicle if tier == "linkage" else with_suspension_model(vehicle, tier))
    t0 = time.perf_counter()
    best = run_optimization(spec, Settings(pop=pop, gens=gens, seed=seed, workers=workers, screen=screen), folder)
    wall = time.perf_counter() - t0
    return best, wall, json.loads((folder / "history.json").read_text())


def marginal_ms(history: list, first: int = 2) -> float:
    """ms per evaluation of the generations after the ``first`` ones (history.json's seconds)."""
    later = history[first:]
    evaluations = history[-1]["evaluations"] - history[first - 1]["evaluations"]
    return 1000.0 * sum(h["seconds"] for h in later) / evaluations


def targets(root: Path, quick: bool, workers: int, seed: int) -> None:
    """The study-scale runs, the marginal runs, and the table against the targets."""
    (pop, gens), (mpop, mgens) = ((8, 2), (8, 4)) if quick else ((100, 50), (40, 6))
    load_before = machine_load(workers)
    study, marginal = {}, {}
    for label in RUNS:
        study[label] = optimise(root / f"study_{label.replace(' ', '_')}", label, pop, gens, seed, workers)
    for label in MARGINAL:
        marginal[label] = marginal_ms(optimise(root / f"marginal_{label.replace(' ', '_')}", label, mpop, mgens,
                                               seed, workers)[2])
    plain_hv = study["plain linkage"][0]["indicator"]["hypervolume"]
    print(f"cores: {os.cpu_count()}, mujoco {mujoco.__version__}, {workers} workers, seed {seed}"
          + ("; --quick: these sizes say nothing of the targets" if quick else ""))
    print(f"machine: {workers} processes at once each ran at {load_before:.2f} x the speed of one alone before "
          f"the runs, {machine_load(workers):.2f} x after (1.00: free cores; a shared machine's wall times "
          "are only comparable at the same figure)")
    print(f"study scale, pop {pop} x {gens} gens (target <= {TARGET_S:.0f} s, stretch {STRETCH_S:.0f} s; "
          "hypervolume of the linkage-evaluated front >= the plain run's):")
    for label, (best, wall, _) in study.items():
        hv, se = best["indicator"]["hypervolume"], best["indicator"]["standard_error"]
        ratio = hv / plain_hv if hv is not None and plain_hv else float("nan")
        tiers = best.get("tiers")
        evals = (f"{tiers['evaluations']['explore']} reduced + {tiers['evaluations']['result']} linkage"
                 if tiers else f"{best['evaluations_stored']} linkage")
        hv_text = "-" if hv is None else f"{hv:.3g} +- {se:.1g}"
        print(f"  {label:<14s} {wall:7.1f} s {'ok' if wall <= TARGET_S else 'over':>4s}"
              f"{' (stretch met)' if wall <= STRETCH_S else '':<14s} HV {hv_text:<18s} x{ratio:6.3f} of plain "
              f"{'ok' if ratio >= 1.0 else 'below':>5s}; {evals} evaluations")
        if tiers and tiers["max_relative_difference"]["overall"] is not None:
            d = tiers["max_relative_difference"]
            print(f"  {'':<14s} largest difference reduced vs linkage {100 * d['overall']:.2f} % "
                  f"({d['overall_objective']}) over {tiers['designs_on_both']} designs")
    print(f"marginal wall time per evaluation, pop {mpop}, generations 3-{mgens} (target <= {TARGET_MS:.0f} ms):")
    for label, ms in marginal.items():
        print(f"  {label:<14s} {ms:6.1f} ms {'ok' if ms <= TARGET_MS else 'over'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes, to try the script")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="keep the runs' folders here (default: a temporary one)")
    ap.add_argument("--evaluation", action="store_true", help="the per-evaluation report instead")
    ap.add_argument("--former", action="store_true", help="with --evaluation: the former start (static, 1 s lead)")
    a = ap.parse_args()
    if a.evaluation:
        evaluation_report(a.former)
        return
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        targets(a.out, a.quick, a.workers, a.seed)
        return
    with tempfile.TemporaryDirectory() as tmp:
        targets(Path(tmp), a.quick, a.workers, a.seed)


if __name__ == "__main__":
    main()
