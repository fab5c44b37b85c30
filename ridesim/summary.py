"""summary.json: the comfort indices, axle statistics, objectives and constraints of a run."""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import asdict

import numpy as np

from ridesim import comfort
from ridesim.names import AXLE_CORNERS, CORNERS, OBJECTIVES, POINTS, point_az_wk, susp_defl, tire_fz
from ridesim.params import Vehicle
from ridesim.sim.config import SimConfig
from ridesim.sim.result import SimResult
from ridesim.tyre import resolved
from ridesim.version import __version__
from roads.courses import Road
from roads.spec import RoadSpec

# sim.config in summary.json holds every setting but these two, which the contract places at
# the top (speed_kmh) and in sim (tire_model); config_from_summary puts them back
_CONFIG_ELSEWHERE = ("speed_kmh", "tyre_model")


def versions() -> dict[str, str]:
    """Versions of ridesim and of the libraries that change its numbers."""
    import mujoco
    import scipy

    return {"ridesim": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version()}


def vehicle_record(vehicle: Vehicle) -> dict:
    """The vehicle as keys and records see it: a tyre file by its content hash, not its path
    (a folder moved or copied elsewhere still matches)."""
    data = vehicle.model_dump(mode="json")
    data["tyre"].pop("file", None)
    return data


def config_key(vehicle: Vehicle, road_spec: RoadSpec, cfg: SimConfig) -> str:
    """Hash of everything that changes a run's result (used to reuse finished runs)."""
    blob = json.dumps({"vehicle": vehicle_record(vehicle), "road": asdict(road_spec),
                       "sim": asdict(cfg), "version": __version__}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def config_from_summary(summary: dict) -> SimConfig:
    """The SimConfig a summary was made with."""
    stored = dict(summary["sim"]["config"])
    stored.update(speed_kmh=summary["speed_kmh"], tyre_model=summary["sim"]["tire_model"])
    return SimConfig.from_dict(stored)


def build_summary(result: SimResult, vehicle: Vehicle, road: Road, cfg: SimConfig,
                  road_spec: RoadSpec | None = None) -> dict:
    """summary.json of a run (docs/contract.md#summary-json): inputs, settings, point and axle metrics,
    objectives f1..f12 and constraints. ``road_spec`` (stored as ``road_spec``) lets
    ``ridesim run --from`` and replay rebuild the road exactly."""
    config = {k: v for k, v in asdict(cfg).items() if k not in _CONFIG_ELSEWHERE}
    out = {
        "ok": result.ok,
        "error": result.error,
        "ridesim_version": __version__,
        "versions": versions(),
        "config_key": config_key(vehicle, road_spec, cfg) if road_spec is not None else None,
        "speed_kmh": cfg.speed_kmh,
        "vehicle": vehicle.model_dump(mode="json"),
        "road": dict(road.meta),
        "road_spec": asdict(road_spec) if road_spec is not None else None,
        "sim": {"timestep_s": cfg.timestep_s, "tire_model": resolved(cfg.tyre_model),
                "wall_time_s": result.wall_time_s, "build_time_s": result.build_time_s,
                "steps": result.steps, "output_rate_hz": result.fs_hz, "config": config,
                "placement": result.placement},
        "points": None, "axles": None, "objectives": None, "constraints": None, "iso2631": None,
        "lift_off": result.lift_off or None,
        # per corner and stop: time on it and its peak force (cars with stop tables only)
        **({"stops": result.stops} if result.stops else {}),
        "notes": list(result.notes),
        "tyre_passes": result.tyre_passes,
    }
    if not result.ok:
        return out
    sig, fs = result.signals, result.fs_hz
    t0 = float(sig["time_s"][0])
    points = {p: comfort.point_metrics(sig[point_az_wk(p)], fs, vehicle.wheelbase_m, cfg.speed_kmh,
                                       result.timing, t0) for p in POINTS}
    tyre = {c: sig[tire_fz(c)] for c in CORNERS}
    defl = {c: sig[susp_defl(c)] for c in CORNERS}
    axles = {a: comfort.axle_metrics(tyre, result.static_loads_n, defl, cs, vehicle.axle(a).limit_travel_m)
             for a, cs in AXLE_CORNERS.items()}
    for a, cs in AXLE_CORNERS.items():
        axles[a]["static_load_n"] = float(np.mean([result.static_loads_n[c] for c in cs]))
    windows = comfort.study_windows_s(vehicle.wheelbase_m, cfg.speed_kmh)
    out.update(points=points, axles=axles, windows_s={"local": windows[0], "global": windows[1]},
               constraints=comfort.travel_constraints(axles),
               iso2631=iso2631_points(points, len(sig["time_s"]) / fs))
    out["objectives"] = comfort.objectives(points, axles) if result.timing else None
    if result.timing:
        out["bump_timing_s"] = asdict(result.timing)
    return out


def study_objectives(result: SimResult, vehicle: Vehicle, cfg: SimConfig) -> tuple[dict | None, dict | None]:
    """The objectives f1..f12 and the travel constraints of a run, computed alone (what an
    optimiser's evaluation needs, without the rest of summary.json): each objective from the
    table names.OBJECTIVES with the same functions as build_summary, so the numbers are the
    summary's bit for bit. (None, None) for a failed run or one without an obstacle."""
    if not result.ok or not result.timing:
        return None, None
    sig, fs = result.signals, result.fs_hz
    t0 = float(sig["time_s"][0])
    windows = dict(zip(("delta_rms_local", "delta_rms_global"),
                       comfort.study_windows_s(vehicle.wheelbase_m, cfg.speed_kmh)))
    tyre = {c: sig[tire_fz(c)] for c in CORNERS}
    defl = {c: sig[susp_defl(c)] for c in CORNERS}
    axles = {a: comfort.axle_metrics(tyre, result.static_loads_n, defl, cs, vehicle.axle(a).limit_travel_m)
             for a, cs in AXLE_CORNERS.items()}
    objectives = {}
    for o in OBJECTIVES:
        if o.kind == "point":
            a_w = sig[point_az_wk(o.source)]
            objectives[o.name] = comfort.delta_rms(a_w, fs, windows[o.metric], result.timing, t0)["delta"]
        else:
            objectives[o.name] = axles[o.source][o.metric]
    return objectives, comfort.travel_constraints(axles)


def iso2631_points(points: dict, duration_s: float) -> dict[str, dict]:
    """The ``iso2631`` block of summary.json: per measuring point the ISO 2631-1 reading
    (comfort.iso2631_reading) from the point's metrics. a_w is the point's Wk-weighted vertical
    r.m.s. (only the z axis is simulated, so there is no multi-axis sum); T is the record length."""
    return {p: comfort.iso2631_reading(m["rms"], m["crest_factor"], m["mtvv"], m["vdv"], duration_s)
            for p, m in points.items()}


def flat_metrics(summary: dict) -> dict[str, float | None]:
    """One row of sweep.csv: the summary's numbers with dotted names."""
    row: dict[str, float | None] = {"speed_kmh": summary["speed_kmh"], "ok": summary["ok"]}
    for group in ("points", "axles"):
        for name, block in (summary.get(group) or {}).items():
            for key, value in block.items():
                row[f"{name}.{key}"] = value
    for group in ("objectives", "constraints"):
        for key, value in (summary.get(group) or {}).items():
            row[key] = value
    return row
