"""Tyre coupling "ring": the tandem cam plus a rigid ring, all in MJCF (MF-Swift's rigid ring,
vertical direction): a belt body on each wheel carrier held by the sidewall's stiffness and
damping, and a residual element from the belt to the road in series with it
(ridesim.model.tyre_elements)."""

from __future__ import annotations

from ridesim.sim.couplings import road_following

NAME = "ring"
DESCRIPTION = "tandem cam plus a rigid-ring belt on the sidewall (MF-Swift style)"


def prepare(vehicle, road, cfg, t, plan, car=None):
    """The ring-tyre car on the tandem-cam effective road."""
    return road_following.prepare(vehicle, road, cfg, t, plan, car, profile="cam", tyres="ring")
