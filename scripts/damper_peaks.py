"""The dampers on the bump: each axle's peak compression and extension velocity along the damper's
own axis (the front strut, the rear damper tendon) and the damper's force there, from the car's
own rollout (the left corners).

Run: python scripts/damper_peaks.py [--tyre-model cam] [--speeds 30,60] [--vehicles baseline,baseline_curves]
"""

import argparse

import mujoco
import numpy as np
from mujoco import rollout

from ridesim.model.suspensions import suspension_of
from ridesim.params import load_vehicle
from ridesim.sim.config import SimConfig
from ridesim.sim.runner import prepare_run
from roads.spec import RoadSpec

CORNERS = {"front": "fl", "rear": "rl"}


def damper_velocities(setup) -> dict[str, np.ndarray]:
    """Per axle the compression velocity (m/s, + bump) of its left damper at every step."""
    m, d = setup.prep.car.model, setup.prep.data
    states, _ = rollout.rollout(m, d, setup.state0[None], setup.prep.control[None],
                                control_spec=setup.prep.control_spec)
    elements = {axle: suspension_of(setup.vehicle, axle).damper for axle in CORNERS}
    out = {axle: np.empty(states.shape[1]) for axle in CORNERS}
    for i, state in enumerate(states[0]):
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        for axle, el in elements.items():
            name = el.name(CORNERS[axle])
            rate = d.qvel[m.joint(name).dofadr[0]] if el.kind == "joint" else d.ten_velocity[m.tendon(name).id]
            out[axle][i] = -rate  # the element's length falls in bump
    return out


def damper_force(axle, velocity: float) -> float:
    """The damper's force (N, positive) at a compression velocity: its table or its coefficient."""
    table = axle.table_damper
    force = table.force_n(velocity, axle.damper_n_s_per_m) if table is not None else axle.damper_n_s_per_m * velocity
    return abs(float(force))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tyre-model", default="cam")
    ap.add_argument("--speeds", default="30,60")
    ap.add_argument("--vehicles", default="baseline,baseline_curves")
    args = ap.parse_args()
    road = RoadSpec().build()
    print("| speed | car | front bump | front rebound | rear bump | rear rebound |")
    print("|---|---|---|---|---|---|")
    for speed in (float(s) for s in args.speeds.split(",")):
        for name in args.vehicles.split(","):
            vehicle = load_vehicle(name)
            setup = prepare_run(vehicle, road, SimConfig(speed_kmh=speed, tyre_model=args.tyre_model))
            cells = []
            for axle, v in damper_velocities(setup).items():
                params = vehicle.axle(axle)
                for peak in (v.max(), v.min()):
                    cells.append(f"{abs(peak):.2f} m/s, {damper_force(params, peak):.0f} N")
            print(f"| {speed:g} km/h | {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
