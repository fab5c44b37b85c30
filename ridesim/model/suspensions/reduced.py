"""The reduced-coordinate form of a linkage (template suspensions/reduced.xml.j2).

One carrier body per corner (knuckle, arms and strut lumped) on one hinge about the axis
that best fits the linkage's knuckle motion; the spring and the damper are spatial tendons
from their real upper mounts on the body to carrier points fitted to the linkage's spring and
damper lengths over the travel; the carrier's mass, centre of mass and inertia give the
linkage's effective unsprung masses. There are no constraint rows, so the corner has no
loop-closure mode and converges at a 2 ms step. The laws come from the linkage of the same car
(ridesim.model.reduced, fitted by the build into ``Preload.laws``). A strut top mount, where
the linkage has one, carries the tendons' upper ends on its slide as on the strut.
"""

from __future__ import annotations

import numpy as np

from ridesim.model.suspensions.base import Element, Suspension, stop_range, wheel_context

CARRIER = "carrier"


class Reduced(Suspension):
    """The reduced corner of one linkage type (``linkage``: that type's module object)."""

    template = "suspensions/reduced.xml.j2"
    joints = (CARRIER,)
    parts = (CARRIER, "held", "recession", "spring", "damper", "spring_lower", "spring_upper", "damper_lower",
             "damper_upper", "top_mount_body", "top_mount_slide")
    spring = Element("tendon", "spring")
    damper = Element("tendon", "damper")
    model = "reduced"

    def __init__(self, linkage: Suspension):
        self.linkage = linkage
        self.kind = linkage.kind

    def corner_context(self, vehicle, axle, corner, wc, cog, preload, contact) -> dict:
        """Template context of one reduced corner (its laws from ``preload.laws``)."""
        params = vehicle.axle(axle)
        laws = preload.laws[corner]
        wheel = wheel_context(vehicle, params.wheel_mass_share * vehicle.unsprung.corner_mass_kg(axle))
        mount = getattr(params, "top_mount", None)
        spring_len = float(np.linalg.norm(laws.spring_upper - laws.spring_lower))
        free = self.spring_free_length(preload, corner, spring_len, params.spring_rate_n_per_m, params.spring)
        # the tendons' upper ends: on the body, or on the top mount's slide (its body at the strut top)
        upper_ref = laws.mount if mount is not None else cog - wc
        return {
            "names": self.names(corner),
            "carrier_pos": wc - cog,
            "axis_pos": laws.axis_point,
            "axis": laws.axis,
            "arm_range": stop_range(preload.arm_angle_per_m.get(corner), params),
            # a top mount's mass is the carrier's (the linkage's strut rod holds it)
            # (the recession's carrier, where the car has one, is another body: ridesim.model.mjcf)
            "links_mass": laws.carrier_mass_kg - (mount.mass_kg if mount is not None else 0.0),
            "links_com": laws.carrier_com,
            "links_inertia": [laws.carrier_inertia_kg_m2] * 3,
            "held": {"mass": laws.held_mass_kg, "pos": wc - cog + laws.held_com} if laws.held_mass_kg > 0 else None,
            "wheel_pos": np.zeros(3),
            "spring_lower": laws.spring_lower,
            "damper_lower": laws.damper_lower,
            "spring_upper": laws.spring_upper - upper_ref,
            "damper_upper": laws.damper_upper - upper_ref,
            "spring_free_length": free,
            "top_mount": self._top_mount(mount, preload, corner, laws, wc - cog),
            **self.elements(params, corner, preload, free, wc - cog),
            "contact": contact,
            **wheel,
        }

    @staticmethod
    def _top_mount(mount, preload, corner, laws, wheel_rel_body) -> dict | None:
        """The top mount's slide at the strut top, along the spring tendon at the design pose (so
        its travel is in series with the spring's, as on the strut): its reference holds the
        static spring force, so it sits at 0 in the static pose."""
        if mount is None:
            return None
        axis = laws.spring_upper - laws.spring_lower
        force = preload.spring_force_n[corner]
        return {"pos": wheel_rel_body + laws.mount, "axis": axis / np.linalg.norm(axis),
                "stiffness": mount.stiffness_n_per_m, "damping": mount.damping_n_s_per_m, "mass": mount.mass_kg,
                "springref": -force / mount.stiffness_n_per_m, "inertia": [mount.mass_kg * 0.08**2 / 6.0] * 3}

    def axle_report(self, vehicle, axle, kinematics) -> dict:
        """The linkage's entries (an anti-roll rate where it has one)."""
        return self.linkage.axle_report(vehicle, axle, kinematics)
