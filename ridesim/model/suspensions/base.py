"""What every suspension module provides, and the helpers they share.

A suspension type is a module with one ``Suspension`` object: its template
(``vehicle_mjcf/suspensions/<type>.xml.j2`` with the macros ``bodies``, ``tendons`` and
``equalities``, each taking one axle), the names of its parts (generated here from the corner
and the part), and its kinematic hooks: which joints carry the corner's motion, which
equalities close its loops, which hinge carries the travel stops, and which model elements
are its spring and its damper. The build (ridesim.model.build, kinematics) is generic over
these hooks; no suspension-type branch exists outside the suspension modules.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ridesim.names import corner_names, corner_part, corner_side


@dataclass(frozen=True)
class Element:
    """A force element of a corner: a ``joint`` (its coordinate is the length) or a ``tendon``."""

    kind: str
    part: str

    def name(self, corner: str) -> str:
        """MJCF name of this element at a corner."""
        return corner_part(corner, self.part)

    def design_length(self, m: mujoco.MjModel, corner: str) -> float | None:
        """Length at the design pose (qpos0): a joint's 0, a tendon's geometric length (None)."""
        return 0.0 if self.kind == "joint" else None

    def length(self, m: mujoco.MjModel, d: mujoco.MjData, corner: str) -> float:
        """Current length (a joint: its coordinate), m."""
        if self.kind == "joint":
            return float(d.qpos[m.joint(self.name(corner)).qposadr[0]])
        return float(d.ten_length[m.tendon(self.name(corner)).id])

    def rate(self, m: mujoco.MjModel, d: mujoco.MjData, qvel: np.ndarray, corner: str) -> float:
        """d(length)/dt for generalised velocity ``qvel`` (d must hold mj_forward at that qvel
        for a tendon)."""
        if self.kind == "joint":
            return float(qvel[int(m.joint(self.name(corner)).dofadr[0])])
        return float(d.ten_velocity[m.tendon(self.name(corner)).id])

    def write_spring(self, m: mujoco.MjModel, corner: str, rate: float, free_length: float) -> None:
        """Write a linear spring's rate and its reference (a joint's springref, a tendon's
        springlength) into a compiled model, as the template's ``stiffness`` and reference do."""
        if self.kind == "joint":
            j = m.joint(self.name(corner))
            m.jnt_stiffness[j.id] = rate
            m.qpos_spring[j.qposadr[0]] = free_length
        else:
            t = m.tendon(self.name(corner)).id
            m.tendon_stiffness[t] = rate
            m.tendon_lengthspring[t] = free_length  # one springlength: both ends of the dead band

    def write_damping(self, m: mujoco.MjModel, corner: str, damping: float) -> None:
        """Write a linear damper's coefficient into a compiled model (the template's ``damping``)."""
        if self.kind == "joint":
            m.dof_damping[m.joint(self.name(corner)).dofadr[0]] = damping
        else:
            m.tendon_damping[m.tendon(self.name(corner)).id] = damping

    def spring_force(self, m: mujoco.MjModel, d: mujoco.MjData, corner: str) -> float:
        """Spring force (+ compression) = stiffness * (reference length - length)."""
        if self.kind == "joint":
            j = m.joint(self.name(corner))
            return float(m.jnt_stiffness[j.id] * (m.qpos_spring[j.qposadr[0]] - d.qpos[j.qposadr[0]]))
        t = m.tendon(self.name(corner))
        return float(m.tendon_stiffness[t.id] * (m.tendon_lengthspring[t.id][0] - d.ten_length[t.id]))


class Suspension:
    """Base of the suspension types (see the module docstring); subclasses set the hooks."""

    kind: str = ""
    template: str = ""
    joints: tuple[str, ...] = ()  # joints of the corner's own motion; the first is the arm hinge
    loop_equalities: tuple[str, ...] = ()
    parts: tuple[str, ...] = ()  # every named part of the template (bodies, joints, sites, tendons)
    spring: Element = Element("joint", "")
    damper: Element = Element("joint", "")
    # hardpoints of the spring's and the damper's (upper on the body, lower on the moving side):
    # the reduced corner's tendons start from them (ridesim.model.reduced)
    spring_mounts: tuple[str, str] = ("spring_upper", "spring_lower")
    damper_mounts: tuple[str, str] = ("damper_upper", "damper_lower")
    model = "linkage"  # the model tier (ridesim.params.schema.Vehicle.suspension_model)

    @property
    def arm(self) -> str:
        """The hinge that carries the bump and rebound stops."""
        return self.joints[0]

    def names(self, corner: str) -> dict[str, str]:
        """MJCF names of a corner's parts (the templates read them from here)."""
        return corner_names(corner) | {p: corner_part(corner, p) for p in self.parts}

    def corner_context(self, vehicle, axle: str, corner: str, wc, cog, preload, contact) -> dict:
        """Template context of one corner: positions relative to the parent bodies, masses, rates."""
        raise NotImplementedError

    def axle_context(self, vehicle, axle: str, corners: list[dict]) -> dict:
        """Template context of one axle (default: its corners)."""
        return {"template": self.template, "corners": corners}

    def axle_report(self, vehicle, axle: str, kinematics) -> dict:
        """Extra entries of this axle in vehicle.json; ``antiroll_rate_n_per_m`` is read by the
        linear model (an equivalent spring between the two wheel centres)."""
        return {"antiroll_rate_n_per_m": 0.0}

    def write_numbers(self, m: mujoco.MjModel, vehicle, axle: str, corners, preload) -> None:
        """Write the axle's design numbers (spring rate and its reference, damper) into a model
        compiled from this template with other numbers: what ``corner_context`` and
        ``axle_context`` put into the template's numeric attributes and nothing else changes.
        The static spring lengths must be known (``preload.spring_length_eq``, after the build's
        geometry stage), so no corner's design length is needed."""
        params = vehicle.axle(axle)
        for corner in corners:
            rate = params.spring_rate_n_per_m
            self.spring.write_spring(m, corner, rate, self.spring_free_length(preload, corner, float("nan"), rate))
            self.damper.write_damping(m, corner, params.damper_n_s_per_m)

    def spring_free_length(self, preload, corner: str, design_length: float, rate: float, curve=None) -> float:
        """Unloaded spring length (or joint reference) that holds the static spring force: on the
        spring's curve where it has one (ridesim.params.elements.SpringCurve)."""
        force = preload.spring_force_n[corner]
        compression = force / rate if curve is None else curve.compression_m(force)
        return preload.spring_length_eq.get(corner, design_length) + compression

    def elements(self, params, corner: str, preload, free_length: float, wheel_in_body) -> dict:
        """The corner's force elements in its template context (ridesim.model.elements): the
        spring's and damper's passive rates, the clamped terms of its tables and stops, the
        wheel-travel tendon the stops act on (``wheel_in_body``: the design wheel centre in the
        body frame), the wheel recession."""
        from ridesim.model.elements import corner_terms, travel_tendon

        rate, damping, terms = corner_terms(params, corner, self, free_length)
        return {"spring_rate": rate, "damper": damping, "terms": terms, "recession": params.recession,
                "travel": travel_tendon(params, corner, wheel_in_body)}


# --- helpers for the corner contexts --------------------------------------------------------


def corner_setup(vehicle, axle: str, corner: str, wc):
    """(axle parameters, hardpoints placed in the world at this corner, the corner's unsprung mass)."""
    params = vehicle.axle(axle)
    return params, hardpoints_in_world(params.hardpoints, wc, corner), vehicle.unsprung.corner_mass_kg(axle)


def a_arm_context(P, prefix: str, parent, mass: float, size: float) -> dict:
    """Body of an A-arm hinged at ``{prefix}_front``-``{prefix}_rear`` with its outer joint
    ``{prefix}_outer``: position (relative to ``parent``), hinge axis, the rear pivot and the
    outer joint in the arm's frame, and its mass, CoM and inertia."""
    front, rear, outer = (P[f"{prefix}_{k}"] for k in ("front", "rear", "outer"))
    hinge = rear - front
    return {"pos": front - parent, "axis": hinge / np.linalg.norm(hinge), "rear": hinge, "outer": outer - front,
            "com": (front + rear + outer) / 3.0 - front, "mass": mass, "inertia": box_inertia(mass, size)}


def mirror(p, side: float) -> np.ndarray:
    """A left-side point mirrored to the given side (+1 left, -1 right)."""
    return np.array([p[0], side * p[1], p[2]], dtype=float)


def hardpoints_in_world(hardpoints, wheel_centre, corner: str) -> dict[str, np.ndarray]:
    """Left-side hardpoints (relative to the wheel centre) placed at a corner, mirrored if right."""
    side = corner_side(corner)
    return {k: wheel_centre + mirror(getattr(hardpoints, k), side) for k in type(hardpoints).model_fields}


def box_inertia(mass: float, size: float) -> list[float]:
    """Diagonal inertia of a cube of edge ``size`` (a part whose shape is not modelled)."""
    return [mass * size * size / 6.0] * 3


def wheel_context(vehicle, mass: float) -> dict:
    """Wheel body mass, inertia and tyre visual size."""
    r, w = vehicle.tyre.unloaded_radius_m, vehicle.tyre.width_m
    # rim-and-tyre ring: about 0.6 of a solid disc's polar inertia
    iyy = 0.6 * 0.5 * mass * r * r
    ixx = mass * (3 * r * r + w * w) / 12.0
    return {"wheel_mass": mass, "wheel_inertia": [ixx, iyy, ixx], "tyre_size": [r, w / 2]}


def stop_range(gain: float | None, axle) -> list[float] | None:
    """Arm-hinge range for the jounce and rebound travel at the wheel (unlimited until the
    hinge's angle per wheel travel is known); with a jounce bumper or a rebound stop the rigid
    limit is only a last stop beyond its table (ridesim.model.elements.rigid_limits)."""
    from ridesim.model.elements import rigid_limits

    if gain is None:
        return None
    jounce, rebound = rigid_limits(axle)
    ends = [-rebound * gain, jounce * gain]
    return sorted(ends)
