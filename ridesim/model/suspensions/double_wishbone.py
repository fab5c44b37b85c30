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
    box_inertia,
    hardpoints_in_world,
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
    parts = ("lower_arm", "upper_arm", "knuckle", "ball_joint", "upper_ball_joint", "spring", "damper",
             "spring_lower", "spring_upper", "damper_lower", "damper_upper", "tie_rod", "tie_rod_inner",
             "tie_rod_outer")
    spring = Element("tendon", "spring")
    damper = Element("tendon", "damper")

    def corner_context(self, vehicle, axle, corner, wc, cog, preload, contact) -> dict:
        """Template context of one double-wishbone corner."""
        ax = vehicle.axle(axle)
        P = hardpoints_in_world(ax.hardpoints, wc, corner)
        m_corner = vehicle.unsprung.corner_mass_kg(axle)
        lower, upper = P["lca_rear"] - P["lca_front"], P["uca_rear"] - P["uca_front"]
        lower_mass, upper_mass = ax.lower_arm_mass_share * m_corner, ax.upper_arm_mass_share * m_corner
        knuckle_mass = ax.knuckle_mass_share * m_corner
        spring_len = float(np.linalg.norm(P["spring_upper"] - P["spring_lower"]))
        return {
            "names": self.names(corner),
            "lower_pos": P["lca_front"] - cog,
            "lower_axis": lower / np.linalg.norm(lower),
            # bump and rebound stops on the lower-arm hinge
            "arm_range": stop_range(preload.arm_angle_per_m.get(corner), ax),
            "lower_rear": lower,
            "lower_com": (P["lca_front"] + P["lca_rear"] + P["lca_outer"]) / 3.0 - P["lca_front"],
            "lower_mass": lower_mass,
            "lower_inertia": box_inertia(lower_mass, 0.3),
            "spring_lower": P["spring_lower"] - P["lca_front"],
            "damper_lower": P["damper_lower"] - P["lca_front"],
            "knuckle_pos": P["lca_outer"] - P["lca_front"],
            "knuckle_com": (P["lca_outer"] + P["uca_outer"] + wc) / 3.0 - P["lca_outer"],
            "knuckle_mass": knuckle_mass,
            "knuckle_inertia": box_inertia(knuckle_mass, 0.25),
            "upper_joint": P["uca_outer"] - P["lca_outer"],
            "wheel_pos": wc - P["lca_outer"],
            "tie_outer": P["tie_rod_outer"] - P["lca_outer"],
            "upper_pos": P["uca_front"] - cog,
            "upper_axis": upper / np.linalg.norm(upper),
            "upper_rear": upper,
            "upper_outer": P["uca_outer"] - P["uca_front"],
            "upper_com": (P["uca_front"] + P["uca_rear"] + P["uca_outer"]) / 3.0 - P["uca_front"],
            "upper_mass": upper_mass,
            "upper_inertia": box_inertia(upper_mass, 0.25),
            "spring_upper": P["spring_upper"] - cog,
            "damper_upper": P["damper_upper"] - cog,
            "tie_inner": P["tie_rod_inner"] - cog,
            "spring_rate": ax.spring_rate_n_per_m,
            "spring_free_length": self.spring_free_length(preload, corner, spring_len, ax.spring_rate_n_per_m),
            "damper": ax.damper_n_s_per_m,
            "contact": contact,
            **wheel_context(vehicle, ax.wheel_mass_share * m_corner),
        }


SUSPENSION = DoubleWishbone()
