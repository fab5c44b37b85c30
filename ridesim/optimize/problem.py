"""The optimisation problem: what one design evaluation computes, and the pymoo problem.

A design is a vector of factors on the design variables (ridesim.names.DESIGN_VARIABLES);
its evaluation runs the runner on the bump course and returns the study's objectives
f1..f12 and the travel constraints. A failed simulation gets the finite penalty on every
objective and a violated constraint, so the optimisation goes on.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from dataclasses import asdict, dataclass

import numpy as np
from pymoo.core.problem import Problem

from ridesim.errors import InputError
from ridesim.model.build import BuiltCar, build_car, car_for_numbers, numbers_only
from ridesim.names import CONSTRAINT_NAMES, DESIGN_VARIABLES, OBJECTIVE_NAMES, STUDY_VARIABLES
from ridesim.optimize.store import Evaluation
from ridesim.params import Vehicle, apply_scale, validate
from ridesim.sim.config import SimConfig
from ridesim.sim.plan import plan_run
from ridesim.sim.simulate import simulate
from ridesim.summary import study_objectives, vehicle_record
from ridesim.tyre import tyre_model
from ridesim.version import __version__
from roads.spec import RoadSpec

PENALTY = 1.0e3  # objective value of a failed simulation (finite, far above any real one)


@dataclass(frozen=True)
class OptimisationSpec:
    """Everything that defines what one design evaluation computes."""

    vehicle: Vehicle
    road: RoadSpec = RoadSpec()
    config: SimConfig = SimConfig(speed_kmh=30.0)
    variables: tuple[str, ...] = STUDY_VARIABLES
    lower: float = 0.5
    upper: float = 2.0
    objectives: tuple[str, ...] = OBJECTIVE_NAMES

    def check(self) -> OptimisationSpec:
        """Validate the problem (InputError names the option and its range)."""
        for v in self.variables:
            if v not in DESIGN_VARIABLES:
                raise InputError(f"--variables: {v!r} unknown (allowed {', '.join(DESIGN_VARIABLES)})")
        if len(set(self.variables)) != len(self.variables) or not self.variables:
            raise InputError("--variables: give each variable once, at least one")
        for o in self.objectives:
            if o not in OBJECTIVE_NAMES:
                raise InputError(f"--objectives: {o!r} unknown (allowed f1..f12)")
        if len(self.objectives) < 2:
            raise InputError("--objectives: at least two objectives")
        if not (0.05 <= self.lower < self.upper <= 20.0):
            raise InputError(f"--bounds {self.lower},{self.upper}: need 0.05 <= lower < upper <= 20")
        self.config.validate()
        if self.road.course != "bump":
            raise InputError("optimisation objectives f1..f8 need the bump course (--course bump)")
        for factor in (self.lower, self.upper):  # both corners of the design space are valid vehicles
            try:
                self.vehicle_for([factor] * len(self.variables))
            except InputError as exc:
                raise InputError(f"--bounds {self.lower},{self.upper}: every factor at {factor} gives an invalid "
                                 f"vehicle: {exc}") from None
        plan_run(self.vehicle, self.road.build(), self.config)  # the road suits the run and the tyre model
        return self

    def result_key(self) -> str:
        """Hash of everything but the design vector and the objective subset."""
        blob = json.dumps({"vehicle": vehicle_record(self.vehicle), "road": asdict(self.road),
                           "config": asdict(self.config), "variables": self.variables,
                           "version": __version__}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()

    def design_key(self, x) -> str:
        """Store key of one design vector: bit-exact factors plus the result key."""
        return self.design_keys([x])[0]

    def design_keys(self, xs) -> list[str]:
        """Store keys of many design vectors (the result key hashed once; each as design_key)."""
        result = self.result_key()
        # bit-exact: a design is stored once
        return [hashlib.sha256((result + json.dumps([float(v).hex() for v in x])).encode()).hexdigest()[:32]
                for x in xs]

    def vehicle_for(self, x) -> Vehicle:
        """The vehicle of one design vector (factors on the preset's values)."""
        raw = apply_scale(self.vehicle.model_dump(mode="json"),
                          {name: float(f) for name, f in zip(self.variables, x)})
        return validate(raw, source="design")


StudySpec = OptimisationSpec  # the old name, kept as an alias


def warm_up(spec: OptimisationSpec) -> None:
    """Fill a worker's caches (the road, the baseline car that every design's car is written
    from) before its first designs; results do not depend on it (a cached build equals one
    from scratch)."""
    spec.road.build()
    if base_car(spec) is None:
        build_car(spec.vehicle, timestep_s=spec.config.timestep_s)


def base_car(spec: OptimisationSpec) -> BuiltCar | None:
    """The spec's baseline car, built once per process (cached), from which each design's car is
    written (ridesim.model.build.car_for_numbers: no render, no compile); None where the tyre
    model's coupling builds its own car (contact)."""
    model = tyre_model(spec.config.tyre_model)
    if not model.enveloping.road_following:
        return None
    return _base_car(spec.vehicle.model_dump_json(), float(spec.config.timestep_s), model.structure.name)


@functools.lru_cache(maxsize=4)
def _base_car(vehicle_json: str, timestep_s: float, tyres: str) -> BuiltCar:
    return build_car(Vehicle.model_validate_json(vehicle_json), timestep_s=timestep_s, tyres=tyres)


def design_car(spec: OptimisationSpec, vehicle: Vehicle) -> BuiltCar | None:
    """The car of one design's vehicle: the baseline car with the design's numbers written into
    its arrays where the design changes numbers only (springs, dampers: bit for bit the car
    ``build_car`` gives; the twist beam: to its settled pose's rounding), else None (simulate
    builds it: a tyre stiffness moves the wheel centres, a structural change)."""
    base = base_car(spec)
    if base is None or not numbers_only(base.vehicle, vehicle):
        return None
    return car_for_numbers(base, vehicle)


def evaluate_designs(spec: OptimisationSpec, xs: list[list[float]]) -> list[Evaluation]:
    """Simulate designs (runs in workers): the runner's objectives and constraints.

    On one BLAS thread wherever it runs (this process, a local worker or a Dask worker, whose
    nanny sets one): a matrix product's rounding depends on how many threads share it, so the
    same design gives the same bits everywhere; and two workers on two cores do not share them."""
    from threadpoolctl import threadpool_limits

    road = spec.road.build()
    with threadpool_limits(1, user_api="blas"):
        return [_evaluate(spec, road, x) for x in xs]


def _evaluate(spec: OptimisationSpec, road, x) -> Evaluation:
    t0 = time.perf_counter()
    key = spec.design_key(x)
    try:
        vehicle = spec.vehicle_for(x)
        result = simulate(vehicle, road, spec.config, car=design_car(spec, vehicle))
        objectives, constraints = study_objectives(result, vehicle, spec.config)
    except Exception as exc:  # a design that cannot even be built is a failed evaluation
        return Evaluation(key, list(map(float, x)), False, f"{type(exc).__name__}: {exc}", {}, {},
                          time.perf_counter() - t0)
    if objectives and all(np.isfinite(v) for v in objectives.values()):
        return Evaluation(key, list(map(float, x)), True, None, objectives, constraints, time.perf_counter() - t0)
    return Evaluation(key, list(map(float, x)), False, result.error or "non-finite objectives", {}, {},
                      time.perf_counter() - t0)


def objective_matrix(spec: OptimisationSpec, evals: list[Evaluation]) -> tuple[np.ndarray, np.ndarray]:
    """F (objectives, penalty for failures) and G (constraints, violated for failures)."""
    f = np.array([[e.objectives[o] if e.ok else PENALTY for o in spec.objectives] for e in evals])
    g = np.array([[e.constraints[c] if e.ok else 1.0 for c in CONSTRAINT_NAMES] for e in evals])
    return f, g


class SuspensionProblem(Problem):
    """Vectorised pymoo problem; the evaluator (what simulates) is injected by the caller."""

    def __init__(self, spec: OptimisationSpec, evaluator=None):
        n = len(spec.variables)
        super().__init__(n_var=n, n_obj=len(spec.objectives), n_ieq_constr=len(CONSTRAINT_NAMES),
                         xl=np.full(n, spec.lower), xu=np.full(n, spec.upper),
                         exclude_from_serialization=["evaluator"])  # pymoo may deep-copy it: never the pool
        self.spec = spec
        self.evaluator = evaluator

    def _evaluate(self, x, out, *args, **kwargs):
        if self.evaluator is None:
            raise RuntimeError("no evaluator attached")
        out["F"], out["G"] = objective_matrix(self.spec, self.evaluator(x))
