"""Benchmark: plain NSGA-II against the screened one (``--screen linear``), by the front indicator.

Runs the optimiser (baseline car, the study's problem: 4 factors, f1..f12 at 30 km/h on the
bump course) as the command line does, and prints one row per run: budget (population x
generations of multibody evaluations), the screen's linear designs and seconds, wall time,
the Monte-Carlo hypervolume of best.json (ridesim.optimize.indicator: objectives / baseline,
reference 1.1, feasible designs only) with its standard error, the hypervolume relative to
the plain study-scale run, and IGD+ against the union front of every run in the table.

  (a) same budget as the plain study-scale run (100 x 50 = 5000): screened >= plain;
  (b) a 5x smaller budget (100 x 10 = 1000): screened >= 95 % of the plain study-scale run;
  plus the plain run at the small budget (what the screen adds) and a 30 s budget (50 x 10).

Throughput of the linear model itself (``--throughput [N]``, default 10^5 designs): seconds for
N random designs in the 0.5-2 box through LinearScreen.evaluate with the compiled kernel (the
default, ``recursion="compiled"``; its first call, which compiles it or loads it from numba's
cache, is timed apart) and with the numpy modal recursion (``recursion="modal"``, the
reference), back to back, per 10^5 designs, their ratio, the largest relative difference in
f1..f12 between them, and the load average (the machine is shared).

Run: python scripts/bench_screen.py [--seeds 1,2] [--workers 2] [--out DIR] [--quick]
(about 15 min on 2 cores; --quick: tiny budgets, to try the script). With --out, a run already
finished there by an earlier call is replayed from its store (nothing simulated) and keeps the
wall time it took then.
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from ridesim.names import CONSTRAINT_NAMES, OBJECTIVE_NAMES
from ridesim.optimize import OptimisationSpec, Settings, run_optimization
from ridesim.optimize.indicator import igd_plus, nondominated
from ridesim.params import load_vehicle


def cases(quick: bool, seeds: list[int], study_seeds: list[int]) -> list[tuple[str, str, int, int, int]]:
    """(label, screen, pop, gens, seed) of every run, the reference (plain, study scale) first."""
    big, small, fast = ((20, 10), (20, 2), (10, 2)) if quick else ((100, 50), (100, 10), (50, 10))
    out = []
    for seed in study_seeds:
        out += [("study scale", "none", *big, seed), ("study scale", "linear", *big, seed)]
    for seed in seeds:
        out += [("1/5 budget", "none", *small, seed), ("1/5 budget", "linear", *small, seed),
                ("30 s budget", "linear", *fast, seed)]
    return out


def run(spec: OptimisationSpec, folder: Path, screen: str, pop: int, gens: int, seed: int, workers: int) -> dict:
    """One optimisation; best.json with the wall time and the feasible front (normalised)."""
    timing = folder / "bench_wall.json"
    done = timing.exists() and (folder / "best.json").exists()  # a finished run of an earlier call: replayed
    t0 = time.perf_counter()
    best = run_optimization(spec, Settings(pop=pop, gens=gens, seed=seed, workers=workers, screen=screen,
                                           resume=done), folder, progress=False)
    if done:
        best["wall_s"] = json.loads(timing.read_text())["wall_s"]
    else:
        best["wall_s"] = time.perf_counter() - t0
        timing.write_text(json.dumps({"wall_s": best["wall_s"]}))
    base = np.array([best["baseline"]["objectives"][o] for o in OBJECTIVE_NAMES])
    with open(folder / "pareto.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if all(float(r[c]) <= 0 for c in CONSTRAINT_NAMES)]
    best["front"] = np.array([[float(r[o]) for o in OBJECTIVE_NAMES] for r in rows]).reshape(-1, len(base)) / base
    return best


def throughput(spec: OptimisationSpec, n: int) -> None:
    """Seconds for ``n`` designs, compiled kernel against the numpy modal recursion (the
    reference); both on the same machine, back to back."""
    import os

    from ridesim.optimize.screen import LinearScreen

    xs = np.random.default_rng(0).uniform(0.5, 2.0, (n, 4))
    got, seconds = {}, {}
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    for recursion, label in (("compiled", "compiled kernel"), ("modal", "numpy modal (reference)")):
        screen = LinearScreen(spec, recursion=recursion)
        t0 = time.perf_counter()
        screen.evaluate(xs[:64])  # warm: work arrays, imports, the kernel compiled or loaded from its cache
        if recursion == "compiled":
            print(f"compiled kernel: first call {time.perf_counter() - t0:.1f} s (compiling, or loading numba's "
                  "cache)", flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        got[recursion] = screen.evaluate(xs)
        seconds[recursion] = time.perf_counter() - t0
        cpu = time.process_time() - c0  # all of the process's threads (BLAS's too)
        print(f"{label}: {n:,} designs in {seconds[recursion]:.1f} s "
              f"({seconds[recursion] * 1e5 / n:.1f} s per 10^5; {cpu * 1e5 / n:.1f} s of CPU)", flush=True)
    print(f"compiled against numpy modal: {seconds['modal'] / seconds['compiled']:.1f}x faster")
    rel = np.abs(got["compiled"].objectives / got["modal"].objectives - 1).max()
    print(f"largest relative difference in f1..f12, compiled against numpy modal: {rel:.1e}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--throughput", type=int, nargs="?", const=100_000, default=None, metavar="N",
                        help="only time the linear model on N designs (default 10^5), compiled against numpy modal")
    parser.add_argument("--seeds", default="1,2", help="seeds of the small budgets")
    parser.add_argument("--study-seeds", default="1", help="seeds of the study-scale pair (about 12 min each)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="keep the run folders here")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.throughput:
        throughput(OptimisationSpec(load_vehicle("baseline")), args.throughput)
        return
    seeds = [int(s) for s in args.seeds.split(",")]
    study_seeds = [int(s) for s in args.study_seeds.split(",")]
    spec = OptimisationSpec(load_vehicle("baseline"))
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_screen_"))
    rows = []
    for label, screen, pop, gens, seed in cases(args.quick, seeds, study_seeds):
        folder = root / f"{screen}_{pop}x{gens}_seed{seed}"
        best = run(spec, folder, screen, pop, gens, seed, args.workers)
        rows.append((label, screen, pop, gens, seed, best))
        hv = best["indicator"]
        print(f"  done: {label} {screen} {pop}x{gens} seed {seed}: {best['wall_s']:.0f} s, "
              f"hypervolume {hv['hypervolume']:.4g} +- {hv['standard_error']:.2g}", flush=True)
    fronts = [b["front"] for *_, b in rows if b["front"].size]
    union = nondominated(np.vstack(fronts)) if fronts else np.empty((0, len(OBJECTIVE_NAMES)))
    plain = {seed: b["indicator"] for label, screen, _, _, seed, b in rows
             if label == "study scale" and screen == "none"}
    ref = plain[study_seeds[0]]  # for the header
    print()
    print(f"baseline car, {spec.config.speed_kmh:g} km/h bump course, f1..f12, {args.workers} workers; hypervolume "
          f"of objectives / baseline, reference 1.1, {ref['samples']:,} samples, of every feasible design a run "
          f"evaluated (HV) and of its Pareto set (pareto.csv, final population); ratios against the plain "
          f"study-scale run of the same seed (else seed {study_seeds[0]}); IGD+ of the Pareto set against the union "
          f"of the {len(rows)} "
          f"runs' Pareto sets ({union.shape[0]} designs)")
    print()
    print("| budget | screen | pop x gens | multibody evals | seed | screen designs (s) | wall s | HV (+- s.e.) | "
          "vs plain | designs inside | Pareto-set HV | vs plain | inside | IGD+ |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for label, screen, pop, gens, seed, best in rows:
        hv, ref = best["indicator"], plain.get(seed, plain[study_seeds[0]])
        scr = best.get("screen")
        scr_cell = f"{scr['designs']} ({scr['seconds']:.1f})" if scr else "-"
        igd = igd_plus(best["front"], union) if best["front"].size and union.size else float("nan")
        print(f"| {label} | {screen} | {pop} x {gens} | {best['evaluations_stored']} | {seed} | {scr_cell} | "
              f"{best['wall_s']:.0f} | {hv['hypervolume']:.3g} (+- {hv['standard_error']:.1g}) | "
              f"{hv['hypervolume'] / ref['hypervolume']:.3f} | {hv['points']} | "
              f"{hv['pareto_set_hypervolume']:.3g} | "
              f"{hv['pareto_set_hypervolume'] / ref['pareto_set_hypervolume']:.3f} | "
              f"{hv['pareto_set_points']} | {igd:.4f} |")
    print()
    for key, name in (("hypervolume", "HV of every evaluated design"), ("pareto_set_hypervolume", "Pareto-set HV")):
        for label, screen, _, _, seed, best in rows:
            if screen != "linear" or label == "30 s budget":
                continue
            mine = best["indicator"][key]
            if label == "study scale":
                other = plain[seed][key]
                verdict = "PASS" if mine >= other else "FAIL"
                print(f"(a) {name}, seed {seed}: screened {mine:.4g} vs plain {other:.4g} (same budget): {verdict}")
            else:
                ref = plain.get(seed, plain[study_seeds[0]])
                ratio = mine / ref[key] if ref[key] else float("nan")
                print(f"(b) {name}, seed {seed}, 1/5 budget: {100 * ratio:.1f} % of the plain study-scale run: "
                      f"{'PASS' if ratio >= 0.95 else 'FAIL'}")
    json.dump([{"label": label, "screen": screen, "pop": pop, "gens": gens, "seed": seed,
                "wall_s": b["wall_s"], "indicator": b["indicator"], "screen_record": b.get("screen")}
               for label, screen, pop, gens, seed, b in rows], open(root / "bench_screen.json", "w"), indent=2)
    print(f"run folders and bench_screen.json in {root}")


if __name__ == "__main__":
    main()
