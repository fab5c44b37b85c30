"""No rebuild for numbers (ridesim.model.build.car_for_numbers, the optimiser's design cars):
a design's springs, dampers and twist-beam torsion written into the baseline car's compiled
arrays give the car that ``build_car`` renders and compiles for it: every MjModel array equal
bit for bit (springs and dampers), and the same objectives (bit for bit; the twist beam within
1e-9, the rounding of the settled pose that build_car computes again for a new beam)."""

import numpy as np
import pytest

from ridesim.model.build import build_car, car_for_numbers, numbers_only
from ridesim.optimize import OptimisationSpec
from ridesim.optimize.problem import base_car, design_car
from ridesim.params import load_vehicle
from ridesim.sim.simulate import simulate
from ridesim.summary import study_objectives

PRESETS = ("baseline", "baseline_dw", "compact")
NUMBERS = ("front_spring", "rear_spring", "front_damper", "rear_damper", "twist_beam")


def model_arrays(m) -> dict[str, np.ndarray]:
    """Every array of a compiled MjModel, by name."""
    out = {}
    for name in dir(m):
        if not name.startswith("_"):
            value = getattr(m, name)
            if isinstance(value, np.ndarray):
                out[name] = value
    return out


def differing_arrays(a, b) -> list[str]:
    """The names of the MjModel arrays that differ (shape or any value, NaN equal to NaN)."""
    fa, fb = model_arrays(a), model_arrays(b)
    assert fa.keys() == fb.keys() and len(fa) > 100  # the detector sees the whole model
    return sorted(k for k in fa if fa[k].shape != fb[k].shape or not np.array_equal(fa[k], fb[k], equal_nan=True))


def designs(n: int, seed: int) -> np.ndarray:
    """``n`` designs over the five number variables; the first half keep the twist beam."""
    x = np.random.default_rng(seed).uniform(0.5, 2.0, (n, len(NUMBERS)))
    x[: n // 2, 4] = 1.0
    return x


@pytest.fixture(scope="module", params=PRESETS)
def spec(request):
    return OptimisationSpec(load_vehicle(request.param), variables=NUMBERS)


def test_written_car_is_the_compiled_car(spec):
    base = base_car(spec)
    for x in designs(4, 1):
        vehicle = spec.vehicle_for(x)
        fast, full = car_for_numbers(base, vehicle), build_car(vehicle, timestep_s=spec.config.timestep_s)
        differ = differing_arrays(fast.model, full.model)
        if x[4] == 1.0:  # springs and dampers: the same model, the same statics and report
            assert differ == []
            np.testing.assert_array_equal(fast.qpos_eq, full.qpos_eq)
            assert fast.static_loads_n == full.static_loads_n and fast.wheel_rel_z0 == full.wheel_rel_z0
            assert fast.info == full.info and fast.kinematics == full.kinematics
            assert fast.xml == full.xml  # rendered on first use
        else:  # a new beam: build_car settles its pose again, which moves the spring references by rounding
            assert set(differ) <= {"qpos_spring", "tendon_lengthspring"}, differ
            for name in differ:
                a, b = getattr(fast.model, name), getattr(full.model, name)
                assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name
            assert fast.model.tendon_stiffness.tolist() == full.model.tendon_stiffness.tolist()
            assert np.abs(fast.qpos_eq - full.qpos_eq).max() < 1e-9


def test_written_car_leaves_the_base_car_alone(spec):
    base = base_car(spec)
    before = {k: v.copy() for k, v in model_arrays(base.model).items()}
    car_for_numbers(base, spec.vehicle_for([0.5, 2.0, 0.7, 1.3, 1.5]))
    assert all(np.array_equal(v, getattr(base.model, k), equal_nan=True) for k, v in before.items())


def test_more_than_numbers_is_refused():
    spec = OptimisationSpec(load_vehicle("baseline"), variables=("front_spring", "tyre_stiffness"))
    vehicle = spec.vehicle_for([1.2, 1.3])  # a tyre stiffness moves the wheel centres: built again
    assert not numbers_only(spec.vehicle, vehicle)
    assert design_car(spec, vehicle) is None
    with pytest.raises(ValueError, match="differ in more than"):
        car_for_numbers(base_car(spec), vehicle)


def _objectives_equal_rebuild(spec, xs):
    road = spec.road.build()
    worst = 0.0
    for x in xs:
        vehicle = spec.vehicle_for(x)
        fast = simulate(vehicle, road, spec.config, car=design_car(spec, vehicle))
        full = simulate(vehicle, road, spec.config)
        assert fast.ok == full.ok
        got, want = study_objectives(fast, vehicle, spec.config), study_objectives(full, vehicle, spec.config)
        if x[4] == 1.0:
            assert got == want  # bit for bit
        else:
            for g, w in zip(got, want):
                for k in w:
                    rel = abs(g[k] - w[k]) / abs(w[k])
                    worst = max(worst, rel)
                    assert rel < 1e-9, (k, g[k], w[k])
    return worst


def test_objectives_equal_the_rebuilt_cars(spec):
    worst = _objectives_equal_rebuild(spec, designs(2, 2))
    print(f"{spec.vehicle.name}: largest relative difference with a new beam {worst:.1e}")


@pytest.mark.slow
def test_objectives_equal_the_rebuilt_cars_20_designs(spec):
    worst = _objectives_equal_rebuild(spec, designs(20, 3))
    print(f"{spec.vehicle.name}: largest relative difference with a new beam {worst:.1e}")


def test_written_ring_car_is_the_compiled_ring_car():
    # another tyre structure: the model differs from the tendon car that gives the statics
    vehicle0 = load_vehicle("baseline")
    base = build_car(vehicle0, tyres="ring")
    spec = OptimisationSpec(vehicle0)
    vehicle = spec.vehicle_for([0.6, 1.8, 1.4, 0.7])
    fast, full = car_for_numbers(base, vehicle), build_car(vehicle, tyres="ring")
    assert fast.statics[0] is not fast.model
    assert differing_arrays(fast.model, full.model) == []
    assert differing_arrays(fast.statics[0], full.statics[0]) == []
    assert fast.info == full.info and fast.xml == full.xml
