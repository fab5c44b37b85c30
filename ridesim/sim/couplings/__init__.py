"""Tyre-road couplings as peer modules, picked by name (``--tyre-model``, SimConfig.tyre_model).

Each module has ``NAME``, ``DESCRIPTION`` and ``prepare(...) -> Prepared``
(ridesim.sim.couplings.base); the runner looks the module up here and names none of them.
"""

from __future__ import annotations

from ridesim.sim.couplings import contact, follower

COUPLINGS = {m.NAME: m for m in (follower, contact)}
