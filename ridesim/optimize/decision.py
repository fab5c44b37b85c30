"""Decision making after an optimisation: the Pareto set, the compromise design, before/after.

Compromise: pymoo's pseudo-weights (Deb, "Multi-objective optimization using evolutionary
algorithms", 2001): each Pareto design's normalised distance from the worst value of every
objective gives its pseudo-weight vector; the design closest to the chosen weights (equal by
default, ``--weights`` to change) is the compromise.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ridesim.io.atomic import write_json_atomic, write_text_atomic
from ridesim.names import CONSTRAINT_NAMES, DESIGN_VARIABLES, OBJECTIVE_NAMES, OBJECTIVE_UNITS
from ridesim.optimize.problem import objective_matrix


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _parameter(spec, name: str, factor: float) -> float:
    var = DESIGN_VARIABLES[name]
    return float(getattr(getattr(spec.vehicle, var.section), var.key)) * factor


def _unit_suffix(unit: str) -> str:
    return unit.replace(" ", "").replace("/", "_per_")


def compromise(spec, settings, feasible: list) -> int:
    """Index of the compromise among ``feasible`` evaluations (pseudo-weights, the settings' weights)."""
    from pymoo.mcdm.pseudo_weights import PseudoWeights

    f, _ = objective_matrix(spec, feasible)
    weights = np.array(settings.weights or [1.0] * len(spec.objectives), dtype=float)
    weights = weights / weights.sum()
    return 0 if len(feasible) == 1 else int(PseudoWeights(weights).do(f))


def write_results(out: Path, spec, settings, evals, baseline, history, every, counts: tuple[int, int],
                  candidates=None) -> dict:
    """pareto.csv, best.json (the compromise and how it compares), comparison.csv, history.json
    and the plots; returns the best.json content. ``evals``: the Pareto set's evaluations (in
    pareto.csv's order); ``every``: the evaluations the plots show as "all"; ``counts``: (stored,
    simulated this session); ``candidates``: which feasible designs the compromise is chosen
    from (default: every feasible one)."""
    from ridesim.plots.optimisation import optimisation_plots

    feasible = [e for e in evals if e.feasible]
    chosen = feasible if candidates is None else candidates(feasible)
    rows = []
    for e in evals:
        row = {name: x for name, x in zip(spec.variables, e.x)}
        row.update({f"{name}_{_unit_suffix(DESIGN_VARIABLES[name].unit)}": _parameter(spec, name, x)
                    for name, x in zip(spec.variables, e.x)})
        row.update({o: e.objectives.get(o) for o in OBJECTIVE_NAMES})
        row.update({c: e.constraints.get(c) for c in CONSTRAINT_NAMES})
        rows.append(row)
    if rows:
        write_text_atomic(out / "pareto.csv", _csv(rows))
    best = chosen[compromise(spec, settings, chosen)] if chosen else None
    summary = {
        "method": "pseudo-weights (pymoo.mcdm.pseudo_weights.PseudoWeights) on the feasible Pareto set",
        "weights": list(settings.weights) if settings.weights else "equal",
        "objectives_used": list(spec.objectives),
        "pareto_size": len(rows),
        "feasible_pareto_size": len(feasible),
        "evaluations_stored": counts[0],
        "simulated_this_session": counts[1],
        "baseline": {"ok": baseline.ok, "objectives": baseline.objectives, "constraints": baseline.constraints},
        "best": None,
    }
    if best is not None:
        changes = {o: 100.0 * (best.objectives[o] / baseline.objectives[o] - 1.0)
                   for o in OBJECTIVE_NAMES if baseline.ok and baseline.objectives.get(o)}
        used = [o for o in spec.objectives if o in changes]
        summary["best"] = {
            "factors": dict(zip(spec.variables, best.x)),
            "parameters": {f"{n}": _parameter(spec, n, x) for n, x in zip(spec.variables, best.x)},
            "objectives": best.objectives, "constraints": best.constraints, "change_percent": changes,
            "dominates_baseline": bool(baseline.ok and all(changes[o] <= 0 for o in used)
                                       and any(changes[o] < 0 for o in used)),
            "improved": [o for o in used if changes[o] < 0],
            "worsened": [o for o in used if changes[o] > 0],
        }
        comp = []
        for name, x in zip(spec.variables, best.x):
            unit = DESIGN_VARIABLES[name].unit
            before, after = _parameter(spec, name, 1.0), _parameter(spec, name, x)
            comp.append({"item": name, "unit": unit, "before": before, "after": after,
                         "change_percent": 100.0 * (after / before - 1.0)})
        for o in OBJECTIVE_NAMES:
            if baseline.ok:
                comp.append({"item": o, "unit": OBJECTIVE_UNITS[o],
                             "before": baseline.objectives[o], "after": best.objectives[o],
                             "change_percent": changes.get(o)})
        write_text_atomic(out / "comparison.csv", _csv(comp))
    write_json_atomic(out / "best.json", summary)
    write_json_atomic(out / "history.json", [h.__dict__ for h in history])
    optimisation_plots(out / "plots", spec, every, evals, best, baseline, history)
    return summary
