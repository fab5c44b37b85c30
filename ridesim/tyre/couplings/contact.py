"""The contact coupling: the disc structure in MuJoCo geometric contact with the road surface.

The rigid-disc reference. Each tyre is a sphere of the unloaded radius (never a
cylinder on a heightfield, docs/notes.md#mujoco-tyre-contact) in rolling contact with friction (condim 3,
friction 1): the wheel spins freely on its hub, friction makes it roll without slip, and
the obstacle's longitudinal force reaches the wheel centre through the contact as on a real
tyre (the drive servo holds the body's speed). The road is a plane plus the obstacle as an
exact convex mesh, so a tyre has one contact per surface it touches.

Why not a heightfield: on a 5 mm heightfield a sphere makes 24-50 contacts, each with the
full stiffness, so the tyre's stiffness depends on the contact count (measured: static
deflection wrong by factors of 2 to 18). This coupling therefore runs smooth roads only:
the flat course, and the bump course with ``iso_class="none"``.

Calibration (docs/notes.md#mujoco-tyre-contact): solref in direct mode is in acceleration units, so each tyre
gets stiffness k * A and damping c_t * A with A = efc_diagA of its contact row at the
static pose, and solimp (0.01, 0.01, 0.001): measured static deflection within 1 % of
F / k, damping force exact. The contact is a linear spring: k is the secant of the tyre's
law at its axle's static load, F_s / delta_s, so the static state is exact; it has neither
the law's progression nor bottoming (a rigid-disc bound, not a tyre model).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ridesim.errors import InputError
from ridesim.model.build import build_car
from ridesim.names import CORNER_AXLE, CORNERS, DRIVE, TYRE, corner_part
from ridesim.tyre.couplings.base import Prepared, initial_data
from ridesim.tyre.models import TyreModel

CONTACT_SOLIMP = [0.01, 0.01, 0.001, 0.5, 2.0]
CONTACT_CONDIM = 3


def obstacle_mesh(obs, half_width_m: float = 2.5, depth_m: float = 0.01) -> np.ndarray:
    """Vertices of the obstacle extruded across the lane (MuJoCo takes their convex hull)."""
    x = np.linspace(obs.start_m, obs.end_m, 41)
    z = obs.profile(x)
    if obs.shape in ("cleat",):
        x = np.array([obs.start_m, obs.start_m, obs.end_m, obs.end_m])
        z = np.array([0.0, obs.height_m, obs.height_m, 0.0])
    x = np.r_[x[0], x, x[-1]]
    z = np.r_[-depth_m, z, -depth_m]  # base sunk slightly into the plane: no gap at the edges
    pts = [(xi, y, zi) for y in (-half_width_m, half_width_m) for xi, zi in zip(x, z)]
    return np.array(pts)


def check(vehicle, road, cfg, model: TyreModel | None = None) -> None:
    """Refuse a road this coupling cannot run (before anything is written)."""
    if road.meta.get("iso_class"):
        raise InputError(
            "tyre_model contact: runs on smooth roads only (flat course, or bump course with "
            "--iso-class none); a rough road needs a heightfield, whose many contacts make the "
            "tyre stiffness wrong (see ridesim/tyre/couplings/contact.py)"
        )
    obs = road.obstacle()
    if obs is not None and obs.shape == "pothole":
        raise InputError("tyre_model contact: a pothole is not convex; use a road-following tyre model")


def prepare(vehicle, road, cfg, t, plan, car, model: TyreModel, inputs: dict | None = None) -> Prepared:
    """Car with the road plane and obstacle in its scene, state and controls."""
    if car is not None:
        raise InputError("car: the contact coupling builds its own car (its model holds the road); "
                         "pass car=None")
    check(vehicle, road, cfg)
    obs = road.obstacle()
    s0 = plan["front_axle_start_m"]
    r0 = vehicle.tyre.unloaded_radius_m
    length = road.length_m
    road_contact = {
        "plane_size": [length / 2, 3.0, 0.1],
        "plane_pos": [length / 2, 0.0, 0.0],
        "mesh": obstacle_mesh(obs).ravel().tolist() if obs is not None else None,
    }
    contact = {"type": "sphere", "size": [r0], "solref": [-1.0, -1.0], "solimp": CONTACT_SOLIMP,
               "condim": CONTACT_CONDIM}
    car = build_car(vehicle, timestep_s=cfg.timestep_s, tyres=model.structure.name, start_x=s0,
                    contact=contact, road_contact=road_contact)
    # the calibrated solref goes into the model's XML (full precision), so a run's model.xml
    # simulates exactly as the run did
    contact = contact | {"solref_by_corner": _calibration(car.model, car, vehicle)}
    car = build_car(vehicle, timestep_s=cfg.timestep_s, tyres=model.structure.name, start_x=s0,
                    contact=contact, road_contact=road_contact)
    m = car.model
    d = initial_data(car, cfg.speed_mps)
    d.ctrl[m.actuator(DRIVE).id] = cfg.speed_mps
    mujoco.mj_forward(m, d)
    n = t.size
    control = np.zeros((n, m.nu))
    control[:, m.actuator(DRIVE).id] = cfg.speed_mps
    wc = vehicle.wheel_centres()
    road_z = {c: np.interp(s0 + wc[c][0] + cfg.speed_mps * t, road.x_m, road.track(wc[c][1]))
              for c in CORNERS}
    return Prepared(car=car, data=d, control=control, control_spec=mujoco.mjtState.mjSTATE_CTRL, road_z=road_z,
                    structure=model.structure, offset=0.0)


def _calibration(m: mujoco.MjModel, car, vehicle) -> dict[str, list[float]]:
    """Each tyre's solref from its contact row's efc_diagA at the static pose (which solref does
    not change)."""
    d = mujoco.MjData(m)
    d.qpos[:] = car.qpos_eq
    mujoco.mj_forward(m, d)
    c_t = vehicle.tyre.vertical_damping_n_s_per_m
    solref = {}
    for corner in CORNERS:
        axle = CORNER_AXLE[corner]
        k_t = vehicle.static_corner_load_n(axle) / vehicle.static_tyre_deflection_m(axle)
        gid = m.geom(corner_part(corner, TYRE)).id
        rows = [d.contact[i].efc_address for i in range(d.ncon)
                if gid in (d.contact[i].geom1, d.contact[i].geom2)]
        if not rows:
            raise InputError(f"{corner} tyre does not touch the road at the static pose (contact coupling)")
        a = float(d.efc_diagA[rows[0]])
        solref[corner] = [-k_t * a, -c_t * a]
    return solref
