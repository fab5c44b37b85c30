"""Many-objective suspension optimisation (the study's collaborative optimisation, REFERENCE 1.5).

The driver: a pymoo algorithm (NSGA-II by default) over the problem of
ridesim.optimize.problem, evaluations through the crash-safe store
(ridesim.optimize.store) by an injected runner (local processes or Dask,
ridesim.optimize.runners), the state saved as data after every generation
(ridesim.optimize.state), so ``--resume`` continues a killed run exactly. Progress is
reported through a callback; the command line prints it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ridesim.errors import InputError
from ridesim.io.atomic import folder_lock, write_json_atomic
from ridesim.io.readers import read_json
from ridesim.optimize.decision import write_results
from ridesim.optimize.problem import StudySpec, SuspensionProblem
from ridesim.optimize.runners import DaskRunner, LocalRunner
from ridesim.optimize.state import load_state, mismatches, save_state
from ridesim.optimize.store import EvalStore, Evaluation
from ridesim.summary import vehicle_record

ALGORITHMS = ("nsga2", "nsga3", "unsga3")


class Evaluator:
    """Store-first evaluation of a population: known designs are read, the rest simulated."""

    def __init__(self, spec: StudySpec, store: EvalStore, runner, on_result: Callable | None = None):
        self.spec, self.store, self.runner, self.on_result = spec, store, runner, on_result
        self.simulated = 0

    def __call__(self, xs: np.ndarray) -> list[Evaluation]:
        keys = [self.spec.design_key(x) for x in xs]
        known = self.store.get_many(keys)
        todo, seen = [], set()
        for x, k in zip(xs, keys):
            if k not in known and k not in seen:
                todo.append([float(v) for v in x])
                seen.add(k)
        if todo and self.runner is None:  # rebuilding a saved state: the store must hold them all
            raise InputError(f"--resume: {self.store.path} lacks {len(todo)} designs of the saved generations "
                             "(files from different runs, or a corrupted store)")
        if todo:
            n_chunks = min(len(todo), 4 * self.runner.parallelism)
            chunks = [todo[i::n_chunks] for i in range(n_chunks)]
            for results in self.runner.map(self.spec, chunks):
                for e in results:
                    self.store.put(e)  # committed before anything else happens
                    known[e.key] = e
                    self.simulated += 1
                    if self.on_result:
                        self.on_result(e)
        return [known[k] for k in keys]




def make_algorithm(name: str, pop: int, n_obj: int, seed: int):
    """NSGA-II, or NSGA-III / U-NSGA-III with Riesz s-energy reference directions (one per
    population member), for ``n_obj`` objectives."""
    from pymoo.algorithms.moo.nsga2 import NSGA2

    if name == "nsga2":
        return NSGA2(pop_size=pop)
    from pymoo.util.ref_dirs import get_reference_directions

    ref_dirs = get_reference_directions("energy", n_obj, pop, seed=seed)
    if name == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3

        return NSGA3(ref_dirs=ref_dirs, pop_size=pop)
    from pymoo.algorithms.moo.unsga3 import UNSGA3

    return UNSGA3(ref_dirs=ref_dirs, pop_size=pop)


@dataclass
class Settings:
    """How the optimisation runs (the problem itself is the StudySpec)."""

    pop: int = 100
    gens: int = 50
    algorithm: str = "nsga2"
    seed: int = 1
    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    weights: tuple[float, ...] | None = None  # pseudo-weights for the compromise (equal if None)

    def check(self, n_obj: int) -> Settings:
        """Validate the settings (InputError names the option and its range)."""
        if not (4 <= self.pop <= 10000):
            raise InputError(f"--pop = {self.pop}: allowed range [4, 10000]")
        if self.algorithm in ("nsga3", "unsga3") and self.pop < n_obj:
            raise InputError(f"--pop = {self.pop}: {self.algorithm} needs at least one reference direction per "
                             f"objective, so a population >= {n_obj} (the number of objectives)")
        if not (1 <= self.gens <= 10000):
            raise InputError(f"--gens = {self.gens}: allowed range [1, 10000]")
        if self.algorithm not in ALGORITHMS:
            raise InputError(f"--algorithm: {self.algorithm!r} unknown (allowed {', '.join(ALGORITHMS)})")
        if self.workers is not None and not (1 <= self.workers <= 256):
            raise InputError(f"--workers = {self.workers}: allowed range [1, 256]")
        if self.weights is not None and (len(self.weights) != n_obj or min(self.weights) < 0
                                         or sum(self.weights) <= 0):
            raise InputError(f"--weights: need {n_obj} non-negative numbers, not all zero")
        return self


@dataclass
class GenerationStats:
    """What one generation did (history.json, progress, convergence plot)."""

    gen: int
    evaluations: int
    simulated: int
    feasible_share: float
    best: dict[str, float]
    seconds: float
    front: list[list[float]] = field(default_factory=list)  # feasible nondominated F of the population


def _population_stats(spec, algorithm, gen, evaluator, sims_before, seconds) -> GenerationStats:
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    pop = algorithm.pop
    f, g = pop.get("F"), pop.get("G")
    feasible = np.all(g <= 0, axis=1)
    front = []
    if feasible.any():
        ff = f[feasible]
        front = ff[NonDominatedSorting().do(ff, only_non_dominated_front=True)].tolist()
    best = {o: float(np.min(f[feasible, i])) if feasible.any() else float("nan")
            for i, o in enumerate(spec.objectives)}
    return GenerationStats(gen, int(algorithm.evaluator.n_eval), evaluator.simulated - sims_before,
                           float(feasible.mean()), best, seconds, front)


def _study_record(spec: StudySpec, settings: Settings) -> dict:
    return {"vehicle": vehicle_record(spec.vehicle), "road": asdict(spec.road),
            "config": asdict(spec.config), "variables": list(spec.variables), "bounds": [spec.lower, spec.upper],
            "objectives": list(spec.objectives), "pop": settings.pop, "gens": settings.gens,
            "algorithm": settings.algorithm, "seed": settings.seed,
            "weights": list(settings.weights) if settings.weights else None}


def run_optimization(spec: StudySpec, settings: Settings, out: Path,
                     progress: Callable[[str], None] | None = None) -> dict:
    """Run (or resume) an optimisation into ``out``; returns the decision summary (best.json).

    ``progress`` receives one line of text per event (a generation done, a resume); the
    library prints nothing itself.
    """
    report = progress or (lambda line: None)
    spec.check()
    settings.check(len(spec.objectives))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        state_path, store_path, study_path = out / "checkpoint.npz", out / "evaluations.sqlite", out / "study.json"
        record = _study_record(spec, settings)
        state = None
        resuming = study_path.exists()
        if resuming:
            if not settings.resume:
                raise InputError(f"--out {out}: holds an optimisation already; pass --resume to continue "
                                 "it, or choose a new folder")
            if read_json(study_path, "ridesim study.json") != json.loads(json.dumps(record)):
                raise InputError(f"--resume: the options differ from the run in {out} (see its study.json)")
            if state_path.exists():
                state = load_state(state_path)
        # every file is checked (and the state rebuilt from the store) before anything is written
        algorithm = make_algorithm(settings.algorithm, settings.pop, len(spec.objectives), settings.seed)
        # a cluster that cannot be reached is refused before the store is touched
        runner = DaskRunner(settings.scheduler) if settings.scheduler else LocalRunner(settings.workers)
        store = None
        try:
            store = EvalStore(store_path, must_exist=state is not None)
            evaluator = Evaluator(spec, store, None)
            algorithm.setup(SuspensionProblem(spec, evaluator), termination=("n_gen", settings.gens),
                            seed=settings.seed, verbose=False)
            history: list[GenerationStats] = []
            if state is not None:
                _replay(algorithm, spec, evaluator, history, int(state["generations"]), state_path)
                report(f"resumed after generation {len(history)} ({store.count()} evaluations stored)")
            write_json_atomic(study_path, record)
            store.begin_session()
            evaluator.runner = runner
            baseline = evaluator(np.ones((1, len(spec.variables))))[0]
            if not baseline.ok:
                report(f"baseline design failed: {baseline.error}")
            t_start = time.perf_counter()
            done_before = len(history)
            while algorithm.has_next():
                t0, sims = time.perf_counter(), evaluator.simulated
                algorithm.next()
                stats = _population_stats(spec, algorithm, algorithm.n_gen - 1, evaluator, sims,
                                          time.perf_counter() - t0)
                history.append(stats)
                save_state(state_path, len(history), algorithm)
                per_gen = (time.perf_counter() - t_start) / (len(history) - done_before)
                eta = per_gen * (settings.gens - stats.gen)
                report(f"gen {stats.gen:3d}/{settings.gens} evals {stats.evaluations:5d} "
                       f"(+{stats.simulated:3d}) feasible {100 * stats.feasible_share:3.0f}% "
                       f"{stats.seconds:5.1f} s/gen ETA {eta:5.0f} s")
            result = algorithm.result()
            summary = write_results(out, spec, settings, result, baseline, history, store, evaluator)
        finally:
            runner.close()
            if store is not None:
                store.close()
    return summary


def _replay(algorithm, spec, evaluator, history, generations: int, state_path: Path) -> None:
    """Re-run ``generations`` generations from the store alone (bit-identical: same seed, same
    draws, same objectives), then check the result against the saved state."""
    for _ in range(generations):
        if not algorithm.has_next():
            break
        algorithm.next()
        history.append(_population_stats(spec, algorithm, algorithm.n_gen - 1, evaluator, 0, 0.0))
    differ = mismatches(load_state(state_path), algorithm)
    if len(history) != generations or differ:
        raise InputError(f"--resume: {state_path} does not match {evaluator.store.path} (rebuilt from the "
                         f"store, it differs in {differ or 'the generation count'}); files from "
                         "different runs, or a corrupted store")
