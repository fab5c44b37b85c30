"""How good an optimisation's front is: Monte-Carlo hypervolume (and IGD+ between runs).

The objectives are normalised by the baseline design's (objective / baseline objective), so
the baseline sits at 1 in every dimension and the reference point is 1.1 in every one: a
design counts only if it is feasible (simulated, travel constraints met) and no worse than
1.1 x the baseline in every objective. The hypervolume is the volume of the region between
the front and the reference point, in units of the normalised objectives (the baseline alone
scores 0.1^d, 1e-12 for the study's 12 objectives).

Exact hypervolume is exponential in the dimension; 12 objectives are estimated by Monte Carlo
(Karp-Luby estimator of the volume of a union of boxes): each front point i dominates the box
[f_i, r] of volume v_i; a sample picks a box with probability v_i / sum(v) and a point x
uniformly in it, and with c(x) the number of boxes that hold x, sum(v) * mean(1 / c) is an
unbiased estimate of the union's volume. Its standard error sum(v) * std(1 / c) / sqrt(N) is
reported with it; with ``HV_SAMPLES`` = 200,000 samples it is 0.1-0.4 % of the value on the
study's fronts (at most sqrt(n / N) of it for n points, in the worst case of identical boxes).
The seed is fixed, so a front always gets the same number.

best.json's ``indicator`` holds it for every feasible design the run evaluated (the store: the
best front the run found, as bi-objective benchmarking suites score an optimiser's archive)
and, as ``pareto_set_hypervolume``, for the run's Pareto set (pareto.csv: the final
population's feasible non-dominated designs). The two differ: in 12 dimensions NSGA-II's
crowding distance pushes the final population to the extremes of the front and drops most of
the interior designs it found, and those near the baseline are the ones inside the reference
point (4-11 of the final 100 in the benchmark, against 200-440 in the store).
"""

from __future__ import annotations

import numpy as np
from numba import njit

REFERENCE = 1.1  # reference point in every normalised objective (1.1 x the baseline)
HV_SAMPLES = 200_000
HV_SEED = 0


def nondominated(points: np.ndarray) -> np.ndarray:
    """The non-dominated rows of ``points`` (minimisation), duplicates kept once."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    points = np.unique(np.atleast_2d(np.asarray(points, dtype=float)), axis=0)
    if points.shape[0] <= 1:
        return points
    return points[NonDominatedSorting().do(points, only_non_dominated_front=True)]


def hypervolume(points, reference: float | np.ndarray = REFERENCE, samples: int = HV_SAMPLES,
                seed: int = HV_SEED) -> tuple[float, float]:
    """Monte-Carlo hypervolume of ``points`` (n x d, minimisation) against ``reference``:
    (estimate, standard error). Points not strictly better than the reference in every
    dimension add nothing; no such point gives (0, 0)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    ref = np.broadcast_to(np.asarray(reference, dtype=float), (pts.shape[1],))
    pts = pts[np.all(pts < ref, axis=1)] if pts.size else pts
    if pts.shape[0] == 0:
        return 0.0, 0.0
    pts = nondominated(pts)
    span = ref - pts  # (n, d) box edges
    volumes = np.prod(span, axis=1)
    total = float(volumes.sum())
    if pts.shape[0] == 1:
        return total, 0.0
    rng = np.random.default_rng(seed)
    n, d = pts.shape
    chunk = max(1, int(4e6 // (n * d)))
    inverse = np.empty(samples)
    for start in range(0, samples, chunk):
        m = min(chunk, samples - start)
        box = rng.choice(n, size=m, p=volumes / total)
        x = pts[box] + rng.random((m, d)) * span[box]
        inverse[start : start + m] = 1.0 / _holding(pts, x)
    return total * float(inverse.mean()), total * float(inverse.std(ddof=1) / np.sqrt(samples))


@njit(cache=True)
def _holding(boxes, samples):
    """How many of the boxes [boxes[i], reference] hold each sample (samples: m x d): compiled,
    with an early exit per box, as the (m x n x d) comparison in numpy takes seconds a front."""
    m, d = samples.shape
    counts = np.zeros(m)
    for s in range(m):
        c = 0
        for i in range(boxes.shape[0]):
            k = 0
            while k < d and boxes[i, k] <= samples[s, k]:
                k += 1
            c += k == d
        counts[s] = c
    return counts


def normalised(evaluations, baseline, objectives) -> np.ndarray:
    """Objectives (in ``objectives`` order) of the feasible evaluations, divided by the
    baseline's: n x d."""
    base = np.array([baseline.objectives[o] for o in objectives], dtype=float)
    rows = [[e.objectives[o] for o in objectives] for e in evaluations
            if e.ok and all(v <= 0 for v in e.constraints.values())]
    return np.array(rows, dtype=float).reshape(-1, len(objectives)) / base


def front_indicator(evaluations, baseline, objectives, pareto_set=None, samples: int = HV_SAMPLES) -> dict:
    """The indicator block of best.json: the hypervolume of the feasible designs among
    ``evaluations`` (every design the run evaluated: the best front it found) and, with
    ``pareto_set`` (what pareto.csv holds: the final population's), ``pareto_set_*``."""
    block = {"kind": "hypervolume (Monte Carlo, Karp-Luby estimator)", "normalised_by": "baseline objectives",
             "reference": REFERENCE, "samples": samples, "seed": HV_SEED, "objectives": list(objectives),
             "designs": "every feasible multibody evaluation of the run (pareto_set_*: the final population's)"}
    if not baseline.ok or not all(baseline.objectives.get(o, 0) > 0 for o in objectives):
        return block | {"hypervolume": None, "standard_error": None, "points": 0,
                        "reason": "the baseline design has no positive objectives to normalise by"}
    for prefix, evals in (("", evaluations), ("pareto_set_", pareto_set)):
        if evals is None:
            continue
        f = normalised(evals, baseline, objectives)
        inside = f[np.all(f < REFERENCE, axis=1)] if f.size else f
        hv, se = hypervolume(inside, REFERENCE, samples)
        block |= {f"{prefix}hypervolume": hv, f"{prefix}standard_error": se, f"{prefix}feasible": int(f.shape[0]),
                  f"{prefix}points": int(nondominated(inside).shape[0]) if inside.size else 0}
    return block


def igd_plus(points, reference_front) -> float:
    """IGD+ (pymoo.indicators.igd_plus) of ``points`` against ``reference_front`` (both
    normalised; lower is better, 0 when the points cover the reference front)."""
    from pymoo.indicators.igd_plus import IGDPlus

    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.size == 0:
        return float("inf")
    return float(IGDPlus(np.atleast_2d(np.asarray(reference_front, dtype=float))).do(pts))
