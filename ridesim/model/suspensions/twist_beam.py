"""Twist-beam (torsion-beam) axle (template suspensions/twist_beam.xml.j2).

Two trailing arms hinged at the body bushings, spring and damper as spatial tendons between
arm and body along their own axes, and the beam's torsional compliance as a fixed tendon
q_left - q_right with the beam's torsion stiffness: parallel travel does not load it,
one-sided travel twists it and so loads the other side too.
"""

from __future__ import annotations

import numpy as np

from ridesim.model.suspensions.base import (
    Element,
    Suspension,
    box_inertia,
    corner_setup,
    stop_range,
    wheel_context,
)
from ridesim.names import TWIST_BEAM


class TwistBeam(Suspension):
    """Twist-beam axle: trailing-arm hinges coupled by the beam's torsion."""
    kind = "twist_beam"
    template = "suspensions/twist_beam.xml.j2"
    joints = ("trailing_arm",)
    parts = ("trailing_arm", "recession", "spring", "damper", "spring_lower", "spring_upper", "damper_lower",
             "damper_upper")
    spring = Element("tendon", "spring")
    damper = Element("tendon", "damper")

    def corner_context(self, vehicle, axle, corner, wc, cog, preload, contact) -> dict:
        """Template context of one trailing arm."""
        ra, P, m_corner = corner_setup(vehicle, axle, corner, wc)
        pivot = P["arm_pivot"]
        spring_len = float(np.linalg.norm(P["spring_upper"] - P["spring_lower"]))
        free = self.spring_free_length(preload, corner, spring_len, ra.spring_rate_n_per_m, ra.spring)
        arm_mass = ra.arm_mass_share * m_corner
        wheel_rel = wc - pivot
        return {
            "names": self.names(corner),
            "arm_pos": pivot - cog,
            "arm_range": stop_range(preload.arm_angle_per_m.get(corner), ra),
            "arm_com": 0.5 * wheel_rel,
            "arm_mass": arm_mass,
            "arm_inertia": box_inertia(arm_mass, 0.35),
            "wheel_pos": wheel_rel,
            "beam_from": P["spring_lower"] - pivot,
            "beam_to": np.array([P["spring_lower"][0], 0.0, P["spring_lower"][2]]) - pivot,
            "spring_lower": P["spring_lower"] - pivot,
            "spring_upper": P["spring_upper"] - cog,
            "damper_lower": P["damper_lower"] - pivot,
            "damper_upper": P["damper_upper"] - cog,
            "spring_free_length": free,
            **self.elements(ra, corner, preload, free, wc - cog),
            "contact": contact,
            **wheel_context(vehicle, ra.wheel_mass_share * m_corner),
        }

    def axle_context(self, vehicle, axle, corners) -> dict:
        """The axle's corners plus the beam (a fixed tendon over both arm hinges)."""
        return super().axle_context(vehicle, axle, corners) | {
            "beam": {"name": TWIST_BEAM, "stiffness": vehicle.axle(axle).twist_beam_torsion_n_m_per_rad}}

    def write_numbers(self, m, vehicle, axle, corners, preload) -> None:
        """The corners' springs and dampers, and the beam's torsion stiffness."""
        super().write_numbers(m, vehicle, axle, corners, preload)
        m.tendon_stiffness[m.tendon(TWIST_BEAM).id] = vehicle.axle(axle).twist_beam_torsion_n_m_per_rad

    def axle_report(self, vehicle, axle, kinematics) -> dict:
        """The beam's equivalent anti-roll rate between the wheel centres."""
        g = abs(kinematics.arm_angle_per_m)
        # the beam as an equivalent anti-roll spring between the two wheel centres
        rate = vehicle.axle(axle).twist_beam_torsion_n_m_per_rad * g * g
        return {"antiroll_rate_n_per_m": rate, "twist_beam_antiroll_rate_n_per_m": rate}


SUSPENSION = TwistBeam()
