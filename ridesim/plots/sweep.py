"""Sweep plots: overlays of every run (time and PSD, front and rear) and metrics against speed or factor."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridesim import comfort
from ridesim.names import (
    point_az_wk,
    susp_defl,
    tire_fz,
)
from ridesim.plots.common import LABEL, plt, save


def overlay_plots(runs: list[tuple[str, dict, dict]], folder: Path, title: str) -> list[Path]:
    """Sweep overlays: ``runs`` is [(label, signals, summary)], one per speed or factor."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    groups = {
        "floor": ("front_floor", "rear_floor"),
        "seat_rail": ("front_seat_rail", "rear_seat_rail"),
    }
    for gname, pts in groups.items():
        fig, axes = plt.subplots(2, 2, figsize=(13, 8))
        for label, sig, summ in runs:
            fs = summ["sim"]["output_rate_hz"]
            timing = summ.get("bump_timing_s")
            t0 = timing["front_first_s"] if timing else sig["time_s"][0]
            for row, p in enumerate(pts):
                axes[row, 0].plot(sig["time_s"] - t0, sig[point_az_wk(p)], lw=0.7, label=label)
                f, g = comfort.psd(sig[point_az_wk(p)], fs)
                axes[row, 1].loglog(f[1:], g[1:], lw=0.7, label=label)
        for row, p in enumerate(pts):
            axes[row, 0].set(title=f"{LABEL[p]}: Wk-weighted acceleration", xlabel="time from bump (s)",
                             ylabel="m/s^2")
            axes[row, 1].set(title=f"{LABEL[p]}: PSD", xlabel="Hz", ylabel="(m/s^2)^2/Hz", xlim=(0.5, 100))
            for ax in axes[row]:
                ax.legend(fontsize=7)
        fig.suptitle(title)
        save(fig, folder / f"overlay_{gname}.png")
        written.append(folder / f"overlay_{gname}.png")
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    for label, sig, summ in runs:
        fs = summ["sim"]["output_rate_hz"]
        timing = summ.get("bump_timing_s")
        t0 = timing["front_first_s"] if timing else sig["time_s"][0]
        for row, corner in enumerate(("fl", "rl")):
            axes[row, 0].plot(sig["time_s"] - t0, sig[tire_fz(corner)], lw=0.7, label=label)
            axes[row, 1].plot(sig["time_s"] - t0, 1000 * sig[susp_defl(corner)], lw=0.7, label=label)
    for row, name in enumerate(("front", "rear")):
        axes[row, 0].set(title=f"{name} tyre load (left)", xlabel="time from bump (s)", ylabel="N")
        axes[row, 1].set(title=f"{name} suspension deflection (left)", xlabel="time from bump (s)",
                         ylabel="mm")
        for ax in axes[row]:
            ax.legend(fontsize=7)
    fig.suptitle(title)
    save(fig, folder / "overlay_wheels.png")
    written.append(folder / "overlay_wheels.png")
    return written


def metric_plots(rows: list[dict], x_key: str, x_label: str, folder: Path) -> Path:
    """Every comfort and axle metric against the swept quantity."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if r.get("ok")]
    keys = [k for k in ok[0] if k not in (x_key, "ok", "label") and isinstance(ok[0][k], (int, float))
            and not isinstance(ok[0][k], bool)] if ok else []
    ncol = 4
    nrow = max(1, int(np.ceil(len(keys) / ncol)))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4 * ncol, 2.6 * nrow), squeeze=False)
    x = [r[x_key] for r in ok]
    for ax, key in zip(axes.ravel(), keys):
        ax.plot(x, [r[key] for r in ok], "o-", ms=3)
        ax.set_title(key, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel(x_label, fontsize=7)
    for ax in axes.ravel()[len(keys):]:
        ax.axis("off")
    path = folder / "metrics.png"
    save(fig, path)
    return path
