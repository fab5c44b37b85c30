"""Tyre coupling "rig": the virtual tyre test rig's own effective road (ridesim.tyre_rig: a
calibrated radial / inter-radial spring ring rolled over the obstacle at the static load),
computed once per road and cached like the cam's; roughness away from the obstacle through
the cam (ridesim.sim.road_input.rig_correction)."""

from __future__ import annotations

from ridesim.sim.couplings import road_following
from ridesim.sim.couplings.road_following import check  # noqa: F401 - every road suits it

NAME = "rig"
DESCRIPTION = "the virtual flexible-ring rig's effective road of the obstacle at the static load"
STEADY_START = True  # a run may start from the linear steady state (ridesim.sim.steady)


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The road-following car on the rig's effective road."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="rig")
