"""Replay a run in the rerun viewer: the road, the car's parts, tyre loads and every signal.

Replay never re-simulates: a run folder keeps ``model.xml`` (geometry), ``poses.npz``
(generalised positions at 100 Hz), ``signals.parquet`` and ``summary.json``. Entity paths:
``world/road``, ``world/car/<body>`` (a Transform3D per pose, the body's meshes below it),
``world/car/body/<point>`` (measuring points), ``world/tyre_load/<corner>`` (arrows, 1 m per
10 kN), ``signals/<column>`` and ``signals/rms_local|rms_global/<point>`` (time series on
the ``sim_time`` timeline). Recordings of one sweep share an application id.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from ridesim import comfort
from ridesim.errors import InputError, RunFailed
from ridesim.io.readers import read_model, read_poses, read_signals, read_summary
from ridesim.names import CORNERS, HUB, POINTS, corner_part, point_az_wk, signal_columns, tire_fz
from roads.courses import Road
from roads.errors import RoadError
from roads.spec import RoadSpec

APP_ID = "ridesim"
NEWTON_PER_M = 1.0e4  # tyre-load arrow scale


def _geom_mesh(m: mujoco.MjModel, g: int):
    import trimesh

    kind, size = m.geom_type[g], m.geom_size[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[10, 10])
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    elif kind in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    else:
        return None
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.geom_quat[g])
    tf = np.eye(4)
    tf[:3, :3] = rot.reshape(3, 3)
    tf[:3, 3] = m.geom_pos[g]
    mesh.apply_transform(tf)
    return mesh


def car_meshes(m: mujoco.MjModel) -> dict[str, list]:
    """Visual meshes of each body in its own frame (group 1 geoms: the model's geometry)."""
    out: dict[str, list] = {}
    for g in range(m.ngeom):
        body = m.geom_bodyid[g]
        if body == 0 or m.geom_group[g] != 1:
            continue
        mesh = _geom_mesh(m, g)
        if mesh is not None:
            out.setdefault(m.body(body).name, []).append((mesh, m.geom_rgba[g]))
    return out


def _road_mesh(summary: dict, run_dir: Path, m: mujoco.MjModel):
    from ridesim.names import BODY
    from ridesim.params import vehicle_from_dict
    from roads.export import mesh

    try:
        road = RoadSpec.from_dict(summary.get("road_spec")).build()
    except (RoadError, TypeError) as exc:
        raise InputError(f"{run_dir / 'summary.json'}: its road_spec does not rebuild the road ({exc})") from None
    placement = summary["sim"]["placement"]
    # road x = world x + front_axle_start_m - the model's own front-axle x (0 for the road-following
    # cars; the contact car is built at its road x), as ridesim.sim.scene places the road
    start_x = float(m.body(BODY).pos[0] - vehicle_from_dict(summary["vehicle"]).cog_position(0.0)[0])
    s0 = placement["front_axle_start_m"]
    lo = max(0.0, s0 - summary["vehicle"]["body"]["cog_to_front_axle_m"] - summary["vehicle"]["body"]
             ["cog_to_rear_axle_m"] - 2.0)
    hi = min(road.length_m, s0 + summary["speed_kmh"] / 3.6 * placement["t_end_s"] + 2.0)
    keep = (road.x_m >= lo) & (road.x_m <= hi)
    cropped = Road(road.x_m[keep] - s0 + start_x, road.y_m, road.z_m[:, keep] - placement.get("road_offset_m", 0.0),
                   road.meta)
    surface = mesh(cropped)
    return surface


def _log_mesh(rec, path: str, mesh, rgba) -> None:
    import rerun as rr

    color = (np.asarray(rgba[:3]) * 255).astype(np.uint8)
    rec.log(path, rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.faces,
                            vertex_normals=mesh.vertex_normals, albedo_factor=color), static=True)


def blueprint():
    """The viewer layout: the 3-D scene beside accelerations, tyre loads and running RMS."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="car and road"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="signals", contents=[f"signals/{point_az_wk(p)}" for p in POINTS],
                                   name="Wk-weighted accelerations"),
                rrb.TimeSeriesView(origin="signals", contents=[f"signals/{tire_fz(c)}" for c in CORNERS],
                                   name="tyre loads"),
                rrb.TimeSeriesView(origin="signals", contents=["signals/rms_local/**", "signals/rms_global/**"],
                                   name="running RMS"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def record_run(run_dir: Path, rrd: Path | None = None, spawn: bool = False, app_id: str = APP_ID) -> Path | None:
    """Write (or show) the rerun recording of one run folder.

    Every file of the folder is read and checked before the recording is opened, so a bad
    file (InputError, naming it) leaves nothing written. A failed run raises RunFailed.
    """
    import rerun as rr

    run_dir = Path(run_dir)
    summary = read_summary(run_dir / "summary.json")
    if not summary["ok"]:
        raise RunFailed(f"{run_dir}: the run failed ({summary['error']}); nothing to replay")
    m = read_model(run_dir / "model.xml")
    d = mujoco.MjData(m)
    poses = read_poses(run_dir / "poses.npz", m.nq)
    times, qpos = poses["time_s"], poses["qpos"]
    sig = read_signals(run_dir / "signals.parquet", signal_columns())
    road_surface = _road_mesh(summary, run_dir, m)
    rec = rr.RecordingStream(app_id, recording_id=f"{run_dir.parent.name}/{run_dir.name}")
    if spawn:
        rec.spawn()
    rrd = Path(rrd) if rrd else None
    if rrd is not None:
        rec.save(rrd)
    rec.send_blueprint(blueprint())
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    _log_mesh(rec, "world/road", road_surface, (0.45, 0.45, 0.45, 1.0))
    meshes = car_meshes(m)
    for body, parts in meshes.items():
        for i, (mesh, rgba) in enumerate(parts):
            _log_mesh(rec, f"world/car/{body}/geom{i}", mesh, rgba)
    for p in POINTS:
        site = m.site(p)
        rec.log(f"world/car/body/{p}", rr.Points3D([m.site_pos[site.id]], radii=0.03, colors=[255, 40, 20],
                                                   labels=[p]), static=True)
    # poses: one Transform3D per body per frame, sent as columns
    bodies = list(meshes)
    pos = np.zeros((len(times), len(bodies), 3))
    quat = np.zeros((len(times), len(bodies), 4))
    hubs = np.zeros((len(times), len(CORNERS), 3))
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for j, body in enumerate(bodies):
            pos[k, j] = d.xpos[m.body(body).id]
            quat[k, j] = d.xquat[m.body(body).id]
        for j, c in enumerate(CORNERS):
            hubs[k, j] = d.site_xpos[m.site(corner_part(c, HUB)).id]
    timeline = rr.TimeColumn("sim_time", duration=times)
    for j, body in enumerate(bodies):
        xyzw = quat[:, j][:, [1, 2, 3, 0]]  # MuJoCo w-first, rerun x-first
        rec.send_columns(f"world/car/{body}", indexes=[timeline],
                         columns=rr.Transform3D.columns(translation=pos[:, j], quaternion=xyzw))
    t_sig = sig["time_s"]
    for j, c in enumerate(CORNERS):
        load = np.interp(times, t_sig, sig[tire_fz(c)])
        vectors = np.zeros((len(times), 3))
        vectors[:, 2] = load / NEWTON_PER_M
        origins = hubs[:, j] - np.array([0.0, 0.0, summary["vehicle"]["tyre"]["unloaded_radius_m"]])
        rec.send_columns(f"world/tyre_load/{c}", indexes=[timeline],
                         columns=rr.Arrows3D.columns(origins=origins, vectors=vectors).partition([1] * len(times)))
    sig_time = rr.TimeColumn("sim_time", duration=t_sig)
    for name, values in sig.items():
        if name != "time_s":
            rec.send_columns(f"signals/{name}", indexes=[sig_time], columns=rr.Scalars.columns(scalars=values))
    fs = summary["sim"]["output_rate_hz"]
    for kind in ("local", "global"):
        window = summary["windows_s"][kind]
        for p in POINTS:
            curve = comfort.running_rms(sig[point_az_wk(p)], fs, window)
            ok = np.isfinite(curve)
            rec.send_columns(f"signals/rms_{kind}/{p}", indexes=[rr.TimeColumn("sim_time", duration=t_sig[ok])],
                             columns=rr.Scalars.columns(scalars=curve[ok]))
    rec.flush()
    rec.disconnect()
    return rrd


def run_folders(path: Path) -> list[Path]:
    """A run folder, or the run folders of a sweep (those with a finished summary.json)."""
    path = Path(path)
    if (path / "summary.json").exists():
        return [path]
    return sorted(p.parent for p in path.glob("*/summary.json"))


def replay_folder(run_dir: Path, save: Path | None = None, spawn: bool = False) -> list[Path | None]:
    """Recordings of a run folder (``save`` = the .rrd) or of every run of a sweep folder
    (``save`` = a folder for one .rrd per run; default: ``replay.rrd`` in each run folder).
    Returns the files written."""
    run_dir = Path(run_dir)
    runs = run_folders(run_dir)
    if not runs:
        raise InputError(f"RUN_DIR {run_dir}: no finished run (summary.json) here or one level below")
    sweep = len(runs) > 1 or runs[0] != run_dir
    app_id = f"{APP_ID}-sweep-{run_dir.resolve().name}" if sweep else APP_ID
    written = []
    for folder in runs:
        if save is None:
            target = folder / "replay.rrd"
        elif sweep:
            Path(save).mkdir(parents=True, exist_ok=True)
            target = Path(save) / f"{folder.name}.rrd"
        else:
            target = Path(save)
        written.append(record_run(folder, target, spawn=spawn, app_id=app_id))
    return written
