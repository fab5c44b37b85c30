"""Per-run plots: time histories, running RMS, PSDs, front vs rear."""

from __future__ import annotations

from pathlib import Path

from ridesim import comfort
from ridesim.names import (
    CORNERS,
    POINTS,
    point_az,
    point_az_wk,
    road_z,
    susp_defl,
    tire_fz,
)
from ridesim.plots.common import LABEL, acc_unit, mark_bump, plt, save


def run_plots(result, summary: dict, folder: Path, units: str = "m/s2") -> list[Path]:
    """Per-run plots into ``folder`` (accelerations in ``units``: m/s2 or g); returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sig, fs = result.signals, result.fs_hz
    t = sig["time_s"]
    written = []
    speed = summary["speed_kmh"]
    loc, glob = summary["windows_s"]["local"], summary["windows_s"]["global"]
    scale, unit = acc_unit(units)

    fig, axes = plt.subplots(4, 1, figsize=(11, 11), sharex=True)
    for ax, p in zip(axes, POINTS):
        ax.plot(t, scale * sig[point_az(p)], lw=0.6, color="0.6", label="unweighted")
        ax.plot(t, scale * sig[point_az_wk(p)], lw=0.8, label="Wk weighted")
        mark_bump(ax, summary)
        ax.set(ylabel=f"a_z ({unit})", title=f"{LABEL[p]} vertical acceleration, {speed:g} km/h")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    save(fig, folder / "accelerations.png")
    written.append(folder / "accelerations.png")

    fig, axes = plt.subplots(4, 1, figsize=(11, 11), sharex=True)
    for ax, p in zip(axes, POINTS):
        a_w = sig[point_az_wk(p)]
        ax.plot(t, scale * comfort.running_rms(a_w, fs, loc), label=f"RmsLocal (M = {loc:.3f} s)")
        ax.plot(t, scale * comfort.running_rms(a_w, fs, glob), label=f"RmsGlobal (M = {glob:.3f} s)")
        pm = summary["points"][p]
        if pm.get("delta_rms_local") is not None:
            ax.axhline(scale * pm["rms_local_before"], color="C0", ls=":", lw=0.8)
            ax.axhline(scale * pm["rms_global_before"], color="C1", ls=":", lw=0.8)
            ax.set_title(f"{LABEL[p]}: DeltaRmsLocal {scale * pm['delta_rms_local']:.3f}, "
                         f"DeltaRmsGlobal {scale * pm['delta_rms_global']:.3f} {unit} (window start at t0)")
        else:
            ax.set_title(f"{LABEL[p]}: running RMS")
        mark_bump(ax, summary)
        ax.set_ylabel(f"RMS a_w ({unit})")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("window start t0 (s)")
    save(fig, folder / "running_rms.png")
    written.append(folder / "running_rms.png")

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for p in POINTS:
        f, g = comfort.psd(scale * sig[point_az_wk(p)], fs)
        axes[0].loglog(f[1:], g[1:], lw=0.8, label=LABEL[p])
    axes[0].set(xlabel="frequency (Hz)", ylabel=f"PSD (({unit})²/Hz)", title="Wk-weighted accelerations",
                xlim=(0.5, 100))
    for c in CORNERS:
        f, g = comfort.psd(sig[tire_fz(c)], fs)
        axes[1].loglog(f[1:], g[1:], lw=0.8, label=c)
        f, g = comfort.psd(sig[susp_defl(c)], fs)
        axes[2].loglog(f[1:], g[1:], lw=0.8, label=c)
    axes[1].set(xlabel="frequency (Hz)", ylabel="PSD (N^2/Hz)", title="tyre loads", xlim=(0.5, 100))
    axes[2].set(xlabel="frequency (Hz)", ylabel="PSD (m^2/Hz)", title="suspension deflections",
                xlim=(0.5, 100))
    for ax in axes:
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    save(fig, folder / "psd.png")
    written.append(folder / "psd.png")

    fig, axes = plt.subplots(3, 1, figsize=(11, 9), sharex=True)
    for c in CORNERS:
        axes[0].plot(t, 1000 * sig[road_z(c)], lw=0.8, label=c)
        axes[1].plot(t, sig[tire_fz(c)], lw=0.8, label=c)
        axes[2].plot(t, 1000 * sig[susp_defl(c)], lw=0.8, label=c)
    axes[0].set(ylabel="mm", title="road input under each tyre (enveloped)")
    axes[1].set(ylabel="N", title="vertical tyre load")
    axes[2].set(ylabel="mm", title="suspension deflection (+ jounce, 0 = static)")
    for a in ("front", "rear"):
        lim = summary["axles"][a]["limit_travel_m"] * 1000
        axes[2].axhline(lim, color="r", ls=":", lw=0.8)
    _mark_stops(axes[2], result, summary)
    for ax in axes:
        mark_bump(ax, summary)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    save(fig, folder / "wheels.png")
    written.append(folder / "wheels.png")
    return written


def _mark_stops(ax, result, summary: dict) -> None:
    """Where the jounce bumpers and rebound stops engage: their free gaps as dashed lines (one
    per axle) and the time on a stop shaded (any corner)."""
    vehicle = summary.get("vehicle") or {}
    styles = {"jounce_bumper": (1.0, "tab:red"), "rebound_stop": (-1.0, "tab:purple")}
    for axle in ("front", "rear"):
        for which, (sign, color) in styles.items():
            stop = (vehicle.get(axle) or {}).get(which)
            if stop:
                ax.axhline(sign * 1000 * stop["gap_m"], color=color, ls="--", lw=0.7,
                           label=f"{axle} {which.replace('_', ' ')} engages")
    t = result.signals["time_s"]
    for which, (_, color) in styles.items():
        on = None
        for groups in result.stop_forces.values():
            if which in groups:
                on = groups[which] > 0 if on is None else on | (groups[which] > 0)
        if on is not None and on.any():
            ax.fill_between(t, 0, 1, where=on, transform=ax.get_xaxis_transform(), color=color, alpha=0.15, lw=0)
