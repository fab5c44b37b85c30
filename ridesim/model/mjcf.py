"""Render the MJCF car from the Jinja templates in ``vehicle_mjcf`` (structure) and a vehicle (numbers).

The context built here (with each suspension module's corner context) is the only place where
vehicle numbers become model geometry; the templates hold structure only. Every body frame
is axis-aligned with the world at the design pose (wheels at the static tyre deflection,
suspension at design ride height), so positions are plain vector differences.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import jinja2
import numpy as np

from ridesim import names
from ridesim.model.suspensions import suspension_of
from ridesim.params import GRAVITY, Vehicle
from ridesim.tyre.elements import ROAD_POINT_DEPTH_M
from ridesim.tyre.structures import STRUCTURES

__all__ = ["ROAD_GROUP", "ROAD_POINT_DEPTH_M", "Preload", "render"]


@dataclass(frozen=True)
class Preload:
    """Static spring forces and linkage ratios the templates need (from ridesim.model.build)."""

    spring_force_n: dict[str, float]  # per corner, along the spring axis
    spring_ratio: dict[str, float] = field(default_factory=dict)  # d(spring compression)/d(wheel z)
    arm_angle_per_m: dict[str, float] = field(default_factory=dict)  # d(arm angle)/d(wheel z)
    # spring length (a joint spring: its coordinate) at which spring_force_n acts, at static
    # equilibrium; the design length where absent
    spring_length_eq: dict[str, float] = field(default_factory=dict)
    # per corner, the reduced corner's laws fitted to the linkage (ridesim.model.reduced.CornerLaws);
    # empty for a linkage car
    laws: dict = field(default_factory=dict)


ROAD_GROUP = 2  # geom group of the visual road's fields (the car's visual geoms are group 1)
TYRE_FORCE_MAX_N = 1.0e6  # the tyre actuators' force range: far above any tyre load, only a bound
MODEL_MEMORY = "4M"  # MuJoCo's arena per MjData: the car's constraints need far less
RECESSION_CARRIER_SHARE = 0.1  # share of the wheel's mass in the recession carrier (hub bearing)
DRIVE_KV_PER_KG = 200.0  # speed servo gain per kg of car: time constant m / kv = 5 ms


def _corner_contact(contact: dict | None, corner: str) -> dict | None:
    """One corner's contact geometry: ``contact`` with its own ``solref`` where
    ``solref_by_corner`` gives one (the contact coupling's calibration)."""
    if contact is None or "solref_by_corner" not in contact:
        return contact
    own = {k: v for k, v in contact.items() if k != "solref_by_corner"}
    return own | {"solref": contact["solref_by_corner"][corner]}


def _exact(value) -> str:
    """Numbers as the shortest text that reads back as the same double (a calibrated solref)."""
    return " ".join(repr(float(x)) for x in np.atleast_1d(np.asarray(value, dtype=float)))


def _fmt(value) -> str:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    return " ".join(f"{x:.10g}" for x in arr)


@functools.lru_cache(maxsize=1)
def _env() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("vehicle_mjcf", ""),
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
        autoescape=False,
    )
    env.filters["v"] = _fmt
    env.filters["exact"] = _exact
    return env


def render(
    vehicle: Vehicle,
    preload: Preload,
    *,
    timestep_s: float = 0.001,
    tyres: str = "tendon",
    rig: bool = False,
    start_x: float = 0.0,
    contact: dict | None = None,
    road_contact: dict | None = None,
    road_fields: list[dict] | None = None,
) -> str:
    """Render the car in its scene (vehicle_mjcf/scene.xml.j2) as one MJCF string.

    Args:
        vehicle: validated parameters; each axle's ``suspension`` picks its template.
        preload: static spring forces and linkage ratios (ridesim.model.build computes them).
        timestep_s: integration step; the loop-closure softness is tied to it (2 dt).
        tyres: the tyre structure (ridesim.tyre.structures): ``tendon`` (road-following tyre
            tendons driven by road points), ``ring`` (the same from a rigid-ring belt on each
            wheel carrier) or ``disc`` (MuJoCo contact of tyre geoms ``contact`` with the road
            ``road_contact``: a plane and an optional convex obstacle mesh; see
            ridesim/tyre/couplings/contact.py).
        rig: weld the body to the world (suspension rig for kinematics tests).
        start_x: world x of the front axle at t = 0.
        road_fields: the visual road of a written model.xml (ridesim.model.scene.road_fields),
            or None: the simulated car.
    """
    if tyres not in STRUCTURES:
        raise ValueError(f"tyres = {tyres!r}: allowed {tuple(STRUCTURES)}")
    structure = STRUCTURES[tyres]
    wc = vehicle.wheel_centres(start_x)
    cog = vehicle.cog_position(start_x)
    b = vehicle.body
    total_mass = b.sprung_mass_kg + vehicle.unsprung.total_mass_kg
    points = [
        {"name": p, "acc_sensor": names.point_acc_sensor(p),
         "pos": np.asarray(getattr(vehicle.points, p)) + [start_x, 0, 0] - cog}
        for p in names.POINTS
    ]
    tyre_ctx = []
    spring = None if rig else structure.spring(vehicle)  # the rig's tyres carry no load (zero controls)
    for c in names.CORNERS:
        axle = names.CORNER_AXLE[c]
        acts = structure.actuators(vehicle, c, axle)
        tyre_ctx.append({
            "names": names.corner_names(c),
            "road_pos": [wc[c][0], wc[c][1], -ROAD_POINT_DEPTH_M],
            "actuators": [{"name": a.name, "tendon": a.tendon, "k": a.element.stiffness_n_per_m, "c": a.damping}
                          for a in acts],
            "ring": structure.belt(vehicle, axle) is not None,
            # the law's quadratic term: MuJoCo's polynomial tendon stiffness below the free length
            "spring": None if spring is None else {"free": spring.free_length_m, "p1": -spring.quadratic_n_per_m2},
            "force_max": TYRE_FORCE_MAX_N,
        })
    axles = []
    for axle, corners in names.AXLE_CORNERS.items():
        suspension = suspension_of(vehicle, axle)
        ctx = [suspension.corner_context(vehicle, axle, c, wc[c], cog, preload, _corner_contact(contact, c))
               for c in corners]
        for corner_ctx in ctx:
            if corner_ctx.get("recession") is not None:  # the carrier's mass moves from the wheel
                carrier = RECESSION_CARRIER_SHARE * corner_ctx["wheel_mass"]
                corner_ctx["wheel_mass"] -= carrier
                corner_ctx["carrier_mass"] = carrier
                corner_ctx["carrier_inertia"] = [carrier * 0.1**2 / 6.0] * 3
            corner_ctx["belt"] = structure.belt(vehicle, axle)
            if corner_ctx["belt"] is not None:  # the belt's mass moves from the wheel: the unsprung mass is unchanged
                corner_ctx["wheel_mass"] -= corner_ctx["belt"]["mass"]
        axles.append(suspension.axle_context(vehicle, axle, ctx))
    ctx = {
        "name": vehicle.name,
        "n": {"body": names.BODY, **{j: j for j in names.BODY_JOINTS.values()}, "drive": names.DRIVE,
              "body_vx": names.BODY_VX_SENSOR},
        "timestep": timestep_s,
        "gravity": GRAVITY,
        "memory": MODEL_MEMORY,
        "loop_solref": 2.0 * timestep_s,
        "road_points": structure.road_points,
        "rig": rig,
        "road_contact": road_contact,
        "road_fields": road_fields,
        "road_group": ROAD_GROUP,
        "body": {
            "pos": cog,
            "mass": b.sprung_mass_kg,
            "inertia": b.inertia_kg_m2,
            "shell_pos": [-0.5 * b.wheelbase_m + b.cog_to_front_axle_m, 0.0, 0.25],
            "shell_size": [0.5 * b.wheelbase_m + 0.8, 0.85, 0.55],
        },
        "points": points,
        "axles": axles,
        "tyres": tyre_ctx,
        # the speed servo holds the speed within 1 % over the bump
        "drive_kv": DRIVE_KV_PER_KG * total_mass,
    }
    return _env().get_template("scene.xml.j2").render(**ctx)
