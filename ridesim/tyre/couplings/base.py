"""What every tyre coupling hands to the runner (Prepared), and the pieces they share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ridesim.model.build import BuiltCar
from ridesim.names import BODY_JOINTS, CORNERS, WHEEL_SPIN, corner_part
from ridesim.tyre.elements import LAW_RANGE_M
from ridesim.tyre.structures import Structure


@dataclass(frozen=True)
class TyreObservation:
    """What the tyres did over a run's rows: load (N, pushing) and deflection (m) per corner.

    The deflection is the tyre law's static deflection that carries the observed load (0 in the
    air), the same definition for every structure."""

    load_n: dict[str, np.ndarray]
    deflection_m: dict[str, np.ndarray]


@dataclass(kw_only=True)
class Prepared:
    """A coupling's model, initial state and controls, ready for ``mujoco.rollout``, and how to
    read the tyres back from the run's sensors (``observe``)."""

    car: BuiltCar
    data: mujoco.MjData  # initial state set
    control: np.ndarray  # (steps, controls)
    control_spec: int
    road_z: dict[str, np.ndarray]  # reported road height under each tyre, per step
    structure: Structure  # reads the tyre loads from the sensors
    offset: float  # road height subtracted so the car starts level on the road
    # times (s; negative before the run) -> {corner: (effective road height - offset, its rate)}:
    # what the steady start (ridesim.sim.steady) drives the linear model with; None: static only
    inputs_at: Callable[[np.ndarray], dict] | None = None
    # (4 heights - offset, 4 rates) of the effective road under each tyre -> the control row at time 0
    # (the steady start linearises the car's step in these inputs); None: static only
    road_control: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    # (times, {corner: (height, rate[, tilt])} in road coordinates) -> control rows: the run's
    # controls on another effective road (an iterated tyre model's passes); None: not road-following
    controls_for: Callable[[np.ndarray, dict], np.ndarray] | None = None

    def observe(self, sensordata: np.ndarray) -> TyreObservation:
        """Tyre loads and deflections from sensordata rows (steps x sensors)."""
        m, tyre = self.car.model, self.car.vehicle.tyre
        loads = {c: self.structure.load_n(m, sensordata, c) for c in CORNERS}
        return TyreObservation(loads, {c: _deflection(tyre, f) for c, f in loads.items()})


def _deflection(tyre, load_n: np.ndarray) -> np.ndarray:
    """The law's deflection carrying each load (tabulated inverse; 0 for no load)."""
    top = tyre.bottoming_depth_m + 0.05 if tyre.has_rim else LAW_RANGE_M
    d = np.linspace(0.0, top, 2001)
    return np.interp(np.maximum(load_n, 0.0), np.asarray(tyre.force_n(d), dtype=float), d)


def initial_data(car: BuiltCar, speed_mps: float) -> mujoco.MjData:
    """Static equilibrium with the car moving: body at speed, wheels rolling."""
    m = car.model
    d = mujoco.MjData(m)
    d.qpos[:] = car.qpos_eq
    d.qvel[m.joint(BODY_JOINTS["x"]).dofadr[0]] = speed_mps
    for corner in CORNERS:
        d.qvel[m.joint(corner_part(corner, WHEEL_SPIN)).dofadr[0]] = speed_mps / car.vehicle.tyre.unloaded_radius_m
    return d
