"""Tyre coupling "cam": the tandem elliptical cam (Zegelaar 1998, Schmeitz 2004; MF-Swift's
enveloping model) with the tyre's cam parameters (roads.envelope.effective_road)."""

from __future__ import annotations

from ridesim.sim.couplings import road_following
from ridesim.sim.couplings.road_following import check  # noqa: F401 - every road suits it

NAME = "cam"
DESCRIPTION = "tandem elliptical cam effective road (MF-Swift style enveloping)"
STEADY_START = True  # a run may start from the linear steady state (ridesim.sim.steady)


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The road-following car on the tandem-cam effective road."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="cam")
