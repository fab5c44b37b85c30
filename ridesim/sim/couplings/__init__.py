"""Tyre-road couplings as peer modules, picked by name (``--tyre-model``, SimConfig.tyre_model).

Each module has ``NAME``, ``DESCRIPTION`` and ``prepare(...) -> Prepared``
(ridesim.sim.couplings.base); the runner looks the module up here and names none of them.
``follower`` (the name of the first version's road-following tyre) is kept for one version
as an alias of the default.
"""

from __future__ import annotations

from ridesim.sim.couplings import cam, contact, envelope, point, rig, ring

COUPLINGS = {m.NAME: m for m in (point, envelope, cam, ring, rig, contact)}
DEFAULT = "cam"
ALIASES = {"follower": DEFAULT}
NAMES = (*COUPLINGS, *ALIASES)


def coupling(name: str):
    """The coupling module of a tyre-model name (aliases resolved)."""
    return COUPLINGS[ALIASES.get(name, name)]


def resolved(name: str) -> str:
    """The tyre-model name an alias stands for."""
    return ALIASES.get(name, name)
