"""Plots of the 7-DOF linear model: FRFs, mode shapes, spring/damper sensitivity."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridesim.plots.common import plt, save


def linear_plots(p, folder: Path, iso_class: str, speed_kmh: float) -> list[Path]:
    """FRFs, mode shapes and the spring/damper sensitivity of the 7-DOF model."""
    from ridesim import linear

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    f = np.geomspace(0.3, 40, 400)
    h = linear.frf(p, f)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    groups = ((0, 4, "point acceleration per road height ((m/s^2)/m)"),
              (4, 8, "tyre dynamic load per road height (N/m)"),
              (8, 12, "suspension deflection per road height (m/m)"))
    for ax, (lo, hi, title) in zip(axes, groups):
        for i in range(lo, hi):
            ax.loglog(f, np.abs(h[:, i, :].sum(axis=1)), lw=0.9, label=linear.OUTPUTS[i])
        ax.set(xlabel="frequency (Hz)", title=title + "\nall four wheels in phase")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    save(fig, folder / "linear_frf.png")
    written.append(folder / "linear_frf.png")

    fig, axes = plt.subplots(1, 7, figsize=(16, 3.6), sharey=True)
    labels = ["z", "roll", "pitch", "fl", "fr", "rl", "rr"]
    # names, frequencies and shapes from the same (damped) eigenvectors
    for ax, (name, freq, zeta, shape) in zip(axes, linear.mode_shapes(p)):
        ax.bar(labels, shape, color=["C0"] * 3 + ["C1"] * 4)
        ax.set_title(f"{name}\n{freq:.2f} Hz, damping {zeta:.2f}", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle("mode shapes (displacements, normalised)")
    save(fig, folder / "linear_modes.png")
    written.append(folder / "linear_modes.png")

    factors = np.geomspace(0.5, 2.0, 13)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for dv_i, dv in enumerate(linear.STUDY_VARIABLES):
        grid = np.ones((factors.size, 4))
        grid[:, dv_i] = factors
        out = linear.batch_rms(p, grid, iso_class, speed_kmh)
        style = dict(color=f"C{dv_i}")
        axes[0].plot(factors, out["front_seat_rail_az_wk"], "-", label=f"{dv}: front seat rail", **style)
        axes[0].plot(factors, out["rear_seat_rail_az_wk"], "--", label=f"{dv}: rear seat rail", **style)
        axes[1].plot(factors, out["front_rel_dyn_load"], "-", label=f"{dv}: front", **style)
        axes[1].plot(factors, out["rear_rel_dyn_load"], "--", label=f"{dv}: rear", **style)
        axes[2].plot(factors, 1000 * out["front_susp_defl_m"], "-", label=f"{dv}: front", **style)
        axes[2].plot(factors, 1000 * out["rear_susp_defl_m"], "--", label=f"{dv}: rear", **style)
    for ax, title in zip(axes, ("Wk-weighted RMS (m/s^2)", "RMS relative dynamic tyre load",
                                "RMS suspension deflection (mm)")):
        ax.set(xscale="log", xlabel="scale factor", title=f"{title}, class {iso_class}, {speed_kmh:g} km/h")
        ax.legend(fontsize=6)
        ax.grid(True, alpha=0.3)
    save(fig, folder / "linear_sensitivity.png")
    written.append(folder / "linear_sensitivity.png")
    return written
