"""What every tyre coupling hands to the runner, and the pieces they share.

A coupling is a module with ``NAME``, a one-line ``DESCRIPTION``, ``check(vehicle, road, cfg)``
(raises InputError for a road it cannot run, before anything is written) and
``prepare(vehicle, road, cfg, t, plan, car) -> Prepared``: it builds (or takes) the car,
sets its initial state and computes every control of the run before the run starts, so the
runner needs one ``mujoco.rollout`` call per chunk and no Python in the loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ridesim.model.build import BuiltCar
from ridesim.names import BODY_JOINTS, CORNERS, WHEEL_SPIN, corner_part


@dataclass
class Prepared:
    """A coupling's model, initial state and controls, ready for ``mujoco.rollout``."""

    car: BuiltCar
    data: mujoco.MjData  # initial state set
    control: np.ndarray  # (steps, controls)
    control_spec: int
    road_z: dict[str, np.ndarray]  # reported road height under each tyre, per step
    tyre_sensors: tuple[str, ...]  # sensor parts (corner_part(corner, part)); load = sign * sum of a component
    tyre_sign: float
    tyre_component: int
    offset: float  # road height subtracted so the car starts level on the road
    # times (s; negative before the run) -> {corner: (effective road height - offset, its rate)}:
    # what the steady start (ridesim.sim.steady) drives the linear model with; None: static only
    inputs_at: Callable[[np.ndarray], dict] | None = None
    # (4 heights - offset, 4 rates) of the effective road under each tyre -> the control row at time 0
    # (the steady start linearises the car's step in these inputs); None: static only
    road_control: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None


def initial_data(car: BuiltCar, speed_mps: float) -> mujoco.MjData:
    """Static equilibrium with the car moving: body at speed, wheels rolling."""
    m = car.model
    d = mujoco.MjData(m)
    d.qpos[:] = car.qpos_eq
    d.qvel[m.joint(BODY_JOINTS["x"]).dofadr[0]] = speed_mps
    for corner in CORNERS:
        d.qvel[m.joint(corner_part(corner, WHEEL_SPIN)).dofadr[0]] = speed_mps / car.vehicle.tyre.unloaded_radius_m
    return d
