"""The reduced-coordinate suspension (ridesim.model.reduced): a hinge per corner on the
linkage's own laws. Checked against the linkage it is fitted to: statics, the laws at the
design pose, the path over the travel, and the bump run's objectives."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from ridesim.cli import app
from ridesim.model.build import build_car, car_for_numbers, numbers_only
from ridesim.names import OBJECTIVE_NAMES
from ridesim.optimize import OptimisationSpec
from ridesim.params import load_vehicle, with_suspension_model
from ridesim.sim.simulate import simulate
from ridesim.summary import study_objectives

PRESETS = ("baseline", "baseline_dw")  # a MacPherson and a double-wishbone front


@pytest.fixture(scope="module", params=PRESETS)
def cars(request):
    vehicle = load_vehicle(request.param)
    return build_car(vehicle), build_car(with_suspension_model(vehicle, "reduced"))


def test_the_reduced_corner_has_no_constraint_rows(cars):
    linkage, reduced = cars
    assert linkage.model.neq > 0 and reduced.model.neq == 0
    assert reduced.model.nv < linkage.model.nv


def test_statics_and_laws_are_the_linkages(cars):
    linkage, reduced = cars
    for c, load in linkage.static_loads_n.items():
        assert reduced.static_loads_n[c] == pytest.approx(load, rel=1e-3), c
    for c, k in linkage.kinematics.items():
        r = reduced.kinematics[c]
        assert r.spring_ratio == pytest.approx(k.spring_ratio, rel=1e-3), c
        assert r.damper_ratio == pytest.approx(k.damper_ratio, rel=1e-3), c
        assert r.unsprung_mass_kg == pytest.approx(k.unsprung_mass_kg, rel=5e-3), c
        assert r.unsprung_weight_mass_kg == pytest.approx(k.unsprung_weight_mass_kg, rel=1e-3), c
        # the preload term of the wheel rate rides on the ratio's slope, fitted at the design pose
        assert r.wheel_rate_n_per_m == pytest.approx(k.wheel_rate_n_per_m, rel=0.02), c


def test_the_path_error_is_reported_over_the_travel(cars):
    _, reduced = cars
    errors = reduced.info["reduced_path_error"]
    assert set(errors) == {"fl", "fr"}  # the twist beam's arms are hinges already
    for e in errors.values():
        assert e["vertical_m"] < 1e-9  # the rise is the travel by construction
        assert e["fore_aft_m"] < 2e-3  # the side-view path (fore-aft force, wheelbase)
        assert 0 < e["wheel_centre_m"] < 0.03 and e["camber_rad"] < 0.05
        assert e["spring_ratio"] < 0.08 and abs(e["kinetic_mass_kg"]) < 0.5


def test_a_bump_run_agrees_with_the_linkage():
    spec = OptimisationSpec(load_vehicle("baseline"))
    road = spec.road.build()
    values = {}
    for tier in ("linkage", "reduced"):
        vehicle = with_suspension_model(spec.vehicle, tier)
        result = simulate(vehicle, road, spec.config)
        objectives, _ = study_objectives(result, vehicle, spec.config)
        values[tier] = np.array([objectives[o] for o in OBJECTIVE_NAMES])
    assert np.max(np.abs(values["reduced"] / values["linkage"] - 1)) < 0.02


def test_a_tier_is_not_a_number_and_numbers_are_written_into_the_reduced_car():
    vehicle = with_suspension_model(load_vehicle("baseline"), "reduced")
    assert not numbers_only(load_vehicle("baseline"), vehicle)
    stiffer = vehicle.model_copy(update={"front": vehicle.front.model_copy(update={"spring_rate_n_per_m": 30000.0})})
    fast, full = car_for_numbers(build_car(vehicle), stiffer), build_car(stiffer)
    assert fast.model.tendon_stiffness.tolist() == full.model.tendon_stiffness.tolist()
    np.testing.assert_allclose(fast.model.tendon_lengthspring, full.model.tendon_lengthspring, rtol=0, atol=1e-12)


def test_the_option_names_the_tier_and_refuses_others(tmp_path):
    runner = CliRunner()
    bad = runner.invoke(app, ["model", "--suspension-model", "spline", "--out", str(tmp_path / "m")])
    assert bad.exit_code == 2 and "suspension_model" in bad.output and "'reduced'" in bad.output
    ok = runner.invoke(app, ["model", "--suspension-model", "reduced", "--out", str(tmp_path / "m")])
    assert ok.exit_code == 0, ok.output
    vehicle = json.loads((tmp_path / "m" / "vehicle.json").read_text())
    assert "reduced_path_error" in json.dumps(vehicle)


def test_every_element_keeps_the_unsprung_mass_of_the_hinge():
    """With every element on (top mount, wheel recession, tables, stops), the reduced hinge
    carries the linkage's kinetic-energy mass at the wheel centre: its own body parts are not
    confused with the elements' (a recession carrier is another body)."""
    import mujoco

    from ridesim.model.kinematics import arm_dof

    vehicle = with_suspension_model(load_vehicle("baseline_curves"), "reduced")
    car = build_car(vehicle)
    m = car.model
    d = mujoco.MjData(m)
    d.qpos[:] = car.qpos_eq
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    linkage = build_car(load_vehicle("baseline_curves")).kinematics
    for c in ("fl", "fr"):
        dof, gain = arm_dof(m, vehicle, c), car.kinematics[c].arm_angle_per_m
        spin = int(m.joint(f"{c}_wheel_spin").dofadr[0])
        # the hinge's inertia per wheel rise, the wheel free to spin
        hinge = full[dof, dof] - full[dof, spin] ** 2 / full[spin, spin]
        assert hinge * gain**2 == pytest.approx(linkage[c].unsprung_mass_kg, rel=0.01), c
