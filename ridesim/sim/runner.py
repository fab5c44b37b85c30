"""The runner of one run: prepare it (``prepare_run``), roll it out (``run_setup``) and turn the
rollout into a result (``finish_run``); ridesim.sim.simulate.simulate is the entry point.

The run drives the car at constant speed over a road and logs the study's signals.

A run is deterministic and writes no files (it memoises the
road's enveloped profiles in ``road.cache``, in memory). By default (``start = "auto"``) a
road-following run starts from the steady state on the road (ridesim.sim.steady: the
linearised multibody car's response to the road's history, and the Wk filters' state from its
point accelerations) and records after a 0.1 s lead; the contact
coupling starts from static equilibrium at speed with a 1 s lead. The lead is simulated but
not recorded, so neither the start's mismatch nor the Wk filter's settling falls in the
analysis window (SimConfig.lead_s, DEFAULT_LEAD_S). The tyre coupling
(ridesim.tyre.couplings) prepares the model and every control before the run, so the run is a
sequence of ``mujoco.rollout`` calls in chunks (bit-identical to one call), checked between
chunks for divergence and the wall-time limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout
from scipy import signal

from ridesim import comfort
from ridesim.errors import RunFailed
from ridesim.model import elements
from ridesim.model.build import BuiltCar
from ridesim.names import (
    BODY_JOINTS,
    BODY_VX_SENSOR,
    CORNERS,
    HUB_POS,
    POINTS,
    WHEEL_REL,
    corner_part,
    point_acc_sensor,
    point_az,
    point_az_wk,
    road_z,
    susp_defl,
    tire_fz,
)
from ridesim.params import GRAVITY, Vehicle
from ridesim.sim.config import SimConfig
from ridesim.sim.plan import plan_run
from ridesim.sim.result import SimResult, failure
from ridesim.sim.steady import SteadyStart, steady_start
from ridesim.tyre import tyre_model
from ridesim.tyre.couplings import prepare
from ridesim.tyre.couplings.base import Prepared
from roads.courses import Road


def _check(speed_error, airborne, cfg) -> str | None:
    """Checks of a run that did not diverge (warnings and non-finite values end it earlier):
    the speed held, and no wheel in the air beyond the divergence bound (lift-off itself is an
    event, recorded in the result's ``lift_off``)."""
    if speed_error > cfg.max_speed_error:
        return f"speed error {100 * speed_error:.2f} % exceeds {100 * cfg.max_speed_error:.2f} %"
    for corner, seconds in airborne.items():
        if seconds > cfg.max_airborne_s:
            return (f"the {corner} tyre left the road for {seconds:.3f} s, beyond the divergence bound "
                    f"max_airborne_s = {cfg.max_airborne_s} s (the car is thrown off the road)")
    return None


def _lift_off(load: np.ndarray, gap: np.ndarray, dt: float) -> dict[str, float]:
    """One wheel's lift-off: its longest and total time with no tyre load, and the highest gap
    between the unloaded tyre and the road under it while in the air (0 if it never lifts)."""
    air = load <= AIRBORNE_LOAD_N
    return {"longest_s": _longest_zero_run(load, dt), "total_s": float(np.count_nonzero(air) * dt),
            "max_gap_m": float(max(np.max(gap[air]), 0.0)) if air.any() else 0.0}


AIRBORNE_LOAD_N = 1e-6  # a tyre load at or below this is a wheel in the air


def _longest_zero_run(force: np.ndarray, dt: float) -> float:
    zero = np.r_[False, force <= AIRBORNE_LOAD_N, False]
    edges = np.flatnonzero(np.diff(zero.astype(int)))
    return float(np.max(edges[1::2] - edges[::2]) * dt) if edges.size else 0.0


ROLLOUT_CHUNK_STEPS = 2500  # 2.5 s of simulated time: ~4 % overhead against one call


def _rollout_chunked(m, d, state0, control, control_spec, cfg, t_start):
    """mujoco.rollout in chunks, carrying the solver warm start (bit-identical to one call),
    so a run can be stopped on the wall-time limit or as soon as it diverges."""
    n = control.shape[0]
    states, sensors = [], []
    state, warm = state0, None
    for a in range(0, n, ROLLOUT_CHUNK_STEPS):
        st, sd = rollout.rollout(m, d, state[None], control[None, a : a + ROLLOUT_CHUNK_STEPS],
                                 control_spec=control_spec, initial_warmstart=warm)
        states.append(st[0])
        sensors.append(sd[0])
        state, warm = st[0, -1], d.qacc_warmstart.copy()[None]
        if not np.isfinite(sd).all() or any(w.number for w in d.warning):
            break  # reported below with the reason
        if time.perf_counter() - t_start > cfg.max_wall_s:
            return None, None, (f"exceeded the wall-time limit max_wall_s = {cfg.max_wall_s} s after "
                                f"{a + st.shape[1]} of {n} steps")
    states, sensors = np.concatenate(states), np.concatenate(sensors)
    if states.shape[0] < n:  # diverged early: pad so the failure is reported uniformly
        pad = n - states.shape[0]
        states = np.vstack([states, np.full((pad, states.shape[1]), np.nan)])
        sensors = np.vstack([sensors, np.full((pad, sensors.shape[1]), np.nan)])
    return states[None], sensors[None], None


@dataclass
class RunSetup:
    """A run ready for ``mujoco.rollout``: the plan, the coupling's model and controls, and the
    initial state (static or steady); ``finish_run`` turns the rollout's output into a result."""

    vehicle: Vehicle
    cfg: SimConfig
    placement: dict
    t: np.ndarray
    prep: Prepared
    start: SteadyStart | None
    state0: np.ndarray  # mjSTATE_FULLPHYSICS
    notes: tuple[str, ...] = ()  # what the user should know about the run (its tyre model on this road)


def prepare_run(vehicle: Vehicle, road: Road, config: SimConfig = SimConfig(),
                car: BuiltCar | None = None, inputs: dict | None = None) -> RunSetup | SimResult:
    """Everything of ``simulate`` before the rollout: validate, plan, let the coupling build the
    car and the controls, and set the initial state. Returns a failed SimResult when the
    coupling cannot prepare the run (InputError is raised for bad settings or roads). ``inputs``
    replaces the effective road under each tyre (an iterated tyre model's pass)."""
    cfg = config.validate()
    placement = plan_run(vehicle, road, cfg)
    dt = cfg.timestep_s
    n = int(round(placement["t_end_s"] / dt)) + 1
    t = np.arange(n) * dt
    try:
        prep = prepare(vehicle, road, cfg, t, placement, car, inputs)
        m, d = prep.car.model, prep.data
        start = None
        if cfg.resolved_start == "steady":
            start = steady_start(prep.car, d.qvel.copy(), prep.inputs_at, prep.road_control, dt, cfg.output_rate_hz,
                                 data=d)
            d.qpos[:], d.qvel[:] = start.qpos, start.qvel
            mujoco.mj_forward(m, d)
    except RunFailed as exc:
        return failure(str(exc), fs=cfg.output_rate_hz, placement=placement)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    notes = tuple(tyre_model(cfg.tyre_model).enveloping.notes(vehicle, road))
    return RunSetup(vehicle, cfg, placement, t, prep, start, state0, notes)


def run_setup(setup: RunSetup) -> SimResult:
    """Roll a prepared run out and post-process it."""
    m, d = setup.prep.car.model, setup.prep.data
    t_start = time.perf_counter()
    states, sensordata, stopped = _rollout_chunked(m, d, setup.state0, setup.prep.control,
                                                   setup.prep.control_spec, setup.cfg, t_start)
    wall = time.perf_counter() - t_start
    warnings = [f"{mujoco.mjtWarning(i).name} x{w.number}" for i, w in enumerate(d.warning) if w.number]
    return finish_run(setup, states, sensordata, wall, warnings, stopped)


def finish_run(setup: RunSetup, states: np.ndarray | None, sensordata: np.ndarray | None, wall: float,
               warnings: list[str], stopped: str | None = None) -> SimResult:
    """The result of a rollout of ``setup`` (states and sensordata: 1 x steps x ...): the
    recorded signals after the lead, Wk-weighted from the start's filter state, and the checks."""
    vehicle, cfg, placement, t, prep, start = (setup.vehicle, setup.cfg, setup.placement, setup.t,
                                               setup.prep, setup.start)
    car, m = prep.car, prep.car.model
    dt, v, n = cfg.timestep_s, cfg.speed_mps, t.size
    if stopped:
        return failure(stopped, fs=cfg.output_rate_hz, wall=wall, build=car.build_time_s,
                        placement=placement, car=car, steps=n)

    # record: after the lead, decimated to the output rate
    step = int(round(1.0 / (dt * cfg.output_rate_hz)))
    i0 = int(round(cfg.lead / dt))
    sel = np.arange(i0, n, step)
    sd = sensordata[0]
    fs = cfg.output_rate_hz

    def col(name, k=0):
        return sd[:, m.sensor(name).adr[0] + k]

    def corner_col(corner, part, k=0):
        return col(corner_part(corner, part), k)

    if warnings or not np.isfinite(sd).all():  # diverged: no post-processing of garbage
        if warnings:
            reason = "MuJoCo warnings (the simulation became unstable): " + ", ".join(warnings)
        else:
            first = int(np.flatnonzero(~np.isfinite(sd).all(axis=1))[0])
            reason = f"non-finite sensor values from t = {t[first]:.3f} s (diverged)"
        return failure(reason, fs=fs, wall=wall, build=car.build_time_s, placement=placement,
                        car=car, steps=n)

    cog = vehicle.cog_position()
    sig = {"time_s": t[sel],
           "body_x_m": cog[0] + col(BODY_JOINTS["x"])[sel],
           "body_z_m": cog[2] + prep.offset + col(BODY_JOINTS["z"])[sel],
           "body_roll_rad": col(BODY_JOINTS["roll"])[sel],
           "body_pitch_rad": col(BODY_JOINTS["pitch"])[sel]}
    for p in POINTS:
        sig[point_az(p)] = col(point_acc_sensor(p), 2)[sel] - GRAVITY
    # Wk over the whole simulated record, from the steady start's filter state (or from rest: the
    # lead absorbs the filter's settling)
    sos = comfort.weighting_sos(fs)
    for p in POINTS:
        zi = start.wk_zi[p] if start else np.zeros((sos.shape[0], 2))
        sig[point_az_wk(p)] = signal.sosfilt(sos, col(point_acc_sensor(p), 2)[::step] - GRAVITY, zi=zi)[0][i0 // step :]
    for corner in CORNERS:
        sig[road_z(corner)] = prep.road_z[corner][sel]
    tyres = prep.observe(sd[sel])
    for corner in CORNERS:
        sig[tire_fz(corner)] = tyres.load_n[corner]
    for corner in CORNERS:
        sig[susp_defl(corner)] = corner_col(corner, WHEEL_REL, 2)[sel] - car.wheel_rel_z0[corner]
    n_rec = sel.size
    for key in list(sig):
        sig[key] = np.ascontiguousarray(sig[key][:n_rec])

    speed_error = float(np.max(np.abs(col(BODY_VX_SENSOR)[sel] - v)) / v)
    airborne = {c: _longest_zero_run(sig[tire_fz(c)], 1.0 / fs) for c in CORNERS}
    # the gap: the hub's height above the (effective) road under it, less the unloaded radius
    r0 = vehicle.tyre.unloaded_radius_m
    gaps = {c: corner_col(c, HUB_POS, 2)[sel][:n_rec] - r0 - (sig[road_z(c)] - prep.offset) for c in CORNERS}
    lift_off = {c: _lift_off(sig[tire_fz(c)], gaps[c], 1.0 / fs) for c in CORNERS}
    error = _check(speed_error, airborne, cfg)
    timing = None
    if placement["t_bump_first_s"] is not None:
        timing = comfort.BumpTiming(placement["t_bump_first_s"], placement["t_bump_last_s"])
    full_rate = elements.stop_forces(m, sd)  # the stops' forces at every step: their time on from these
    stop_forces = {c: {k: f[sel][:n_rec] for k, f in g.items()} for c, g in full_rate.items()}
    stops = elements.stop_summary({c: {k: f[i0:] for k, f in g.items()} for c, g in full_rate.items()}, dt)
    pose_step = int(round(0.01 / dt))  # 100 Hz poses for replay
    # rollout state row i is the state after step i, i.e. at time (i + 1) dt
    rows = np.arange(max(i0 - 1, 0), n - 1, pose_step)
    poses = {"time_s": (rows + 1) * dt, "qpos": states[0][rows, 1 : 1 + m.nq]}
    placement = placement | {"road_offset_m": prep.offset, "speed_error": speed_error,
                             "airborne_s": airborne, "start": cfg.resolved_start, "lead_s": cfg.lead,
                             "history_s": start.history_s if start else 0.0}
    return SimResult(ok=error is None, error=error, signals=sig, fs_hz=fs, timing=timing,
                     static_loads_n=dict(car.static_loads_n), wall_time_s=wall, build_time_s=car.build_time_s,
                     steps=n, placement=placement, poses=poses, car=car, lift_off=lift_off,
                     notes=list(setup.notes), stop_forces=stop_forces, stops=stops)
