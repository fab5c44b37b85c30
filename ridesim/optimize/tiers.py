"""The optimiser's model tiers: where NSGA-II explores, and the linkage whose numbers are the results.

A vehicle on the linkage tier (the default) is optimised as it always was: one spec, every
evaluation a result. A vehicle on the reduced tier (``--suspension-model reduced``) makes the
optimisation a three-stage one (docs/optimisation.md#three-stages):

1. the linear screen, if ``--screen linear`` (its seeds come from the linkage car at the run's
   own settings, so they are a screened linkage run's seeds);
2. NSGA-II on the reduced tier at ``--explore-timestep`` (default EXPLORE_TIMESTEP_S; the output
   rate is lowered to one sample a step where the run's rate is faster than that);
3. the linkage, at the run's own timestep and output rate, re-evaluates the baseline, the final
   Pareto set and as many explored designs on the indicator's front (feasible, within the
   indicator's reference of the reduced baseline, non-dominated) as the population holds, those
   that dominate the largest volume alone first (CONFIRMED_PER_MEMBER per member); the
   compromise is chosen again on the linkage numbers (among the Pareto set's designs feasible
   and non-dominated on the linkage).

Only linkage numbers are results (pareto.csv, comparison.csv, best.json's objectives, the
indicator); best.json's ``tiers`` block records the reduced numbers of the same designs and the
largest relative difference between the two tiers. Both tiers' evaluations live in the one store:
their keys differ because the vehicle record names the tier and the config its timestep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ridesim.errors import InputError
from ridesim.names import CONSTRAINT_NAMES, OBJECTIVE_NAMES
from ridesim.optimize.indicator import REFERENCE
from ridesim.optimize.problem import OptimisationSpec
from ridesim.optimize.store import Evaluation

EXPLORE_TIMESTEP_S = 0.002  # the reduced tier's step (it converges there; the linkage needs 1 ms)
EXPLORE_TIMESTEP_RANGE_S = (1e-4, 0.004)  # --explore-timestep: allowed range (SimConfig's upper bound)
RESULT_TIER = "linkage"
# explored-front designs the linkage confirms, per member of the population: at the study's scale
# (pop 100) the 100 that dominate most hold 90 % of the whole explored front's linkage hypervolume
# (measured on the study-scale benchmark: 662 designs on the front; 100: x0.90, 200: x0.97 of it)
# at 28 % of the linkage stage's cost
CONFIRMED_PER_MEMBER = 1


@dataclass(frozen=True)
class Tiers:
    """The spec NSGA-II evaluates (``explore``) and the spec whose evaluations are the results
    (``result``); the same object for a plain (linkage) optimisation."""

    explore: OptimisationSpec
    result: OptimisationSpec

    @property
    def staged(self) -> bool:
        """True for a three-stage optimisation (explore on the reduced tier, results on the linkage)."""
        return self.explore is not self.result

    def record(self) -> dict:
        """What study.json (and best.json's ``tiers``) says of the two tiers."""
        return {name: {"suspension_model": s.vehicle.suspension_model, "timestep_s": s.config.timestep_s,
                       "output_rate_hz": s.config.output_rate_hz}
                for name, s in (("explore", self.explore), ("result", self.result))}


def model_tiers(spec: OptimisationSpec, explore_timestep_s: float | None = None) -> Tiers:
    """The tiers of an optimisation of ``spec`` (its vehicle's tier explores; the results are the
    linkage's at ``spec.config``); InputError names ``--explore-timestep`` and its range."""
    if spec.vehicle.suspension_model == RESULT_TIER:
        if explore_timestep_s is not None:
            raise InputError(f"--explore-timestep = {explore_timestep_s}: only with --suspension-model reduced "
                             "(a linkage optimisation evaluates every design at --timestep)")
        return Tiers(spec, spec)
    from ridesim.params import with_suspension_model

    dt = EXPLORE_TIMESTEP_S if explore_timestep_s is None else explore_timestep_s
    lo, hi = EXPLORE_TIMESTEP_RANGE_S
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and lo <= dt <= hi):
        raise InputError(f"--explore-timestep = {dt}: allowed range [{lo}, {hi}] s")
    config = replace(spec.config, timestep_s=float(dt), output_rate_hz=min(spec.config.output_rate_hz, 1.0 / dt))
    try:
        config.validate()
    except InputError as exc:
        raise InputError(f"--explore-timestep = {dt}: {exc} (the exploring run's output rate is "
                         f"{config.output_rate_hz:g} Hz)") from None
    result = replace(spec, vehicle=with_suspension_model(spec.vehicle, RESULT_TIER))
    return Tiers(replace(spec, config=config), result)


def nondominated_designs(evals: list[Evaluation], objectives) -> list[Evaluation]:
    """The evaluations (in their order) that no other one of them dominates in ``objectives``."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if len(evals) <= 1:
        return list(evals)
    f = np.array([[e.objectives[o] for o in objectives] for e in evals], dtype=float)
    keep = set(int(i) for i in NonDominatedSorting().do(f, only_non_dominated_front=True))
    return [e for i, e in enumerate(evals) if i in keep]


def explored_front(explored: list[Evaluation], baseline: Evaluation, objectives,
                   limit: int | None = None) -> list[list[float]]:
    """The explored designs that count in the indicator (ridesim.optimize.indicator): feasible,
    strictly inside REFERENCE x the baseline in every objective, non-dominated; ranked by the
    volume each dominates alone (its box up to the reference, in the baseline-normalised
    objectives: its share of the hypervolume where boxes do not overlap), ties by their factors,
    so the list does not depend on the store's order (a resumed run gets the same); the first
    ``limit`` of them (None: all)."""
    if not baseline.ok or not all(baseline.objectives.get(o, 0) > 0 for o in objectives):
        return []
    inside = [e for e in explored if e.feasible
              and all(e.objectives[o] < REFERENCE * baseline.objectives[o] for o in objectives)]
    inside.sort(key=lambda e: tuple(e.x))

    def volume(e: Evaluation) -> float:
        return math.prod(REFERENCE - e.objectives[o] / baseline.objectives[o] for o in objectives)

    front = sorted(nondominated_designs(inside, objectives), key=lambda e: (-volume(e), tuple(e.x)))
    return [e.x for e in front[:limit]]


def stage_designs(pareto_xs: np.ndarray, front: list[list[float]], spec: OptimisationSpec) -> list[list[float]]:
    """The designs the linkage evaluates: the baseline (all factors 1), the Pareto set (in its
    order, as pareto.csv lists it), then the explored front's designs not among those."""
    designs = [[1.0] * len(spec.variables)] + [[float(v) for v in x] for x in pareto_xs]
    seen = set(spec.design_keys(designs))
    for x, key in zip(front, spec.design_keys(front)):
        if key not in seen:
            designs.append([float(v) for v in x])
            seen.add(key)
    return designs


def _difference(reduced: Evaluation, linkage: Evaluation, objectives) -> dict[str, float] | None:
    if not (reduced.ok and linkage.ok):
        return None
    # the objectives are RMS values and peaks, > 0 wherever a run succeeded; a zero gets the absolute difference
    return {o: abs(reduced.objectives[o] / linkage.objectives[o] - 1.0) if linkage.objectives[o] else
            abs(reduced.objectives[o]) for o in objectives}


def tier_record(tiers: Tiers, pairs: list[tuple[Evaluation, Evaluation]], pareto_size: int, best_x,
                explore_indicator: dict, explore_best_x, evaluations: dict[str, int]) -> dict:
    """best.json's ``tiers`` block. ``pairs``: (reduced, linkage) evaluations of the same designs,
    the baseline first, then the stage's designs (the Pareto set's ``pareto_size`` first);
    ``best_x``: the compromise's factors (chosen on linkage numbers) or None; ``explore_best_x``:
    the design the same rule picks on the reduced numbers of the Pareto set."""
    objectives, spec = list(OBJECTIVE_NAMES), tiers.result
    diffs = [(_difference(r, k, objectives), r, k) for r, k in pairs]
    worst: dict[str, float] = {o: 0.0 for o in objectives}
    where: dict[str, dict | None] = {o: None for o in objectives}
    for d, r, _ in diffs:
        if d is None:
            continue
        for o in objectives:
            if where[o] is None or d[o] > worst[o]:
                worst[o], where[o] = d[o], dict(zip(spec.variables, r.x))
    measured = [o for o in objectives if where[o] is not None]
    overall = max(measured, key=worst.get) if measured else None
    constraint = max((abs(r.constraints[c] - k.constraints[c]) for r, k in pairs if r.ok and k.ok
                      for c in CONSTRAINT_NAMES), default=None)

    def numbers(e: Evaluation) -> dict:
        return {"factors": dict(zip(spec.variables, e.x)), "ok": e.ok, "error": e.error,
                "objectives": e.objectives, "constraints": e.constraints}

    reduced_best = next((r for r, k in pairs[1:] if best_x is not None and k.x == list(best_x)), None)
    return {
        **tiers.record(),
        "method": "NSGA-II explored on the explore tier; the final Pareto set, the designs of the explored front "
                  "inside the indicator's reference that dominate the largest volume alone (as many as the "
                  "population) and the baseline re-evaluated on the result tier, the compromise chosen "
                  "again on the result tier's numbers (only those are results)",
        "evaluations": evaluations,
        "designs_on_both": len(pairs),
        "max_relative_difference": {"per_objective": {o: worst[o] for o in measured},
                                    "overall": worst[overall] if overall else None, "overall_objective": overall,
                                    "design": where[overall] if overall else None,
                                    "over": "every design evaluated on both tiers (both simulated), "
                                            "|explore / result - 1|"},
        "max_constraint_difference_m": constraint,
        "feasibility_differs": sum(r.feasible != k.feasible for r, k in pairs),
        "failed_on_one_tier": sum(r.ok != k.ok for r, k in pairs),
        "baseline": numbers(pairs[0][0]),
        "best": numbers(reduced_best) if reduced_best is not None else None,
        "pareto_set": [numbers(r) for r, _ in pairs[1 : 1 + pareto_size]],
        "explore_compromise": dict(zip(spec.variables, explore_best_x)) if explore_best_x is not None else None,
        "same_compromise": explore_best_x is not None and best_x is not None
        and list(explore_best_x) == list(best_x),
        "indicator": explore_indicator,
    }
