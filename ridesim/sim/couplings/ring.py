"""Tyre coupling "ring": the tandem cam plus a rigid ring, all in MJCF (MF-Swift's rigid ring,
vertical direction): a belt body on each wheel carrier held by the sidewall's stiffness and
damping, and a residual element from the belt to the road in series with it
(ridesim.model.tyre_elements)."""

from __future__ import annotations

from ridesim.errors import InputError
from ridesim.model.tyre_elements import LAW_RANGE_M, belt_stiffness_n_per_m
from ridesim.sim.couplings import road_following

NAME = "ring"
DESCRIPTION = "tandem cam plus a rigid-ring belt on the sidewall (MF-Swift style)"
STEADY_START = True  # a run may start from the linear steady state (ridesim.sim.steady)


def check(vehicle, road, cfg) -> None:
    """The ring's residual element exists only while the sidewall is stiffer than the tyre
    over the whole law (its deflection r = delta - F / C_bz must grow with delta)."""
    t = vehicle.tyre
    c_bz = belt_stiffness_n_per_m(t)
    top = t.bottoming_depth_m if t.has_rim else LAW_RANGE_M
    k_top = t.stiffness_n_per_m(top)
    if c_bz <= 1.05 * k_top:
        raise InputError(f"tyre.belt_frequency_hz = {t.belt_frequency_hz}, tyre.belt_mass_kg = {t.belt_mass_kg}: "
                         f"the ring's sidewall m_b (2 pi f)^2 = {c_bz:.4g} N/m must be stiffer than the tyre "
                         f"({k_top:.4g} N/m at {1000 * top:.0f} mm); raise belt_frequency_hz or belt_mass_kg")


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The ring-tyre car on the tandem-cam effective road."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="cam", tyres="ring")
