"""Plots of the virtual dyno (ridesim.dyno): per axle the damper's force-velocity points against
its input and its force-displacement loops, and the spring and stops' force-deflection.
Takes plain arrays and the dyno's result (no model import)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridesim.plots.common import plt, save


def damper_plot(axle: str, damper: dict, loops: list[dict], path: Path) -> Path:
    """Force-velocity (dyno points, input points; bump +, rebound -) and the loops."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    ax = axes[0]
    for branch, sign, colour in (("bump", 1.0, "C0"), ("rebound", -1.0, "C3")):
        curve = np.asarray(damper["curve"][branch])
        ax.plot(sign * curve[:, 0], sign * curve[:, 1], "o-", color=colour, ms=4, lw=1.0,
                label=f"{branch}: dyno (peak velocity)")
        b = damper[branch]
        ax.plot(sign * np.asarray(b["x"]), sign * np.asarray(b["input_n"]), "kx", ms=7,
                label=f"{branch}: input ({damper['kind']}), max error {100 * b['max_error']:.3g} %")
    ax.axhline(0, color="0.5", lw=0.6)
    ax.axvline(0, color="0.5", lw=0.6)
    ax.set(xlabel="damper velocity (m/s, + bump)", ylabel="damper force (N, + resisting bump)",
           title=f"{axle} damper: force-velocity")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    cmap = plt.get_cmap("viridis")
    for i, loop in enumerate(loops):
        ax.plot(1000 * np.append(loop["displacement_m"], loop["displacement_m"][0]),
                np.append(loop["force_n"], loop["force_n"][0]), color=cmap(i / max(len(loops) - 1, 1)), lw=0.9,
                label=f"{loop['peak_velocity_m_s']:g} m/s")
    ax.set(xlabel="stroke (mm, + bump)", ylabel="damper force (N)",
           title=f"{axle} damper: loops at {2000 * damper['stroke_m']:.0f} mm stroke")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, alpha=0.3)
    save(fig, path)
    return path


def force_deflection_plot(axle: str, result: dict, strokes: dict, path: Path) -> Path:
    """The spring's force against its compression and the stops' force against wheel travel."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    spring, stroke = result["spring"], strokes["spring"]
    ax = axes[0]
    ax.plot(1000 * stroke["deflection_m"], stroke["force_n"], lw=1.2, label="dyno")
    ax.plot(1000 * np.asarray(spring["x"]), spring["input_n"], "kx", ms=7,
            label=f"input ({spring['kind']}), max error {100 * spring['max_error']:.3g} %")
    ax.axvline(1000 * spring["static_compression_m"], color="0.5", ls=":", lw=0.8, label="static")
    ax.set(xlabel="spring compression from free length (mm)", ylabel="spring force (N)", title=f"{axle} spring")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    if not result["stops"]:
        ax.text(0.5, 0.5, "no jounce bumper or rebound stop\n(the rigid travel limits only)", ha="center",
                va="center", transform=ax.transAxes)
    for (which, stop), colour in zip(result["stops"].items(), ("C3", "C4")):
        sign = 1.0 if which.startswith("jounce") else -1.0
        s = strokes["stops"][which]
        ax.plot(sign * 1000 * s["travel_m"], s["force_n"], color=colour, lw=1.2, label=f"{which}: dyno")
        ax.plot(sign * 1000 * s["path"]["travel_m"], s["path"]["force_n"], "o", color=colour, ms=3, mfc="none",
                label=f"{which}: in the car along its path, max error {100 * stop['path']['max_error']:.3g} %")
        ax.plot(sign * 1000 * np.asarray(stop["x"]), stop["input_n"], "kx", ms=7,
                label=f"{which}: input, max error {100 * stop['max_error']:.3g} %")
        ax.axvline(sign * 1000 * stop["gap_m"], color=colour, ls="--", lw=0.7)
    ax.set(xlabel="wheel travel from the design pose (mm, + jounce)", ylabel="stop force at the wheel (N)",
           title=f"{axle} stops (dashed: free gap)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    save(fig, path)
    return path


def dyno_plots(result: dict, curves: dict, folder: Path) -> list[Path]:
    """Every dyno plot into ``folder``; returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for axle, a in result["axles"].items():
        written.append(damper_plot(axle, a["damper"], curves[axle]["loops"], folder / f"{axle}_damper.png"))
        written.append(force_deflection_plot(axle, a, curves[axle], folder / f"{axle}_spring_stops.png"))
    return written
