"""Suspension types as modules, picked by the ``suspension`` key of each axle in the preset.

Adding a type: a template ``vehicle_mjcf/suspensions/<type>.xml.j2``, a module here with its
``SUSPENSION`` object (ridesim.model.suspensions.base explains the hooks), its parameter
schema in ridesim.params.schema, and one line in ``REGISTRY``.
"""

from __future__ import annotations

from ridesim.model.suspensions import double_wishbone, macpherson, twist_beam
from ridesim.model.suspensions.base import Suspension

REGISTRY: dict[str, Suspension] = {
    m.SUSPENSION.kind: m.SUSPENSION for m in (macpherson, double_wishbone, twist_beam)
}


def suspension_of(vehicle, axle: str) -> Suspension:
    """The suspension type of one axle of a vehicle."""
    return REGISTRY[vehicle.axle(axle).suspension]
