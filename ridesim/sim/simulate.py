"""The entry point of a run: ``simulate(vehicle, road, config)`` drives the car at constant speed
over a road and returns the study's signals (ridesim.sim.runner runs it; an iterated tyre model's
passes are ridesim.sim.iterated's)."""

from __future__ import annotations

from ridesim.model.build import BuiltCar
from ridesim.params import Vehicle
from ridesim.sim import iterated
from ridesim.sim.config import SimConfig
from ridesim.sim.result import SimResult
from ridesim.sim.runner import RunSetup, _rollout_chunked, finish_run, prepare_run, run_setup
from ridesim.tyre import tyre_model
from roads.courses import Road

__all__ = ["RunSetup", "SimConfig", "SimResult", "_rollout_chunked", "finish_run", "prepare_run", "run_setup",
           "simulate"]


def simulate(vehicle: Vehicle, road: Road, config: SimConfig = SimConfig(),
             car: BuiltCar | None = None) -> SimResult:
    """Drive ``vehicle`` over ``road`` at constant speed; return the signals and checks.

    Args:
        vehicle: validated parameters (ridesim.params.load_vehicle).
        road: a road (roads.make_course or RoadSpec.build()).
        config: run settings; ``tyre_model`` picks the tyre (ridesim.tyre),
            ``start`` and ``lead_s`` the initial state and the unrecorded lead.
        car: an already built car for this vehicle and timestep (road-following couplings
            only; the contact coupling refuses one).

    Returns:
        SimResult; ``ok`` is False with the reason in ``error`` when the run diverged, raised
        MuJoCo warnings, lost a tyre's contact too long or missed the speed.

    Raises:
        InputError: bad settings, or a road too short for the run.
    """
    enveloping = tyre_model(config.tyre_model).enveloping
    if enveloping.iterated:
        return iterated.simulate(vehicle, road, config, car, passes=enveloping.passes)
    setup = prepare_run(vehicle, road, config, car)
    if isinstance(setup, SimResult):
        return setup
    return run_setup(setup)
