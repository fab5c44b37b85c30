"""Couplings: how a tyre model (ridesim.tyre.models) runs. A road-following coupling drives the
tendon or ring structure through road points on the effective road, computed before the run; the
contact coupling puts the disc in MuJoCo contact with the road's surface. Each has
``check(vehicle, road, cfg, model)`` (InputError before anything is written) and
``prepare(vehicle, road, cfg, t, plan, car, model) -> Prepared``: the built car, its initial
state, every control of the run and ``observe`` (ridesim.tyre.couplings.base), so the runner
needs one ``mujoco.rollout`` call per chunk and no Python in the loop.
"""

from __future__ import annotations

from ridesim.tyre.couplings import contact, road_following
from ridesim.tyre.models import TyreModel, tyre_model


def coupling(model: str | TyreModel):
    """The coupling module that runs a tyre model (a name or a TyreModel)."""
    model = tyre_model(model) if isinstance(model, str) else model
    return road_following if model.enveloping.road_following else contact


def prepare(vehicle, road, cfg, t, plan, car=None, inputs=None):
    """The run of ``cfg.tyre_model`` prepared by its coupling (ridesim.tyre.couplings.base.Prepared);
    ``inputs`` replaces a road-following model's effective road (an iterated model's pass)."""
    model = tyre_model(cfg.tyre_model)
    return coupling(model).prepare(vehicle, road, cfg, t, plan, car, model, inputs=inputs)
