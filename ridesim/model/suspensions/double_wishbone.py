"""Double wishbone, short-long arm (template suspensions/double_wishbone.xml.j2).

Lower and upper A-arms on body hinges; the knuckle sits on the lower ball joint and is closed
to the upper arm at the upper ball joint (connect equality); the tie rod is a fixed-length
tendon. Spring and damper are spatial tendons from the lower arm to the body along their own
axes (a coil-over), so the study's rates act along the spring axis as on the MacPherson.
"""

from __future__ import annotations

import numpy as np

from ridesim.model.suspensions.base import (
    Element,
    Suspension,
    a_arm_context,
    box_inertia,
    corner_setup,
    stop_range,
    wheel_context,
)


class DoubleWishbone(Suspension):
    """Double-wishbone corner: lower and upper arm hinges, the knuckle on the lower ball joint,
    the upper ball joint and the tie rod closed by equalities."""
    kind = "double_wishbone"
    template = "suspensions/double_wishbone.xml.j2"
    joints = ("lower_arm", "ball_joint", "upper_arm")
    loop_equalities = ("upper_ball_joint", "tie_rod")
    parts = ("lower_arm", "upper_arm", "knuckle", "recession", "ball_joint", "upper_ball_joint", "spring", "damper",
             "spring_lower", "spring_upper", "damper_lower", "damper_upper", "tie_rod", "tie_rod_inner",
             "tie_rod_outer")
    spring = Element("tendon", "spring")
    damper = Element("tendon", "damper")

    def corner_context(self, vehicle, axle, corner, wc, cog, preload, contact) -> dict:
        """Template context of one double-wishbone corner."""
        ax, P, m_corner = corner_setup(vehicle, axle, corner, wc)
        knuckle_mass = ax.knuckle_mass_share * m_corner
        spring_len = float(np.linalg.norm(P["spring_upper"] - P["spring_lower"]))
        free = self.spring_free_length(preload, corner, spring_len, ax.spring_rate_n_per_m, ax.spring)
        return {
            "names": self.names(corner),
            "lower": a_arm_context(P, "lca", cog, ax.lower_arm_mass_share * m_corner, 0.3),
            "upper": a_arm_context(P, "uca", cog, ax.upper_arm_mass_share * m_corner, 0.25),
            # the rigid travel limits on the lower-arm hinge
            "arm_range": stop_range(preload.arm_angle_per_m.get(corner), ax),
            "spring_lower": P["spring_lower"] - P["lca_front"],
            "damper_lower": P["damper_lower"] - P["lca_front"],
            "knuckle_com": (P["lca_outer"] + P["uca_outer"] + wc) / 3.0 - P["lca_outer"],
            "knuckle_mass": knuckle_mass,
            "knuckle_inertia": box_inertia(knuckle_mass, 0.25),
            "upper_joint": P["uca_outer"] - P["lca_outer"],
            "wheel_pos": wc - P["lca_outer"],
            "tie_outer": P["tie_rod_outer"] - P["lca_outer"],
            "spring_upper": P["spring_upper"] - cog,
            "damper_upper": P["damper_upper"] - cog,
            "tie_inner": P["tie_rod_inner"] - cog,
            "spring_free_length": free,
            **self.elements(ax, corner, preload, free, wc - cog),
            "contact": contact,
            **wheel_context(vehicle, ax.wheel_mass_share * m_corner),
        }


SUSPENSION = DoubleWishbone()
