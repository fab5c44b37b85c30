"""Many-objective suspension optimisation (the study's collaborative optimisation, docs/notes.md#objectives).

The driver: a pymoo algorithm (NSGA-II by default) over the problem of
ridesim.optimize.problem, evaluations through the crash-safe store
(ridesim.optimize.store) by an injected runner (local processes or Dask,
ridesim.optimize.runners), the state saved as data after every generation
(ridesim.optimize.state), so ``--resume`` continues a killed run exactly. Progress is
reported through a callback (``Progress`` events, one line each as text); the command line
prints them.

``--screen linear`` (Settings.screen): before the multibody optimisation, NSGA-II runs on the
7-DOF linear model (ridesim.optimize.screen, the study's scale: 100 x 50 designs, among the
designs it predicts within 1.1 x its baseline in every objective) and its final population is
the multibody NSGA-II's initial population (pymoo ``sampling=``); the multibody optimisation
is otherwise unchanged. Only multibody evaluations are results (the store, pareto.csv,
best.json); the seeds are saved in ``screen.npz`` (as data), so a resume rebuilds exactly the
same algorithm. best.json gets ``indicator`` for every run (ridesim.optimize.indicator: the
Monte-Carlo hypervolume, against 1.1 x the baseline, of every feasible design the run
evaluated and of its Pareto set), and ``screen`` for a screened one.

A vehicle on the reduced tier (``--suspension-model reduced``) makes it a three-stage run
(ridesim.optimize.tiers): the screen, NSGA-II on the reduced tier at ``--explore-timestep``, then
the linkage at the run's own timestep re-evaluates the baseline, the final Pareto set and the
explored front's designs that dominate most (as many as the population); only the linkage's
numbers are results, and best.json's ``tiers`` block holds the reduced numbers of the same
designs and the largest difference between the tiers.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pymoo.core.callback import Callback

from ridesim.errors import InputError
from ridesim.io.atomic import folder_lock, remove_stale_temporaries, write_json_atomic
from ridesim.io.manifest import write_manifest
from ridesim.io.readers import read_json
from ridesim.optimize.decision import compromise, write_results
from ridesim.optimize.indicator import front_indicator
from ridesim.optimize.problem import OptimisationSpec, SuspensionProblem
from ridesim.optimize.runners import DaskRunner, LocalRunner
from ridesim.optimize.state import load_state, mismatches, save_state
from ridesim.optimize.store import EvalStore, Evaluation
from ridesim.optimize.tiers import (
    CONFIRMED_PER_MEMBER,
    Tiers,
    explored_front,
    model_tiers,
    nondominated_designs,
    stage_designs,
    tier_record,
)
from ridesim.summary import vehicle_record

ALGORITHMS = ("nsga2", "nsga3", "unsga3")
SCREENS = ("none", "linear")  # --screen: none (default) or the linear model's NSGA-II as the seeds
PROGRESS_WIDTH = 80  # a progress line fits this many columns


class Evaluator:
    """Store-first evaluation of a population: known designs are read, the rest simulated."""

    def __init__(self, spec: OptimisationSpec, store: EvalStore, runner, on_result: Callable | None = None):
        self.spec, self.store, self.runner, self.on_result = spec, store, runner, on_result
        self.simulated = 0

    def __call__(self, xs: np.ndarray) -> list[Evaluation]:
        keys = self.spec.design_keys(xs)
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


def make_algorithm(name: str, pop: int, n_obj: int, seed: int, sampling: np.ndarray | None = None):
    """NSGA-II, or NSGA-III / U-NSGA-III with Riesz s-energy reference directions (one per
    population member), for ``n_obj`` objectives; ``sampling``: the initial population's
    designs (the screen's seeds) instead of pymoo's random ones."""
    from pymoo.algorithms.moo.nsga2 import NSGA2

    extra = {} if sampling is None else {"sampling": np.asarray(sampling, dtype=float)}
    if name == "nsga2":
        return NSGA2(pop_size=pop, **extra)
    from pymoo.util.ref_dirs import get_reference_directions

    ref_dirs = get_reference_directions("energy", n_obj, pop, seed=seed)
    if name == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3

        return NSGA3(ref_dirs=ref_dirs, pop_size=pop, **extra)
    from pymoo.algorithms.moo.unsga3 import UNSGA3

    return UNSGA3(ref_dirs=ref_dirs, pop_size=pop, **extra)


@dataclass(frozen=True)
class Progress:
    """One progress report of ``run_optimization``: how far a stage is (``screen``: the linear
    model's evaluations; ``multibody``: the optimisation's), its evaluations per second in this
    session and the time left, or a message (stage ``note``). ``str()`` gives the line the
    command line prints, at most PROGRESS_WIDTH columns for a stage."""

    stage: str
    done: int = 0
    total: int = 0
    per_s: float = float("nan")
    eta_s: float = float("nan")
    gen: int = 0
    gens: int = 0
    feasible_share: float = float("nan")
    message: str = ""

    def __str__(self) -> str:
        if self.stage == "note":
            return self.message
        filled = int(round(8 * self.done / self.total)) if self.total else 0
        parts = [f"{self.stage:<9} {self.gen:>4}/{self.gens:<4} [{'#' * filled}{'.' * (8 - filled)}]",
                 f"{_count(self.done):>6}/{_count(self.total):<6}", f"{_rate(self.per_s):>6} ev/s",
                 f"ETA {_clock(self.eta_s)}"]
        if np.isfinite(self.feasible_share):
            parts.append(f"feasible {100 * self.feasible_share:.0f}%")
        line = " ".join(parts)
        while len(line) > PROGRESS_WIDTH and len(parts) > 2:  # the bar and the share go first
            parts.pop()
            line = " ".join(parts)
        return line[:PROGRESS_WIDTH]


def _count(n: int) -> str:
    return str(n) if n < 100_000 else (f"{n / 1e3:.0f}k" if n < 10_000_000 else f"{n / 1e6:.0f}M")


def _rate(r: float) -> str:
    if not np.isfinite(r):
        return "-"
    return f"{r:.2f}" if r < 10 else f"{r:.1f}" if r < 100 else f"{r:.0f}" if r < 100_000 else f"{r / 1e3:.0f}k"


def _clock(seconds: float) -> str:
    if not np.isfinite(seconds):
        return "--:--"
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


@dataclass
class Settings:
    """How the optimisation runs (the problem itself is the OptimisationSpec)."""

    pop: int = 100
    gens: int = 50
    algorithm: str = "nsga2"
    seed: int = 1
    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    weights: tuple[float, ...] | None = None  # pseudo-weights for the compromise (equal if None)
    screen: str = "none"  # "linear": the linear model's NSGA-II seeds the multibody one (SCREENS)
    # the reduced tier's step in a three-stage run (None: tiers.EXPLORE_TIMESTEP_S; a linkage run refuses one)
    explore_timestep: float | None = None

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
        if self.screen not in SCREENS:
            raise InputError(f"--screen: {self.screen!r} unknown (allowed {', '.join(SCREENS)})")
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


def _study_record(spec: OptimisationSpec, settings: Settings, tiers: Tiers) -> dict:
    return {"vehicle": vehicle_record(spec.vehicle), "road": asdict(spec.road),
            "config": asdict(spec.config), "variables": list(spec.variables), "bounds": [spec.lower, spec.upper],
            "objectives": list(spec.objectives), "pop": settings.pop, "gens": settings.gens,
            "algorithm": settings.algorithm, "seed": settings.seed,
            "weights": list(settings.weights) if settings.weights else None} | (
                {"screen": settings.screen} if settings.screen != "none" else {}) | (
                {"tiers": tiers.record()} if tiers.staged else {})  # a plain run's record as before


class Resume:
    """What an optimisation folder holds, checked against this run before anything is written:
    its record (study.json: the same options, or ``--resume`` refused), the saved state
    (checkpoint.npz), the screen's seeds (screen.npz); ``replay`` rebuilds the saved generations
    from the store alone."""

    def __init__(self, out: Path, spec: OptimisationSpec, settings: Settings, tiers: Tiers):
        remove_stale_temporaries(out)  # of a killed run (created under the folder's lock: none is running)
        self.out, self.record = out, _study_record(spec, settings, tiers)
        self.state_path, self.store_path = out / "checkpoint.npz", out / "evaluations.sqlite"
        self.record_path, self.seeds_path = out / "study.json", out / "screen.npz"
        self.resuming, self.state = self.record_path.exists(), None
        if self.resuming:
            if not settings.resume:
                raise InputError(f"--out {out}: holds an optimisation already; pass --resume to continue "
                                 "it, or choose a new folder")
            if read_json(self.record_path, "ridesim study.json") != json.loads(json.dumps(self.record)):
                raise InputError(f"--resume: the options differ from the run in {out} (see its study.json)")
            if self.state_path.exists():
                self.state = load_state(self.state_path)

    @property
    def stored_seeds(self) -> Path | None:
        """The screen's seeds of the run being resumed, if it saved them."""
        return self.seeds_path if self.resuming and self.seeds_path.exists() else None

    def replay(self, algorithm, log: GenerationLog, report) -> None:
        """Re-run the saved generations from the store alone (bit-identical: same seed, same
        draws, same objectives), then check the result against the saved state."""
        if self.state is None:
            return
        generations = int(self.state["generations"])
        log.replaying = True
        while len(log.history) < generations and algorithm.has_next():
            algorithm.next()
        log.replaying = False
        differ = mismatches(load_state(self.state_path), algorithm)
        if len(log.history) != generations or differ:
            raise InputError(f"--resume: {self.state_path} does not match {self.store_path} (rebuilt from the "
                             f"store, it differs in {differ or 'the generation count'}); files from "
                             "different runs, or a corrupted store")
        report(Progress("note", message=f"resumed after generation {generations} "
                                        f"({log.evaluator.store.count()} evaluations stored)"))


class GenerationLog(Callback):
    """pymoo callback after every generation: its statistics in the history, the checkpoint
    (saved as data) and a progress event; while a resume replays the saved generations, the
    history only."""

    def __init__(self, spec: OptimisationSpec, settings: Settings, evaluator: Evaluator, state_path: Path,
                 report: Callable[[Progress], None], stage: str = "multibody"):
        super().__init__()
        self.spec, self.settings, self.evaluator, self.state_path, self.report = (spec, settings, evaluator,
                                                                                  state_path, report)
        self.stage = stage
        self.history: list[GenerationStats] = []
        self.replaying = False
        self.start()

    def start(self) -> None:
        """Count this session's generations and simulations from now (after the replay)."""
        self.t_start = self.t_last = time.perf_counter()
        self.done_before, self.sims_before = len(self.history), self.evaluator.simulated
        self.sims_last = self.evaluator.simulated

    def notify(self, algorithm) -> None:
        """One generation done (pymoo calls it before counting the generation: n_gen is its index)."""
        if self.replaying:
            self.history.append(_population_stats(self.spec, algorithm, algorithm.n_gen, self.evaluator, 0, 0.0))
            return
        now = time.perf_counter()
        stats = _population_stats(self.spec, algorithm, algorithm.n_gen, self.evaluator, self.sims_last,
                                  now - self.t_last)
        self.t_last, self.sims_last = now, self.evaluator.simulated
        self.history.append(stats)
        save_state(self.state_path, len(self.history), algorithm)
        elapsed, total, gens = now - self.t_start, self.settings.pop * self.settings.gens, self.settings.gens
        per_gen = elapsed / (len(self.history) - self.done_before)
        self.report(Progress(self.stage, min(stats.evaluations, total), total,
                             (self.evaluator.simulated - self.sims_before) / max(elapsed, 1e-9),
                             per_gen * (gens - stats.gen), stats.gen, gens, stats.feasible_share))


def run_optimization(spec: OptimisationSpec, settings: Settings, out: Path,
                     progress: Callable[[Progress], None] | None = None) -> dict:
    """Run (or resume) an optimisation into ``out``; returns the decision summary (best.json).
    ``progress`` receives ``Progress`` events; ``str(event)`` is its line (nothing is printed)."""
    report = progress or (lambda event: None)
    tiers = model_tiers(spec, settings.explore_timestep)
    specs = (tiers.explore, tiers.result) if tiers.staged else (spec,)
    for checked in specs:
        checked.check()
    settings.check(len(spec.objectives))
    screen = _screen(tiers.result, settings)  # a design space the screen cannot take is refused before any file
    explore = tiers.explore
    Path(out).mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        resume = Resume(Path(out), spec, settings, tiers)
        # an unreachable cluster is refused before the store is touched; local workers warm up during the screen
        runner = DaskRunner(settings.scheduler) if settings.scheduler else LocalRunner(settings.workers)
        store = None
        try:
            for warmed in specs:
                runner.warm(warmed)
            screened = _seeds(tiers.result, settings, screen, resume.stored_seeds, report) if screen else None
            # every file is checked (and the state rebuilt from the store) before anything is written
            algorithm = make_algorithm(settings.algorithm, settings.pop, len(spec.objectives), settings.seed,
                                       screened[0] if screened else None)
            store = EvalStore(resume.store_path, must_exist=resume.state is not None)
            log = GenerationLog(explore, settings, Evaluator(explore, store, None), resume.state_path, report,
                                explore.vehicle.suspension_model if tiers.staged else "multibody")
            algorithm.setup(SuspensionProblem(explore, log.evaluator), termination=("n_gen", settings.gens),
                            seed=settings.seed, verbose=False, callback=log)
            resume.replay(algorithm, log, report)
            summary = _optimise(tiers, settings, resume, algorithm, log, runner, screened, report)
        finally:
            runner.close()
            if store is not None:
                store.close()
    return summary


def _screen(spec: OptimisationSpec, settings: Settings):
    """The prepared linear screen of a screened run, or None."""
    if settings.screen != "linear":
        return None
    from ridesim.optimize.screen import LinearScreen

    return LinearScreen(spec)


def _optimise(tiers: Tiers, settings, resume: Resume, algorithm, log: GenerationLog, runner, screened,
              report) -> dict:
    """The rest of a run once every file is checked: save the seeds and the record, evaluate the
    baseline, run the generations, write the results and the indicator (of a three-stage run:
    after the linkage's stage, ridesim.optimize.tiers)."""
    spec = tiers.explore
    screen_record = screened[1] if screened else None
    if screened and resume.stored_seeds is None:  # a fresh run's seeds replace any
        from ridesim.optimize.screen import save_seeds

        save_seeds(resume.seeds_path, screened[0], screen_record)
    write_json_atomic(resume.record_path, resume.record)
    evaluator, store = log.evaluator, log.evaluator.store
    store.begin_session()
    evaluator.runner = runner
    baseline = evaluator(np.ones((1, len(spec.variables))))[0]
    if not baseline.ok:
        report(Progress("note", message=f"baseline design failed: {baseline.error}"))
    log.start()
    while algorithm.has_next():
        algorithm.next()
    result = algorithm.result()
    xs = np.atleast_2d(result.X) if result.X is not None else np.empty((0, len(spec.variables)))
    if tiers.staged:
        summary = _linkage_stage(tiers, settings, resume.out, xs, baseline, log, runner, report)
    else:
        pareto = evaluator(xs) if xs.size else []
        every = store.all()
        summary = write_results(resume.out, spec, settings, pareto, baseline, log.history, every,
                                (store.count(), evaluator.simulated))
        summary["indicator"] = front_indicator(every, baseline, spec.objectives, pareto_set=pareto)
    if screen_record is not None:
        summary["screen"] = screen_record
    write_json_atomic(resume.out / "best.json", summary)
    write_manifest(resume.out)  # last: every file's size and sha256, checked on every read-back
    return summary


def _linkage_stage(tiers: Tiers, settings, out: Path, xs: np.ndarray, baseline: Evaluation, log: GenerationLog,
                   runner, report) -> dict:
    """The third stage of a three-stage run (ridesim.optimize.tiers): the linkage evaluates the
    baseline, the final Pareto set and the explored front's designs that dominate most; the
    results, the compromise (chosen again, among the Pareto set's designs feasible and
    non-dominated on the linkage) and the indicator are its numbers; best.json's ``tiers``
    block holds both tiers' numbers of the same designs."""
    explore, linkage, store = tiers.explore, tiers.result, log.evaluator.store
    rows = store.all()
    explored = [e for e, key in zip(rows, explore.design_keys([e.x for e in rows])) if e.key == key]
    front = explored_front(explored, baseline, explore.objectives, CONFIRMED_PER_MEMBER * settings.pop)
    designs = stage_designs(xs, front, linkage)
    keys = set(linkage.design_keys(designs))
    total, known = len(keys), len(store.get_many(list(keys)))
    report(Progress("note", message=f"linkage: the baseline, the Pareto set ({len(xs)}) and the explored "
                                    f"front's {len(front)} that dominate most ({len(designs) - 1 - len(xs)} more) "
                                    f"at {linkage.config.timestep_s:g} s, {known} of {total} stored"))
    t0, last, done = time.perf_counter(), [0.0], [known]

    def step(_evaluation) -> None:
        done[0] += 1
        now = time.perf_counter() - t0
        if done[0] >= total or now - last[0] >= 0.5:  # at most two lines a second
            last[0], rate = now, (done[0] - known) / max(now, 1e-9)
            report(Progress("linkage", done[0], total, rate, (total - done[0]) / rate if rate > 0 else float("nan"),
                            settings.gens, settings.gens))

    evaluator = Evaluator(linkage, store, runner, on_result=step)
    linked, reduced = evaluator(np.array(designs)), log.evaluator(np.array(designs))  # reduced: all stored
    pareto = linked[1 : 1 + len(xs)]
    summary = write_results(out, linkage, settings, pareto, linked[0], log.history, linked,
                            (store.count(), log.evaluator.simulated + evaluator.simulated),
                            candidates=lambda found: nondominated_designs(found, linkage.objectives))
    summary["method"] = ("pseudo-weights (pymoo.mcdm.pseudo_weights.PseudoWeights) on the Pareto set's designs "
                         "feasible and non-dominated on the linkage")
    summary["indicator"] = front_indicator(linked, linked[0], linkage.objectives, pareto_set=pareto)
    summary["indicator"]["designs"] = ("every feasible linkage evaluation of the run: the baseline, the Pareto set "
                                       "and the explored front (pareto_set_*: the final population's)")
    explore_pareto = [e for e in reduced[1 : 1 + len(xs)] if e.feasible]
    explore_best = explore_pareto[compromise(explore, settings, explore_pareto)].x if explore_pareto else None
    best_x = list(summary["best"]["factors"].values()) if summary["best"] else None
    indicator = front_indicator(explored, baseline, explore.objectives, pareto_set=reduced[1 : 1 + len(xs)])
    indicator["designs"] = "every feasible explored evaluation of the run (pareto_set_*: the final population's)"
    summary["tiers"] = tier_record(tiers, list(zip(reduced, linked)), len(xs), best_x, indicator, explore_best,
                                   {"explore": len(explored), "result": store.count() - len(explored)})
    return summary


def _seeds(spec, settings, screen, stored: Path | None, report) -> tuple[np.ndarray, dict]:
    """The screen's seeds: read back from a resumed run's screen.npz (checked), else computed
    (deterministic in the seed), reporting the screen's progress."""
    from ridesim.optimize.screen import load_seeds, screen_seeds

    if stored is not None and stored.exists():
        return load_seeds(stored, settings.pop, len(spec.variables), spec.lower, spec.upper)
    t0, last = time.perf_counter(), [0.0]

    def step(done: int, total: int, gen: int, gens: int) -> None:
        now = time.perf_counter() - t0
        if done >= total or now - last[0] >= 0.5:  # at most two lines a second
            last[0] = now
            rate = done / max(now, 1e-9)
            report(Progress("screen", done, total, rate, (total - done) / rate if rate > 0 else float("nan"),
                            gen, gens))

    return screen_seeds(spec, settings.pop, settings.seed, progress=step, screen=screen)
