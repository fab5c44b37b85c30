"""Tyre coupling "envelope": the overlap area of the unloaded disc with the road turned into an
equivalent flat-road depth (Chrono's ENVELOPE collision, after Sui & Hirshey 2001), at the
static load (roads.envelope.disc_envelope)."""

from __future__ import annotations

from ridesim.sim.couplings import road_following
from ridesim.sim.couplings.road_following import check  # noqa: F401 - every road suits it

NAME = "envelope"
DESCRIPTION = "disc overlap area at the static load, as an equivalent depth (Chrono ENVELOPE)"
STEADY_START = True  # a run may start from the linear steady state (ridesim.sim.steady)


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The road-following car on the disc-envelope effective road."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="envelope")
