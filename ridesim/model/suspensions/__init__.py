"""Suspension types as modules, picked by the ``suspension`` key of each axle in the preset.

Adding a type: a template ``vehicle_mjcf/suspensions/<type>.xml.j2``, a module here with its
``SUSPENSION`` object (ridesim.model.suspensions.base explains the hooks), its parameter
schema in ridesim.params.schema, and one line in ``REGISTRY`` (and in ``REDUCED`` where its
corner has loop closures: ridesim.model.reduced fits the reduced form to it).
"""

from __future__ import annotations

from ridesim.model.suspensions import double_wishbone, macpherson, twist_beam
from ridesim.model.suspensions.base import Suspension
from ridesim.model.suspensions.reduced import Reduced

REGISTRY: dict[str, Suspension] = {
    m.SUSPENSION.kind: m.SUSPENSION for m in (macpherson, double_wishbone, twist_beam)
}
# the reduced-coordinate forms; the twist beam needs none (its arms are hinges already, no loop)
REDUCED: dict[str, Suspension] = {m.SUSPENSION.kind: Reduced(m.SUSPENSION) for m in (macpherson, double_wishbone)}


def suspension_of(vehicle, axle: str) -> Suspension:
    """The suspension of one axle of a vehicle, in the vehicle's model tier
    (``suspension_model``: the linkage, or its reduced form where it has one)."""
    kind = vehicle.axle(axle).suspension
    if vehicle.suspension_model == "reduced" and kind in REDUCED:
        return REDUCED[kind]
    return REGISTRY[kind]
