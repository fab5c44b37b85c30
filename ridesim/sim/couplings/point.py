"""Tyre coupling "point": the road height under the wheel centre (a single-point follower, as
Chrono's SINGLE_POINT collision and the Adams PAC2002 default)."""

from __future__ import annotations

from ridesim.sim.couplings import road_following
from ridesim.sim.couplings.road_following import check  # noqa: F401 - every road suits it

NAME = "point"
DESCRIPTION = "the road height under the wheel centre (single-point contact)"
STEADY_START = True  # a run may start from the linear steady state (ridesim.sim.steady)


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The road-following car on the road height under each wheel centre."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="point")
