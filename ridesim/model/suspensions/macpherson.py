"""MacPherson strut (one module per suspension type; template suspensions/macpherson.xml.j2).

Lower control arm on a hinge, knuckle on the lower ball joint, strut rod sliding in the tube
clamped to the knuckle and closed to the body at the top mount (connect equality), tie rod
as a fixed-length tendon. Spring (with preload) and damper act along the strut axis as the
slide joint's stiffness and damping.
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


class MacPherson(Suspension):
    """MacPherson corner: lower arm hinge, knuckle ball joint, strut slide closed at the top mount, tie rod."""
    kind = "macpherson"
    template = "suspensions/macpherson.xml.j2"
    joints = ("lower_arm", "ball_joint", "strut")
    loop_equalities = ("top_mount", "tie_rod")
    parts = ("lower_arm", "knuckle", "ball_joint", "strut_rod", "strut", "strut_top", "tie_rod", "tie_rod_inner",
             "tie_rod_outer", "top_mount", "top_mount_body", "top_mount_slide", "recession")
    spring = Element("joint", "strut")
    damper = Element("joint", "strut")
    spring_mounts = damper_mounts = ("strut_top", "strut_lower")

    def corner_context(self, vehicle, axle, corner, wc, cog, preload, contact) -> dict:
        """Template context of one MacPherson corner."""
        fa, P, m_corner = corner_setup(vehicle, axle, corner, wc)
        strut = P["strut_top"] - P["strut_lower"]
        knuckle_com = (P["lca_outer"] + P["strut_lower"] + wc) / 3.0
        knuckle_mass = fa.knuckle_mass_share * m_corner
        free = self.spring_free_length(preload, corner, 0.0, fa.spring_rate_n_per_m, fa.spring)
        return {
            "names": self.names(corner),
            "arm": a_arm_context(P, "lca", cog, fa.arm_mass_share * m_corner, 0.3),
            # the rigid travel limits on the arm hinge (its subtree inertia makes the limit stiff)
            "arm_range": stop_range(preload.arm_angle_per_m.get(corner), fa),
            "knuckle_com": knuckle_com - P["lca_outer"],
            "knuckle_mass": knuckle_mass,
            "knuckle_inertia": box_inertia(knuckle_mass, 0.25),
            "strut_lower": P["strut_lower"] - P["lca_outer"],
            "tube_top": P["strut_lower"] + 0.55 * strut - P["lca_outer"],
            "rod_pos": P["strut_top"] - P["lca_outer"],
            "rod_bottom": -0.5 * strut,
            "strut_axis": strut / np.linalg.norm(strut),
            "springref": free,
            "top_mount": self._top_mount(fa, preload, corner),
            **self.elements(fa, corner, preload, free, wc - cog),
            # a top mount takes its mass from the rod's (strut_rod_mass_kg holds the mount): both sit at the
            # strut top, so the car's mass and its distribution are unchanged
            "rod_mass": fa.strut_rod_mass_kg - (fa.top_mount.mass_kg if fa.top_mount else 0.0),
            "wheel_pos": wc - P["lca_outer"],
            "tie_outer": P["tie_rod_outer"] - P["lca_outer"],
            "tie_inner": P["tie_rod_inner"] - cog,
            "top_pos": P["strut_top"] - cog,
            "contact": contact,
            **wheel_context(vehicle, fa.wheel_mass_share * m_corner),
        }

    @staticmethod
    def _top_mount(fa, preload, corner) -> dict | None:
        """The top mount's slide along the strut axis: its reference holds the static strut force
        (the rod pushes the mount up the axis), so it sits at 0 in the static pose."""
        mount = fa.top_mount
        if mount is None:
            return None
        force = preload.spring_force_n[corner]
        return {"stiffness": mount.stiffness_n_per_m, "damping": mount.damping_n_s_per_m, "mass": mount.mass_kg,
                "springref": -force / mount.stiffness_n_per_m, "inertia": box_inertia(mount.mass_kg, 0.08)}


SUSPENSION = MacPherson()
