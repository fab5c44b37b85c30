"""What the road-following couplings share: a tyre tendon from the hub (or the ring's belt) to a
road point that follows the *effective* road under the wheel.

Each tyre is the tyre's vertical law as compression-only actuators on that tendon
(ridesim.model.tyre_elements: the MF quadratic term as segments, and bottoming). The
couplings differ only in the effective road (ridesim.sim.road_input: point, disc envelope,
tandem cam) and in the ring's belt. The speed is constant, so the road-point trajectories
are known before the run and are fed to ``mujoco.rollout`` as mocap controls: no collision
detection, no Python in the loop.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ridesim.errors import InputError
from ridesim.model.build import build_car
from ridesim.model.tyre_elements import ROAD_POINT_DEPTH_M, tyre_actuators
from ridesim.names import CORNER_AXLE, CORNERS, DRIVE, RIM_FZ, ROAD, TYRE_FZ, corner_part
from ridesim.sim.couplings.base import Prepared, initial_data
from ridesim.sim.road_input import enveloped_inputs


def check(vehicle, road, cfg) -> None:
    """Every road suits a road-following coupling."""


def prepare(vehicle, road, cfg, t, plan, car, *, profile: str, tyres: str = "tendon") -> Prepared:
    """Car (built, or the given one if it fits), initial state and every control of the run.

    Args:
        profile: the effective road under each tyre: ``point``, ``envelope`` or ``cam``.
        tyres: ``tendon`` (tyre from the hub) or ``ring`` (from a rigid-ring belt).
    """
    if car is None:
        car = build_car(vehicle, timestep_s=cfg.timestep_s, tyres=tyres)
    elif car.tyres != tyres or car.vehicle != vehicle or car.timestep_s != cfg.timestep_s:
        raise InputError(f"car: the given car was built for another vehicle, timestep or tyre kind than this "
                         f"run (build it with build_car(vehicle, timestep_s=..., tyres={tyres!r}))")
    m = car.model
    n = t.size
    v = cfg.speed_mps
    inputs = enveloped_inputs(vehicle, road, v, t, plan["front_axle_start_m"], profile)
    offset = float(np.mean([inputs[c][0][0] for c in CORNERS]))  # car starts level on the road
    wc = vehicle.wheel_centres()
    ctrl = np.zeros((n, m.nu))
    ctrl[:, m.actuator(DRIVE).id] = v
    mocap = np.zeros((n, m.nmocap, 3))
    for corner in CORNERS:
        z, dz = inputs[corner]
        for a in tyre_actuators(vehicle, corner, CORNER_AXLE[corner], tyres):
            column = np.full(n, a.ctrl_flat)
            if a.damping:
                # restores the road-velocity part of the damper force (mocap bodies have no
                # velocity that MuJoCo could see)
                column = a.ctrl_flat + (a.damping / a.element.stiffness_n_per_m) * dz
            ctrl[:, m.actuator(a.name).id] = column
        mid = m.body_mocapid[m.body(corner_part(corner, ROAD)).id]
        mocap[:, mid] = np.column_stack([wc[corner][0] + v * t, np.full(n, wc[corner][1]),
                                         z - offset - ROAD_POINT_DEPTH_M])
    d = initial_data(car, v)
    d.ctrl[:] = ctrl[0]
    d.mocap_pos[:] = mocap[0]
    mujoco.mj_forward(m, d)
    sensors = (TYRE_FZ, RIM_FZ) if tyres == "ring" else (TYRE_FZ,)
    return Prepared(car, d, np.concatenate([ctrl, mocap.reshape(n, -1)], axis=1),
                    mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS,
                    {c: inputs[c][0] for c in CORNERS}, sensors, 1.0, 0, offset)
