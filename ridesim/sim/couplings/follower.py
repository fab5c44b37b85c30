"""Tyre coupling "follower" (the default): a radial spring-damper to the enveloped road.

Each tyre is a compression-only spring-damper (an affine actuator on a tendon) from the hub
to a road point that follows the *enveloped* road (roads.envelope, tandem cam;
ridesim.sim.road_input) under the wheel. The speed is constant, so the road-point
trajectories are known before the run and are fed to ``mujoco.rollout`` as mocap controls:
no collision detection, no Python in the loop.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ridesim.model.build import build_car
from ridesim.model.mjcf import ROAD_POINT_DEPTH_M
from ridesim.names import CORNERS, DRIVE, ROAD, TYRE, TYRE_FZ, corner_part
from ridesim.sim.couplings.base import Prepared, initial_data
from ridesim.sim.road_input import enveloped_inputs

NAME = "follower"
DESCRIPTION = "radial spring-damper to the tandem-cam enveloped road under the wheel"


def prepare(vehicle, road, cfg, t, plan, car=None) -> Prepared:
    """Car (built, or the given one if it has road-following tyres), state and controls."""
    if car is None:
        car = build_car(vehicle, timestep_s=cfg.timestep_s)
    elif car.tyres != "tendon" or car.vehicle != vehicle or car.timestep_s != cfg.timestep_s:
        from ridesim.errors import InputError

        raise InputError("car: the given car was built for another vehicle, timestep or tyre kind "
                         "than this run (build it with build_car(vehicle, timestep_s=...))")
    m = car.model
    n = t.size
    v = cfg.speed_mps
    inputs = enveloped_inputs(vehicle, road, v, t, plan["front_axle_start_m"])
    offset = float(np.mean([inputs[c][0][0] for c in CORNERS]))  # car starts level on the road
    wc = vehicle.wheel_centres()
    r0 = vehicle.tyre.unloaded_radius_m
    k_t, c_t = vehicle.tyre.vertical_stiffness_n_per_m, vehicle.tyre.vertical_damping_n_s_per_m
    ctrl = np.zeros((n, m.nu))
    ctrl[:, m.actuator(DRIVE).id] = v
    mocap = np.zeros((n, m.nmocap, 3))
    for corner in CORNERS:
        z, dz = inputs[corner]
        # the ctrl term restores the road-velocity part of the damper force (mocap bodies
        # have no velocity that MuJoCo could see)
        ctrl[:, m.actuator(corner_part(corner, TYRE)).id] = ROAD_POINT_DEPTH_M + r0 + (c_t / k_t) * dz
        mid = m.body_mocapid[m.body(corner_part(corner, ROAD)).id]
        mocap[:, mid] = np.column_stack([wc[corner][0] + v * t, np.full(n, wc[corner][1]),
                                         z - offset - ROAD_POINT_DEPTH_M])
    d = initial_data(car, v)
    d.ctrl[:] = ctrl[0]
    d.mocap_pos[:] = mocap[0]
    mujoco.mj_forward(m, d)
    return Prepared(car, d, np.concatenate([ctrl, mocap.reshape(n, -1)], axis=1),
                    mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS,
                    {c: inputs[c][0] for c in CORNERS}, TYRE_FZ, 1.0, 0, offset)
