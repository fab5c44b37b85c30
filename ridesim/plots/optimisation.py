"""Optimisation plots: the study's objective pairs, parallel coordinates, convergence."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridesim.names import (
    OBJECTIVE_NAMES,
)
from ridesim.plots.common import plt, save


def optimisation_plots(folder: Path, spec, all_evals, pareto, best, baseline, history) -> list[Path]:
    """Objective pairs as in the study, parallel coordinates, convergence per generation."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ok = [e for e in all_evals if e.ok]
    if not ok or not baseline.ok:
        return []
    written = []
    base = np.array([baseline.objectives[o] for o in OBJECTIVE_NAMES])

    def matrix(evals):
        return np.array([[e.objectives[o] for o in OBJECTIVE_NAMES] for e in evals]) if evals else np.empty((0, 12))

    every, front = matrix(ok), matrix([e for e in pareto if e.ok])
    pairs = [("f4", "f10", "rear floor DeltaRmsGlobal (m/s^2)", "rear relative dynamic tyre load"),
             ("f8", "f9", "rear seat rail DeltaRmsGlobal (m/s^2)", "front relative dynamic tyre load")]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for ax, (a, b, la, lb) in zip(axes, pairs):
        i, j = OBJECTIVE_NAMES.index(a), OBJECTIVE_NAMES.index(b)
        ax.scatter(every[:, i], every[:, j], s=6, c="0.75", label="all evaluations")
        ax.scatter(front[:, i], front[:, j], s=16, c="C0", label="Pareto set (final population)")
        ax.scatter(base[i], base[j], marker="*", s=200, c="C3", label="baseline", zorder=5)
        if best is not None:
            ax.scatter(best.objectives[a], best.objectives[b], marker="D", s=80, c="C2", label="compromise",
                       zorder=6)
        ax.set(xlabel=f"{a}: {la}", ylabel=f"{b}: {lb}")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    save(fig, folder / "pareto_pairs.png")
    written.append(folder / "pareto_pairs.png")

    fig, ax = plt.subplots(figsize=(12, 5))
    xs = np.arange(12)
    for row in front / base:
        ax.plot(xs, row, color="C0", alpha=0.3, lw=0.8)
    ax.plot(xs, np.ones(12), color="C3", lw=2, label="baseline")
    if best is not None:
        ax.plot(xs, np.array([best.objectives[o] for o in OBJECTIVE_NAMES]) / base, color="C2", lw=2.5,
                label="compromise")
    ax.set_xticks(xs, OBJECTIVE_NAMES)
    ax.set(ylabel="objective / baseline", title="Pareto set, parallel coordinates (lower is better)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    save(fig, folder / "parallel_coordinates.png")
    written.append(folder / "parallel_coordinates.png")

    if history:
        from pymoo.indicators.igd_plus import IGDPlus

        idx = [OBJECTIVE_NAMES.index(o) for o in spec.objectives]
        final = np.array(history[-1].front) / base[idx] if history[-1].front else None
        gens = [h.gen for h in history]
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        if final is not None and final.size:
            igd = IGDPlus(final)
            axes[0].plot(gens, [igd.do(np.array(h.front) / base[idx]) if h.front else np.nan for h in history], "o-")
        axes[0].set(xlabel="generation", ylabel="IGD+ to the final front (baseline-normalised)",
                    title="convergence")
        axes[1].plot(gens, [100 * h.feasible_share for h in history], "o-")
        axes[1].set(xlabel="generation", ylabel="%", title="feasible share of the population")
        for k, o in enumerate(spec.objectives):
            axes[2].plot(gens, [h.best[o] / base[idx[k]] for h in history], lw=0.9, label=o)
        axes[2].set(xlabel="generation", ylabel="best / baseline", title="best feasible value per objective")
        axes[2].legend(fontsize=6, ncol=2)
        for ax in axes:
            ax.grid(True, alpha=0.3)
        save(fig, folder / "convergence.png")
        written.append(folder / "convergence.png")
    return written
