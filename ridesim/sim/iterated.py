"""The runner of an iterated tyre model (the ring maps, ridesim.tyre.ringmap): the passes of
the car over the obstacle on the iterated effective road, sharing the run's head, and the road
they converge to.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout

from ridesim import comfort
from ridesim.names import CORNERS, OBJECTIVES, point_az_wk
from ridesim.sim.result import SimResult, failure
from ridesim.sim.runner import finish_run, prepare_run, run_setup
from ridesim.tyre import tyre_model
from ridesim.tyre.ringmap import (
    F1_TOLERANCE,
    FORCE_TOLERANCE,
    MAX_PASSES,
    RELAXATION,
    Law,
    Pass,
    hub_path,
    nominal_path,
    obstacle_map,
    tracks,
    update,
)


def first_objective(result: SimResult, vehicle, cfg) -> float | None:
    """f1 of a run (names.OBJECTIVES[0], as summary.study_objectives computes it), or None without
    an obstacle: what the passes' convergence watches."""
    f1 = OBJECTIVES[0]
    if not result.ok or not result.timing:
        return None
    windows = dict(zip(("delta_rms_local", "delta_rms_global"),
                       comfort.study_windows_s(vehicle.wheelbase_m, cfg.speed_kmh)))
    sig = result.signals
    return comfort.delta_rms(sig[point_az_wk(f1.source)], result.fs_hz, windows[f1.metric], result.timing,
                             float(sig["time_s"][0]))["delta"]


def simulate(vehicle, road, cfg, car=None, passes: int | None = None, variant: str = "nominal"):
    """A run of an iterated ring-map tyre model (ridesim.sim.simulate.simulate's contract).

    The car is rolled out once up to the first step on the map, which every pass shares (the
    road before it is the cam's). From there, window passes (to the last step on the map) on the
    iterated effective road give the hub paths; the run is then finished from the first step on
    the map on the last road. ``passes``: correction passes (None: until converged, the
    ``ringmap`` reference: the law's force within FORCE_TOLERANCE of the map's along the path,
    and f1 within F1_TOLERANCE of the pass before). The result's ``tyre_passes`` lists each
    window pass; a reference that does not converge in MAX_PASSES fails. ``variant``: the ring
    of the map (RING_VARIANTS; ridesim.experiments.tyre_uncertainty).
    """
    setup = prepare_run(vehicle, road, cfg, car)
    obs = road.obstacle()
    if isinstance(setup, SimResult):  # the setup failed
        return setup
    if obs is None:  # no obstacle: the cam's road is the run
        return run_setup(setup)
    fmap, law = obstacle_map(vehicle, obs, variant), Law.of(vehicle.tyre)  # the map: once per tyre and obstacle
    prep, v, t, dt = setup.prep, setup.cfg.speed_mps, setup.t, setup.cfg.timestep_s
    s0 = setup.placement["front_axle_start_m"]
    trk = tracks(vehicle, road, v, t, s0, fmap)
    t0 = time.perf_counter()  # the run's wall time: the passes and their roads, as a plain run's rollout
    fore_aft = setup.cfg.tyre_fore_aft
    on = np.flatnonzero(np.any([trk[c].on_map for c in CORNERS], axis=0))
    i0, i1 = int(on[0]), int(on[-1]) + 1
    w = {}
    for c in CORNERS:  # pass 0: the map at the static hub height, on the cam's road elsewhere
        z = prep.road_z[c]
        dz = np.gradient(z, dt)
        base = (z, dz, dz / v if fore_aft else np.zeros_like(z))
        w[c] = update(fmap, law, trk[c], base, trk[c].x_m, nominal_path(vehicle, c, law, trk[c]), 1.0,
                      fore_aft)[0]
    m, d, spec = prep.car.model, prep.data, prep.control_spec
    control = prep.controls_for(t, w)

    def roll(state, rows, warm):
        st, sd = rollout.rollout(m, d, state[None], control[None, rows], control_spec=spec, initial_warmstart=warm)
        if time.perf_counter() - t0 > setup.cfg.max_wall_s:
            raise _OutOfTime
        return st[0], sd[0], d.qacc_warmstart.copy()[None]

    last = {}

    def finish():
        """The whole run on the current road: the shared head, then from i0."""
        st, sd, _ = roll(head_state[-1], slice(i0, None), head_warm)
        last["sd"] = sd[: i1 - i0]
        states, sensordata = np.concatenate([head_state, st])[None], np.concatenate([head_sd, sd])[None]
        warnings = [f"{mujoco.mjtWarning(i).name} x{x.number}" for i, x in enumerate(d.warning) if x.number]
        prep.road_z = {c: w[c][0] for c in CORNERS}
        result = finish_run(setup, states, sensordata, time.perf_counter() - t0, warnings)
        result.effective_road = dict(prep.road_z)
        return result

    def measure(sd):
        """The force residual and peak of the current road along a pass's path, and the paths."""
        residual, peak, paths = 0.0, 0.0, {}
        for c in CORNERS:
            x, h = hub_path(m, sd, c, s0, prep.offset)
            paths[c] = (np.r_[trk[c].x_m[:i0], x, trk[c].x_m[i1:]], np.r_[np.zeros(i0), h, np.zeros(t.size - i1)])
            _, r, p = update(fmap, law, trk[c], w[c], *paths[c], 0.0, fore_aft)
            residual, peak = max(residual, r), max(peak, p)
        return Pass(residual, peak, None), paths

    try:
        head_state, head_sd, head_warm = roll(setup.state0, slice(0, i0), None)
        relaxation, done, previous = RELAXATION, [], None
        for _ in range(MAX_PASSES if passes is None else passes):
            _, sd, _ = roll(head_state[-1], slice(i0, i1), head_warm)
            if not np.isfinite(sd).all():
                break  # diverged: the finished run reports it
            step, paths = measure(sd)
            done.append(step)
            if passes is None and step.force_residual <= FORCE_TOLERANCE:
                result = finish()
                step.f1 = first_objective(result, vehicle, setup.cfg)
                if not result.ok or step.f1 is None or (
                        previous is not None and abs(step.f1 - previous) <= F1_TOLERANCE * abs(previous)):
                    result.tyre_passes = [vars(p) for p in done]
                    return result
                previous = step.f1
            if len(done) > 1 and step.force_residual > done[-2].force_residual:
                relaxation = max(relaxation / 2, 0.125)  # the step overshot: the path answered too strongly
            w = {c: update(fmap, law, trk[c], w[c], *paths[c], relaxation, fore_aft)[0] for c in CORNERS}
            control[i0:i1] = prep.controls_for(t[i0:i1], {c: tuple(a[i0:i1] for a in w[c]) for c in CORNERS})
        else:
            if passes is None:
                out = failure(f"the ringmap tyre did not converge in {MAX_PASSES} passes (force residual "
                              f"{100 * done[-1].force_residual:.1f} % of the peak, tolerance "
                              f"{100 * FORCE_TOLERANCE:.0f} %)", fs=setup.cfg.output_rate_hz,
                              wall=time.perf_counter() - t0, placement=setup.placement, car=prep.car, steps=t.size)
                out.tyre_passes = [vars(p) for p in done]
                return out
        result = finish()
        if result.ok:  # what the last road gives along the run's own path
            step, _ = measure(last["sd"])
            step.f1 = first_objective(result, vehicle, setup.cfg)
            done.append(step)
        result.tyre_passes = [vars(p) for p in done]
        return result
    except _OutOfTime:
        return failure(f"exceeded the wall-time limit max_wall_s = {setup.cfg.max_wall_s} s in the tyre's passes",
                       fs=setup.cfg.output_rate_hz, wall=time.perf_counter() - t0, placement=setup.placement,
                       car=prep.car, steps=t.size)


class _OutOfTime(Exception):
    """A pass ran past the run's wall-time limit (SimConfig.max_wall_s)."""


def road_profiles(vehicle, road, cfg) -> tuple[dict, dict]:
    """The effective road of a ring-map model's run of ``vehicle`` along the road, per corner:
    ``({corner: heights on road.x_m}, {corner: slopes})``, the run's own where it ran, the cam's
    elsewhere; what a linear model of that run feels (the screen's inputs). Raises RuntimeError
    when the run fails."""
    from ridesim.sim.plan import plan_run
    from ridesim.tyre.enveloping import CAM, enveloped_inputs

    result = simulate(vehicle, road, cfg, passes=tyre_model(cfg.tyre_model).enveloping.passes)
    if not result.ok:
        raise RuntimeError(f"the {cfg.tyre_model} run of the screen's baseline failed: {result.error}")
    plan = plan_run(vehicle, road, cfg)
    t = np.arange(next(iter(result.effective_road.values())).size) * cfg.timestep_s
    wc = vehicle.wheel_centres()
    heights, slopes = {}, {}
    for c in CORNERS:
        s = plan["front_axle_start_m"] + wc[c][0] + cfg.speed_mps * t
        z = enveloped_inputs(vehicle, road, cfg.speed_mps, (road.x_m - s[0]) / cfg.speed_mps,
                             s[0] - wc[c][0], CAM)[c][0]
        ran = (road.x_m >= s[0]) & (road.x_m <= s[-1])
        z[ran] = np.interp(road.x_m[ran], s, result.effective_road[c])
        heights[c], slopes[c] = z, np.gradient(z, road.dx_m)
    return heights, slopes
