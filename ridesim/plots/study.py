"""Study figures that no single run or sweep draws: the paper's Figs 8-10.

Figs 4-7 are the speed sweep's overlays and Figs 11-12 the optimisation's objective pairs;
these add the one-at-a-time factors on the rear seat rail (Figs 8-9) and the local/global
running RMS at 30 km/h (Fig 10). Accelerations in g, the paper's unit, with m/s² on request.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridesim import comfort
from ridesim.names import POINTS, point_az_wk
from ridesim.plots.common import LABEL, plt, save
from ridesim.plots.sweep import _colour, acc_unit


def _time_from_bump(sig: dict, summary: dict) -> np.ndarray:
    timing = summary.get("bump_timing_s")
    return sig["time_s"] - (timing["front_first_s"] if timing else sig["time_s"][0])


def factor_figure(runs: dict[str, list[tuple[float, dict, dict]]], path: Path, units: str = "g") -> Path:
    """Rear seat rail Wk acceleration over the bump for each variable at each factor (Figs 8-9):
    ``runs`` maps a design variable to [(factor, signals, summary)]."""
    scale, unit = acc_unit(units)
    names = list(runs)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharey=True)
    for ax, name in zip(axes.flat, names):
        for i, (factor, sig, summary) in enumerate(sorted(runs[name], key=lambda r: r[0])):
            ax.plot(_time_from_bump(sig, summary), scale * sig[point_az_wk("rear_seat_rail")], lw=0.8,
                    color=_colour(i), label=f"{name.replace('_', ' ')} x{factor:g}")
        ax.set(title=f"rear seat rail, {name.replace('_', ' ')} one at a time (30 km/h)",
               xlabel="time from bump (s)", ylabel=f"Wk-weighted acceleration ({unit})", xlim=(-0.3, 1.5))
        ax.legend(fontsize=8)
    save(fig, path)
    return path


def running_rms_figure(sig: dict, summary: dict, path: Path, units: str = "g") -> Path:
    """Local and global running RMS of the Wk acceleration at the four points (Fig 10)."""
    scale, unit = acc_unit(units)
    fs = summary["sim"]["output_rate_hz"]
    windows = summary["windows_s"]
    t = _time_from_bump(sig, summary)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True)
    for ax, point in zip(axes.T.flat, POINTS):
        a = scale * sig[point_az_wk(point)]
        for i, (name, window) in enumerate(windows.items()):
            ax.plot(t, comfort.running_rms(a, fs, window), lw=1.0, color=_colour(i),
                    label=f"Rms{name.capitalize()} (window {1000 * window:.0f} ms)")
        ax.set(title=LABEL[point], xlabel="window start, time from bump (s)", ylabel=f"running RMS ({unit})",
               xlim=(-0.8, 1.5))
        ax.legend(fontsize=8)
    fig.suptitle(f"local and global running RMS at {summary['speed_kmh']:g} km/h (study eq 24, Fig 10)")
    save(fig, path)
    return path
