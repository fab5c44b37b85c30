"""Suspension force elements (ridesim.params.elements, ridesim.model.elements): damper tables,
progressive springs, jounce bumpers and rebound stops, top mount and wheel recession."""

from __future__ import annotations

import copy
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from ridesim.model.build import build_car
from ridesim.model.elements import TRAVEL_ANCHOR_M, damper_terms, spring_terms, stop_terms
from ridesim.names import CORNERS, WHEEL_REL, corner_part, susp_defl, tire_fz
from ridesim.params import apply_scale, load_raw, load_vehicle, validate
from ridesim.params.elements import DamperCurve, SpringCurve, Stop
from ridesim.sim.config import SimConfig
from ridesim.sim.simulate import simulate
from roads.spec import RoadSpec

TABLES = [
    DamperCurve(bump=[[0.05, 71.5], [0.1, 128.7], [0.3, 257.4], [1.5, 772.2]],
                rebound=[[0.05, 71.5], [0.2, 271.7], [0.6, 679.25], [1.5, 1580.15]]),  # digressive, asymmetric
    DamperCurve(bump=[[0.1, 300], [0.5, 500], [1, 1500]], rebound=[[0.2, 100], [0.4, 900], [1.5, 1200]]),  # mixed
    DamperCurve(bump=[[0.1, 100], [1, 300]], rebound=[[0.1, 300], [0.3, 500], [2, 700]]),  # first slopes differ
]


def _curves_without(*keys: str) -> dict:
    raw = copy.deepcopy(load_raw("baseline_curves"))
    for key in keys:
        axle, element = key.split(".")
        raw[axle].pop(element, None)
    return raw


@pytest.mark.parametrize("curve", TABLES)
def test_damper_terms_are_the_table_everywhere_and_only_damp(curve):
    passive, terms = damper_terms(curve, "fl", "joint", "x")
    v = np.linspace(-3.0, 3.0, 6001)  # compression velocity, beyond the tables both ways
    length_rate = -v
    force = -passive * length_rate + sum((t.force_n(0.0, length_rate) for t in terms), np.zeros_like(v))
    assert np.abs(force - curve.force_n(v, 0.0)).max() < 1e-9 * np.abs(curve.force_n(v, 0.0)).max()
    assert passive >= 0 and all(t.bias[2] <= 0 for t in terms)  # MuJoCo zeroes a positive velocity bias


def test_spring_and_stop_terms_are_their_tables():
    spring = SpringCurve(points=[[0, 0], [0.05, 1000], [0.1, 2500], [0.15, 5000]])
    k, terms = spring_terms(spring, "fl", "joint", "x", 0.3)
    length = np.linspace(0.0, 0.4, 801)
    force = k * (0.3 - length) + sum(t.force_n(length, 0.0) for t in terms)
    assert np.abs(force - spring.force_n(0.3 - length)).max() < 1e-9
    bumper = Stop(gap_m=0.05, points=[[0, 0], [0.01, 400], [0.03, 4500]])
    z = np.linspace(-0.2, 0.2, 801)
    length = z - TRAVEL_ANCHOR_M  # gear -1 on the wheel-travel tendon, of length TRAVEL_ANCHOR_M - z
    jounce = sum(t.force_n(length, 0.0) for t in stop_terms(bumper, "jounce_bumper", "fl", "travel"))
    rebound = sum(t.force_n(length, 0.0) for t in stop_terms(bumper, "rebound_stop", "fl", "travel"))
    assert np.abs(-jounce - bumper.force_n(z)).max() < 1e-6  # pushes the wheel down in jounce
    assert np.abs(rebound - bumper.force_n(-z)).max() < 1e-6


def test_baseline_model_has_no_element_terms():
    car = build_car(load_vehicle("baseline"))
    assert not any(car.model.actuator(i).name.split("_", 1)[-1].startswith(("damper", "spring", "jounce", "rebound"))
                   for i in range(car.model.nu))


def _objectives(vehicle):
    r = simulate(vehicle, RoadSpec().build(), SimConfig(speed_kmh=30.0))
    assert r.ok, r.error
    from ridesim.summary import study_objectives

    return study_objectives(r, vehicle, SimConfig(speed_kmh=30.0))[0]


def test_linear_table_reproduces_the_linear_damper():
    raw = load_raw("baseline")
    for axle in ("front", "rear"):
        c = raw[axle]["damper_n_s_per_m"]
        # three collinear points per branch, not through the origin's segment alone
        raw[axle]["damper"] = {"kind": "table", "bump": [[0.2, 0.2 * c], [0.7, 0.7 * c], [1.5, 1.5 * c]],
                               "rebound": [[0.1, 0.1 * c], [1.0, c]]}
    tabled = validate(raw)
    base, table = _objectives(load_vehicle("baseline")), _objectives(tabled)
    for name, value in base.items():
        assert table[name] == pytest.approx(value, rel=1e-9, abs=0.0), name


def test_elements_that_do_not_engage_leave_the_static_pose_and_loads_and_a_flat_run_alone():
    base = load_vehicle("baseline")
    elements = validate(_curves_without("front.top_mount", "front.recession", "rear.recession"))
    a, b = build_car(base), build_car(elements)
    assert np.array_equal(a.qpos_eq, b.qpos_eq)
    assert a.static_loads_n == b.static_loads_n
    # on a flat road nothing moves fast enough to leave the damper's first segment (its slope is
    # the study's coefficient) and no stop is reached
    flat = RoadSpec(course="flat", length_m=60.0).build()
    cfg = SimConfig(speed_kmh=30.0)
    ra, rb = simulate(base, flat, cfg), simulate(elements, flat, cfg)
    assert ra.ok and rb.ok
    for c in CORNERS:
        assert np.abs(ra.signals[tire_fz(c)] - rb.signals[tire_fz(c)]).max() < 1e-6 * a.static_loads_n[c]
        assert np.abs(ra.signals[susp_defl(c)] - rb.signals[susp_defl(c)]).max() < 1e-9
    assert all(s["time_on_s"] == 0.0 for groups in rb.stops.values() for s in groups.values())


def test_progressive_spring_carries_the_static_load_at_design_ride_height():
    raw = load_raw("baseline")
    raw["front"]["spring"] = {"points": [[0.05, 1000.0], [0.15, 3000.0], [0.25, 6000.0], [0.30, 9000.0]]}
    v = validate(raw)
    car, base = build_car(v), build_car(load_vehicle("baseline"))
    assert np.array_equal(car.qpos_eq, base.qpos_eq) and car.static_loads_n == base.static_loads_n
    m, d = car.model, mujoco.MjData(car.model)
    d.qpos[:] = car.qpos_eq
    mujoco.mj_forward(m, d)
    j = m.joint("fl_strut")
    free = m.qpos_spring[j.qposadr[0]]
    compression = free - d.qpos[j.qposadr[0]]
    assert v.front.spring.force_n(compression) == pytest.approx(car.preload.spring_force_n["fl"], rel=1e-9)
    # it stays there: one second on the flat road from rest moves the body by less than 0.1 mm
    from ridesim.model.build import flat_road_ctrl

    d.ctrl[:] = flat_road_ctrl(m, v)
    z0 = d.qpos[m.joint("body_z").qposadr[0]]
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[m.joint("body_z").qposadr[0]] - z0) < 1e-4


def test_design_variable_scales_the_damper_tables_force_axis():
    raw = load_raw("baseline_curves")
    scaled = validate(apply_scale(raw, {"front_damper": 2.0}))
    base = validate(raw)
    assert scaled.front.damper_n_s_per_m == 2 * base.front.damper_n_s_per_m
    v = np.linspace(-1.5, 1.5, 31)
    assert np.allclose(scaled.front.damper.force_n(v, 0), 2 * base.front.damper.force_n(v, 0))
    assert scaled.rear.damper == base.rear.damper


def test_cleat_engages_the_jounce_bumper_without_a_spike_above_its_curve():
    """A 100 mm cleat at 40 km/h: every corner's bumper engages and its force is its curve at the
    wheel's travel along the linkage's real path (the hub's height in the body from its design
    height, as the wheel_rel sensor reads it): no spike above it, and no gear error."""
    v = load_vehicle("baseline_curves")
    # test_tyre_models' 100 mm cleat (base 100 mm): one ring map of the tyre on it for the session
    road = RoadSpec(course="bump", bump_shape="cleat", bump_height_m=0.1, bump_base_m=0.1).build()
    r = simulate(v, road, SimConfig(speed_kmh=40.0))
    assert r.ok, r.error
    car = build_car(v)
    d = mujoco.MjData(car.model)
    mujoco.mj_forward(car.model, d)  # the design pose
    for c in CORNERS:
        bumper = v.axle("front" if c.startswith("f") else "rear").jounce_bumper
        design_z = d.sensordata[car.model.sensor(corner_part(c, WHEEL_REL)).adr[0] + 2]
        travel = r.signals[susp_defl(c)] + car.wheel_rel_z0[c] - design_z  # from the design pose
        force = r.stop_forces[c]["jounce_bumper"]
        assert r.stops[c]["jounce_bumper"]["time_on_s"] > 0
        assert r.stops[c]["jounce_bumper"]["peak_force_n"] > 1000.0
        assert np.abs(force - bumper.force_n(travel)).max() < 0.5  # N, of a 6 kN peak
        assert travel.max() < bumper.reach_m + 0.03  # short of the rigid last stop
    from ridesim.summary import build_summary

    summary = build_summary(r, v, road, SimConfig(speed_kmh=40.0))
    assert set(summary["stops"]) == set(CORNERS)
    assert set(summary["stops"]["fl"]) == {"jounce_bumper", "rebound_stop"}
    assert summary["stops"]["fl"]["jounce_bumper"] == r.stops["fl"]["jounce_bumper"]
    assert "stops" not in build_summary(simulate(load_vehicle("baseline"), road, SimConfig(speed_kmh=40.0)),
                                        load_vehicle("baseline"), road, SimConfig(speed_kmh=40.0))


def test_linear_report_says_where_the_tangents_stop_being_the_car():
    from ridesim.linear import elements_validity

    assert elements_validity(load_vehicle("baseline")) == {}
    validity = elements_validity(load_vehicle("baseline_curves"))
    assert validity["front"]["damper_first_knee_m_s"] == 0.05  # the bump branch's first knee
    assert validity["rear"]["jounce_bumper_gap_m"] == 0.05 and validity["front"]["rebound_stop_gap_m"] == 0.08


# --- bad input: exit 2 naming the key, no traceback, nothing written ----------------------------

BAD = {
    "not monotone": ('[front.damper]\nbump = [[0.1, 100.0], [0.05, 150.0]]\nrebound = [[0.1, 100.0], [1.0, 900.0]]\n',
                     "front.damper.bump", "monotone"),
    "wrong sign": ('[rear.damper]\nbump = [[0.1, 100.0], [1.0, 500.0]]\nrebound = [[0.1, -100.0], [1.0, 900.0]]\n',
                   "rear.damper.rebound", "wrong sign"),
    "one point": ('[front.jounce_bumper]\ngap_m = 0.05\npoints = [[0.01, 400.0]]\n', "front.jounce_bumper.points",
                  "at least two"),
    "gap beyond travel": ('[rear.rebound_stop]\ngap_m = 0.12\npoints = [[0.0, 0.0], [0.01, 500.0]]\n',
                          "rebound_stop.gap_m", "rebound_travel_m"),
    "spring not rising": ('[front.spring]\npoints = [[0.1, 2000.0], [0.2, 2000.0]]\n', "front.spring.points",
                          "rise strictly"),
    "missing csv": ('[front.damper]\nfile = "nowhere.csv"\n', "front.damper.file", "nowhere.csv"),
    "bad csv": ('[front.damper]\nfile = "sheet.csv"\n', "front.damper.file", "line 3"),
    "csv wrong sign": ('[rear.damper]\nfile = "signs.csv"\n', "rear.damper", "wrong sign"),
    "binary csv": ('[front.jounce_bumper]\ngap_m = 0.05\nfile = "binary.csv"\n', "front.jounce_bumper.file",
                   "not a text"),
    "csv and table": ('[front.spring]\nfile = "sheet.csv"\npoints = [[0.1, 100.0], [0.2, 300.0]]\n', "front.spring",
                      "not both"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_element_input_exits_2_naming_the_key(tmp_path, case):
    text, key, words = BAD[case]
    (tmp_path / "sheet.csv").write_text("velocity_m_s,force_n\n0.1,100\n0.5,lots\n")
    (tmp_path / "signs.csv").write_text("-1.0,-900\n-0.1,-100\n0,0\n0.1,-50\n1.0,500\n")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00\x01garbage")
    car = tmp_path / "car.toml"
    car.write_text('base = "baseline"\n' + text)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "ridesim", "dyno", "--vehicle", str(car), "--out", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert key in done.stderr and words in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_damper_csv_is_read_as_a_dyno_sheet_gives_it(tmp_path):
    (tmp_path / "front.csv").write_text("# velocity m/s, force N (+ bump, - rebound)\nvelocity,force\n"
                                        "-1.5,-1580.15\n-0.2,-271.7\n-0.05,-71.5\n0,0\n0.05,71.5\n0.3,257.4\n"
                                        "1.5,772.2\n")
    car = tmp_path / "car.toml"
    car.write_text('base = "baseline"\n[front.damper]\nfile = "front.csv"\n')
    v = load_vehicle(str(car))
    assert v.front.damper.bump == [(0.0, 0.0), (0.05, 71.5), (0.3, 257.4), (1.5, 772.2)]
    assert v.front.damper.rebound == [(0.0, 0.0), (0.05, 71.5), (0.2, 271.7), (1.5, 1580.15)]
    assert v.front.damper.file == "front.csv"
    # the resolved vehicle (summary.json's) validates again without the file
    (tmp_path / "front.csv").unlink()
    assert validate(v.model_dump(mode="json")) == v


def test_stop_and_spring_tables_from_csv(tmp_path):
    (tmp_path / "bumper.csv").write_text("deflection_m,force_n\n0,0\n0.01,400\n0.03,4500\n")
    (tmp_path / "spring.csv").write_text("0.1,2130\n0.2,4500\n0.3,8000\n")
    car = tmp_path / "car.toml"
    car.write_text('base = "baseline"\n[rear.jounce_bumper]\ngap_m = 0.05\nfile = "bumper.csv"\n'
                   '[front.spring]\nfile = "spring.csv"\n')
    v = load_vehicle(str(car))
    assert v.rear.jounce_bumper.points == [(0.0, 0.0), (0.01, 400.0), (0.03, 4500.0)]
    assert v.front.spring.points[0] == (0.0, 0.0) and v.front.spring.points[-1] == (0.3, 8000.0)
    from ridesim.dyno import run_dyno

    assert run_dyno(v)["all_within_tolerance"]
