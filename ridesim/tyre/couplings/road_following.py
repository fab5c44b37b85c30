"""The road-following coupling: a tyre tendon from the hub (tendon structure) or from the ring's
belt (ring structure) to a road point that follows the *effective* road under the wheel (any
road-following enveloping: point, envelope, cam, rig).

Each tyre is the tyre's vertical law as native elements on that tendon
(ridesim.tyre.elements: a compression-only actuator with the damping, the quadratic term
as the tendon's spring, or the ring's segments, and bottoming). The speed is constant, so the road-point trajectories
are known before the run and are fed to ``mujoco.rollout`` as mocap controls: no collision
detection, no Python in the loop.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ridesim.errors import InputError
from ridesim.model.build import build_car
from ridesim.names import CORNER_AXLE, CORNERS, DRIVE, ROAD, corner_part
from ridesim.tyre.couplings.base import Prepared, initial_data
from ridesim.tyre.elements import ROAD_POINT_DEPTH_M
from ridesim.tyre.enveloping import enveloped_inputs
from ridesim.tyre.models import TyreModel


def check(vehicle, road, cfg, model: TyreModel) -> None:
    """Every road suits a road-following coupling; the structure checks the tyre."""
    model.structure.check(vehicle)


def prepare(vehicle, road, cfg, t, plan, car, model: TyreModel, inputs: dict | None = None) -> Prepared:
    """Car (built, or the given one if it fits), initial state and every control of the run.

    ``inputs``: the effective road under each tyre at the run's times, ``{corner: (height, rate)}``
    in road coordinates, instead of the enveloping's (an iterated tyre model passes each pass's)."""
    structure, profile = model.structure, model.enveloping
    if car is None:
        car = build_car(vehicle, timestep_s=cfg.timestep_s, tyres=structure.name)
    elif car.tyres != structure.name or car.vehicle != vehicle or car.timestep_s != cfg.timestep_s:
        raise InputError(f"car: the given car was built for another vehicle, timestep or tyre kind than this "
                         f"run (build it with build_car(vehicle, timestep_s=..., tyres={structure.name!r}))")
    m = car.model
    v = cfg.speed_mps
    if inputs is None:
        inputs = enveloped_inputs(vehicle, road, v, t, plan["front_axle_start_m"], profile)
    fore_aft = cfg.tyre_fore_aft  # the tilt: the inputs' own, else the effective slope
    offset = float(np.mean([inputs[c][0][0] for c in CORNERS]))  # car starts level on the road
    wc = vehicle.wheel_centres()
    drive = m.actuator(DRIVE).id
    # per corner: its tyre actuators (id, flat-road control, road-rate gain) and its road point
    tyre_ctrl = {c: [(m.actuator(a.name).id, a.ctrl_flat,
                      a.damping / a.element.stiffness_n_per_m if a.damping else None)
                     for a in structure.actuators(vehicle, c, CORNER_AXLE[c])] for c in CORNERS}
    mocap_ids = {c: m.body_mocapid[m.body(corner_part(c, ROAD)).id] for c in CORNERS}

    def controls(times, road):
        """Control rows (ctrl, then mocap positions) at ``times`` for the effective road
        ``{corner: (height - offset, rate)}``."""
        n = np.size(times)
        ctrl = np.zeros((n, m.nu))
        ctrl[:, drive] = v
        mocap = np.zeros((n, m.nmocap, 3))
        for corner in CORNERS:
            z, dz, *tilt = road[corner]
            for i, flat, gain in tyre_ctrl[corner]:
                # the gain restores the road-velocity part of the damper force (mocap bodies have
                # no velocity that MuJoCo could see)
                ctrl[:, i] = flat if gain is None else flat + gain * dz
            x = wc[corner][0] + v * np.asarray(times)
            if fore_aft and tilt:
                # the tendon along the effective road's normal (tilt = tan of its angle): the law
                # acts on the hub's distance from the effective plane, and its force has the
                # plane's fore-aft share (Schmeitz's effective height and slope)
                cos = 1.0 / np.sqrt(1.0 + tilt[0] ** 2)
                mocap[:, mocap_ids[corner]] = np.column_stack([x + ROAD_POINT_DEPTH_M * tilt[0] * cos,
                                                               np.full(n, wc[corner][1]), z - ROAD_POINT_DEPTH_M * cos])
            else:
                mocap[:, mocap_ids[corner]] = np.column_stack([x, np.full(n, wc[corner][1]), z - ROAD_POINT_DEPTH_M])
        return np.concatenate([ctrl, mocap.reshape(n, -1)], axis=1)

    def inputs_at(times):
        at = enveloped_inputs(vehicle, road, v, times, plan["front_axle_start_m"], profile)
        return {c: (z - offset, dz) for c, (z, dz) in at.items()}

    base = controls(np.zeros(1), {c: (np.zeros(1), np.zeros(1)) for c in CORNERS})[0]
    height_column = {c: m.nu + 3 * int(mocap_ids[c]) + 2 for c in CORNERS}

    def road_control(heights, rates):
        """The control row at time 0 for road heights (- offset) and rates under the tyres."""
        row = base.copy()
        for k, corner in enumerate(CORNERS):
            row[height_column[corner]] += heights[k]
            for i, _, gain in tyre_ctrl[corner]:
                if gain is not None:
                    row[i] += gain * rates[k]
        return row

    def controls_for(times, road):
        """Control rows at ``times`` for an effective road in road coordinates."""
        if fore_aft:
            road = {c: (z, dz, *(tilt or [dz / v])) for c, (z, dz, *tilt) in road.items()}
        return controls(times, {c: (road[c][0] - offset, *road[c][1:]) for c in CORNERS})

    control = controls_for(t, inputs)
    d = initial_data(car, v)
    d.ctrl[:] = control[0, : m.nu]
    d.mocap_pos[:] = control[0, m.nu :].reshape(m.nmocap, 3)
    mujoco.mj_forward(m, d)
    return Prepared(car=car, data=d, control=control,
                    control_spec=mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS,
                    road_z={c: inputs[c][0] for c in CORNERS}, structure=structure, offset=offset,
                    inputs_at=inputs_at, road_control=road_control, controls_for=controls_for)
