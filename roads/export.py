"""Road exports: MuJoCo heightfield data, road.npz, trimesh meshes, ASAM OpenCRG, road.png.

MuJoCo heightfield convention (checked by ray casts in the tests): ``size = (rx, ry,
elevation, base)``; the field spans x in [-rx, rx] and y in [-ry, ry] about the geom
position, data are normalised to [0, 1] and scaled by ``elevation``; row 0 is y = -ry and
rows run in +y, columns in +x. The geom is placed at the grid centre with z = min height.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from roads.courses import Road
from roads.errors import RoadError

MIN_ELEVATION_M = 1e-4  # MuJoCo needs a positive elevation even for a flat road


def hfield(road: Road, base_m: float = 0.5) -> tuple[dict, np.ndarray]:
    """Template context (nrow, ncol, size, pos) and normalised data (nrow x ncol) of a road."""
    z = road.z_m
    z_min, z_max = float(z.min()), float(z.max())
    elevation = max(z_max - z_min, MIN_ELEVATION_M)
    data = (z - z_min) / elevation
    x, y = road.x_m, road.y_m
    ctx = {
        "nrow": int(z.shape[0]),
        "ncol": int(z.shape[1]),
        "size": [(x[-1] - x[0]) / 2, (y[-1] - y[0]) / 2, elevation, base_m],
        "pos": [(x[-1] + x[0]) / 2, (y[-1] + y[0]) / 2, z_min],
    }
    return ctx, data.astype(np.float32)


def save_npz(road: Road, path: Path) -> None:
    """road.npz: x_m (nx), y_m (ny), z_m (ny x nx), meta (JSON string)."""
    with open(path, "wb") as fh:
        np.savez_compressed(fh, x_m=road.x_m, y_m=road.y_m, z_m=road.z_m, meta=road.meta_json())


def load_npz(path: Path) -> Road:
    """A road from road.npz; a missing, truncated, corrupted or foreign file raises RoadError
    naming the file and what is wrong."""
    import zipfile
    import zlib

    path = Path(path)
    try:
        # open the file here: np.load leaves its own handle open when the zip is unreadable
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:
            missing = [k for k in ("x_m", "y_m", "z_m", "meta") if k not in f.files]
            if missing:
                raise RoadError(f"{path}: not a road.npz (missing arrays {missing})")
            x, y, z, meta = f["x_m"], f["y_m"], f["z_m"], json.loads(str(f["meta"]))
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        if isinstance(exc, RoadError):
            raise
        raise RoadError(f"{path}: not a readable road.npz (truncated or corrupted: {type(exc).__name__})") from None
    if x.ndim != 1 or y.ndim != 1 or z.shape != (y.size, x.size) or x.size < 2 or y.size < 2:
        raise RoadError(f"{path}: grid shapes do not fit (x {x.shape}, y {y.shape}, z {z.shape})")
    if not (np.isfinite(z).all() and np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)):
        raise RoadError(f"{path}: heights must be finite and the grid increasing")
    if not isinstance(meta, dict):
        raise RoadError(f"{path}: meta is not a JSON object")
    return Road(x, y, z, meta)


def mesh(road: Road, max_dx_m: float = 0.05):
    """A trimesh surface of the road (decimated along x to at most ``max_dx_m``, keeping the
    obstacle's corners), for viewers and other tools."""
    import trimesh

    step = max(1, int(round(max_dx_m / road.dx_m)))
    keep = np.zeros(road.x_m.size, dtype=bool)
    keep[::step] = True
    keep[-1] = True
    obs = road.obstacle()
    if obs is not None:  # keep every sample of the obstacle and its edges
        keep |= (road.x_m >= obs.start_m - road.dx_m) & (road.x_m <= obs.end_m + road.dx_m)
    x = road.x_m[keep]
    z = road.z_m[:, keep]
    ny, nx = z.shape
    xx, yy = np.meshgrid(x, road.y_m)
    vertices = np.column_stack([xx.ravel(), yy.ravel(), z.ravel()])
    idx = np.arange(ny * nx).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def write_crg(road: Road, path: Path) -> None:
    """ASAM OpenCRG ASCII file: straight reference line along x, long sections across y.

    Layout: $CT comment block, $ROAD_CRG header (u start/end/increment, v right/left/
    increment), $KD_Definition (#:LRFI, free-format ASCII: one line per u with the
    reference u and the heights of every long section from right to left), then the data.
    """
    y = road.y_m
    lines = [
        "$CT",
        "ridesim road (OpenCRG ASCII, free format)",
        f"meta: {road.meta_json()}",
        "$",
        "$ROAD_CRG",
        f"REFERENCE_LINE_START_U = {road.x_m[0]:.6f}",
        f"REFERENCE_LINE_END_U = {road.x_m[-1]:.6f}",
        f"REFERENCE_LINE_INCREMENT = {road.dx_m:.6f}",
        f"LONG_SECTION_V_RIGHT = {y[0]:.6f}",
        f"LONG_SECTION_V_LEFT = {y[-1]:.6f}",
        f"LONG_SECTION_V_INCREMENT = {y[1] - y[0]:.6f}",
        "$",
        "$KD_Definition",
        "#:LRFI",
        "D:reference line u,m",
        *[f"D:long section {i + 1},m" for i in range(y.size)],
        "$",
    ]
    data = np.column_stack([road.x_m, road.z_m.T])
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
        np.savetxt(fh, data, fmt="%.6f")


def read_crg(path: Path) -> Road:
    """Read an OpenCRG ASCII file written by ``write_crg`` (or a compatible LRFI file)."""
    header: dict[str, float] = {}
    meta: dict = {}
    text = Path(path).read_text().splitlines()
    try:
        body = text.index("#:LRFI")
    except ValueError:
        raise RoadError(f"{path}: not an OpenCRG ASCII file (no #:LRFI data definition)") from None
    for line in text[:body]:
        if "=" in line:
            key, _, value = line.partition("=")
            header[key.strip()] = float(value)
        elif line.startswith("meta: "):
            meta = json.loads(line[6:])
    start = next(i for i in range(body + 1, len(text)) if text[i].strip() == "$") + 1
    data = np.loadtxt(text[start:], ndmin=2)
    v_right, v_left = header["LONG_SECTION_V_RIGHT"], header["LONG_SECTION_V_LEFT"]
    ny = data.shape[1] - 1
    y = np.linspace(v_right, v_left, ny)
    return Road(data[:, 0], y, data[:, 1:].T.copy(), meta)


def plot_road(road: Road, path: Path, speed_mps: float | None = None) -> None:
    """road.png: both track profiles, the obstacle zoomed, the measured PSD vs the ISO band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    from roads.iso8608 import BAND, ISO_CLASSES, class_psd

    half = road.meta.get("track_m", 1.5) / 2
    left, right = road.track(half), road.track(-half)
    obs = road.obstacle()
    roughness = left - (obs.profile(road.x_m) if obs is not None else 0.0)
    fig, axes = plt.subplots(3, 1, figsize=(10, 10))
    ax = axes[0]
    ax.plot(road.x_m, 1000 * left, lw=0.6, label="left track")
    ax.plot(road.x_m, 1000 * right, lw=0.6, label="right track")
    ax.set(xlabel="x (m)", ylabel="height (mm)", title=f"{road.meta.get('course')} course")
    ax.legend()
    ax = axes[1]
    if obs is not None:
        sel = (road.x_m > obs.start_m - 0.3) & (road.x_m < obs.end_m + 0.3)
        ax.plot(1000 * (road.x_m[sel] - obs.start_m), 1000 * left[sel], ".-", ms=3)
        ax.set(xlabel="x from obstacle start (mm)", ylabel="height (mm)",
               title=f"{obs.shape}: base {1000 * obs.base_m:.0f} mm, top {1000 * obs.top_m:.0f} mm, "
                     f"height {1000 * obs.height_m:.0f} mm")
    else:
        ax.text(0.5, 0.5, "no obstacle on this course", ha="center", transform=ax.transAxes)
    ax = axes[2]
    cls = road.meta.get("iso_class")
    if cls:
        nper = int(2 ** np.floor(np.log2(min(roughness.size, 100.0 / road.dx_m))))
        n, g = welch(roughness - roughness.mean(), fs=1.0 / road.dx_m, nperseg=nper)
        sel = (n >= BAND[0]) & (n <= BAND[1])
        ax.loglog(n[sel], g[sel], lw=0.8, label="left track roughness (Welch, obstacle removed)")
        nn = np.geomspace(*BAND, 50)
        ax.loglog(nn, class_psd(nn, cls), "k", label=f"ISO 8608 class {cls}")
        g0 = ISO_CLASSES[cls]
        ax.fill_between(nn, 0.5 * g0 * (nn / 0.1) ** -2, 2 * g0 * (nn / 0.1) ** -2, color="k",
                        alpha=0.1, label="class bounds")
        ax.set(xlabel="spatial frequency n (cycles/m)", ylabel="Gd (m^3)")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "flat road: no roughness", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
