"""The 7-DOF linear model: analytic limits, PSD vs time domain, and the MuJoCo car."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import cached_car
from helpers.modes import multibody_modes

from ridesim import comfort
from ridesim.linear import (
    LinearCar,
    batch_rms,
    frf,
    matrices,
    modes,
    random_road_rms,
    solve_dissipative,
    time_response,
)
from ridesim.names import CORNERS, POINTS
from ridesim.sim.simulate import SimConfig, simulate
from ridesim.tyre.enveloping import enveloped_inputs
from roads import make_course
from roads.iso8608 import two_track_profile
from roads.obstacles import obstacle


@pytest.fixture(scope="module")
def lin():
    return LinearCar.from_car(cached_car())


def quarter_car_as_full(ms, mu, ks, cs, kt, ct) -> LinearCar:
    """Four identical corners, CoG in the middle: heave under in-phase input = quarter car."""
    z = np.zeros(4)
    return LinearCar(ms=4 * ms, ixx=100.0, iyy=100.0, mu=np.full(4, mu), m_extra=z, m_couple=z,
                     k_spring=np.full(4, ks), k_geom=z, cs=np.full(4, cs), kt=np.full(4, kt),
                     ct=np.full(4, ct), k_arb=(0.0, 0.0), x=np.array([1.0, 1, -1, -1]),
                     y=np.array([0.75, -0.75, 0.75, -0.75]),
                     points={p: (0.0, 0.0) for p in POINTS}, wheelbase_m=2.0,
                     static_load_n=np.full(4, (ms + mu) * 9.81))


def test_quarter_car_limit_matches_closed_form():
    ms, mu, ks, cs, kt, ct = 300.0, 40.0, 2.0e4, 1.5e3, 2.0e5, 100.0
    p = quarter_car_as_full(ms, mu, ks, cs, kt, ct)
    f = np.geomspace(0.3, 30, 50)
    h = frf(p, f)[:, 0, :].sum(axis=1)  # body acceleration, all wheels in phase
    w = 2 * np.pi * f
    zs, zt = ks + 1j * w * cs, kt + 1j * w * ct
    # closed form: (-w^2 ms + zs) xs = zs xu ; (-w^2 mu + zs + zt) xu = zs xs + zt q
    xs = zs * zt / ((-(w**2) * ms + zs) * (-(w**2) * mu + zs + zt) - zs**2)
    np.testing.assert_allclose(h, -(w**2) * xs, rtol=1e-9)


def test_golden_car_resonances():
    # IRI reference quarter car (docs/notes.md#typical-checks), per unit sprung mass
    p = quarter_car_as_full(1.0, 0.15, 63.3, 6.0, 653.0, 0.0)
    found = modes(p)
    names = {n: f for n, f, _ in found}
    # the 2-DOF quarter car's poles, written out directly: |s| / 2 pi
    m = np.diag([1.0, 0.15])
    k = np.array([[63.3, -63.3], [-63.3, 63.3 + 653.0]])
    c = np.array([[6.0, -6.0], [-6.0, 6.0]])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    s = np.linalg.eigvals(a)
    w = np.sort(np.abs(s[s.imag > 0])) / (2 * np.pi)
    assert names["heave"] == pytest.approx(w[0], rel=0.01)
    # the in-phase wheel-hop mode of the four identical corners
    hops = [f for n, f, _ in found if n.endswith("_hop")]
    assert min(abs(f / w[1] - 1) for f in hops) < 0.01
    assert 1.1 < w[0] < 1.3 and 10.0 < w[1] < 12.0  # the known ~1.2 Hz and ~11 Hz


def test_psd_route_equals_time_domain_on_a_long_road(lin):
    speed, dt = 50 / 3.6, 0.001
    x, zl, zr = two_track_profile(3000.0, 0.01, "C", 3, float(lin.y[0] - lin.y[1]))
    t = np.arange(0.0, (3000.0 - 10.0) / speed, dt)
    s = speed * t
    front = [np.interp(s + lin.wheelbase_m, x, z) for z in (zl, zr)]
    rear = [np.interp(s, x, z) for z in (zl, zr)]
    road = np.vstack(front + rear)
    y = time_response(lin, dt, road, np.gradient(road, dt, axis=1))
    psd = random_road_rms(lin, "C", 50.0)
    skip = 5000
    for name in ("front_floor_az", "rear_seat_rail_az", "fl_tire_dyn_n", "rr_tire_dyn_n",
                 "fl_susp_defl_m", "rl_susp_defl_m"):
        assert np.std(y[name][skip:]) == pytest.approx(psd[name], rel=0.05), name
    wk = comfort.weight(y["front_floor_az"], 1 / dt)[skip:]
    assert comfort.rms(wk) == pytest.approx(psd["front_floor_az_wk"], rel=0.05)


def test_batch_equals_full_model(lin):
    rng = np.random.default_rng(2)
    factors = rng.uniform(0.5, 2.0, (6, 4))
    out = batch_rms(lin, factors, "C", 50.0)
    names = ("front_spring", "rear_spring", "front_damper", "rear_damper")
    for i, row in enumerate(factors):
        full = random_road_rms(lin.scaled(dict(zip(names, row))), "C", 50.0)
        for p in POINTS:
            assert out[f"{p}_az_wk"][i] == pytest.approx(full[f"{p}_az_wk"], rel=0.01)
        assert out["front_rel_dyn_load"][i] == pytest.approx(full["fl_rel_dyn_load"], rel=0.01)
        assert out["rear_rel_dyn_load"][i] == pytest.approx(full["rr_rel_dyn_load"], rel=0.01)
        assert out["front_susp_defl_m"][i] == pytest.approx(full["fr_susp_defl_m"], rel=0.01)
        assert out["rear_susp_defl_m"][i] == pytest.approx(full["rl_susp_defl_m"], rel=0.01)


def test_solver_and_mass_conservation(lin):
    rng = np.random.default_rng(0)
    m, c, k, _, _ = matrices(lin)
    a = np.stack([k - w * w * m + 1j * w * c for w in rng.uniform(1, 200, 20)])
    b = rng.normal(size=(20, 7)) + 0j
    np.testing.assert_allclose(solve_dissipative(a, b), np.linalg.solve(a, b[..., None])[..., 0],
                               rtol=1e-9, atol=1e-12)
    e = np.array([1.0, 0, 0, 1, 1, 1, 1])
    assert e @ m @ e == pytest.approx(float(sum(cached_car().model.body_mass)), rel=1e-9)


@pytest.mark.parametrize("preset", ["baseline", "compact", "baseline_dw"])
def test_natural_frequencies_match_mujoco(preset):
    car = cached_car(preset)
    lin_modes = {n: f for n, f, _ in modes(LinearCar.from_car(car))}
    mj = {mo.name: mo.frequency_hz for mo in multibody_modes(car)}
    print(preset, {n: (round(lin_modes[n], 3), round(mj[n], 3)) for n in lin_modes})
    # docs/validation.md: body modes within 1.9 %, hop and tramp within 1.1 %
    for name in ("heave", "pitch", "roll"):
        assert lin_modes[name] == pytest.approx(mj[name], rel=0.025)
    for name in ("front_axle_hop", "front_axle_tramp", "rear_axle_hop", "rear_axle_tramp"):
        assert lin_modes[name] == pytest.approx(mj[name], rel=0.02)


@pytest.mark.parametrize("case, speed", [("half_sine_10mm", 30.0), ("class_B", 50.0)])
def test_small_inputs_match_mujoco(lin, case, speed):
    car = cached_car()
    if case == "class_B":
        road = make_course("random", iso_class="B", length_m=400)
    else:
        # 0.5 m long, test_screen's linear case: one ring map of the tyre on it for the session
        road = make_course("bump", iso_class="none", bump=obstacle("half_sine", height_m=0.01, base_m=0.5))
    cfg = SimConfig(speed_kmh=speed, start="static", lead_s=1.0)  # the linear response below starts at rest
    res = simulate(car.vehicle, road, cfg, car=car)
    assert res.ok, res.error
    t = np.arange(res.steps) * cfg.timestep_s
    inputs = enveloped_inputs(car.vehicle, road, cfg.speed_mps, t, res.placement["front_axle_start_m"])
    heights = np.vstack([inputs[c][0] for c in CORNERS]) - res.placement["road_offset_m"]
    rates = np.vstack([inputs[c][1] for c in CORNERS])
    y = time_response(lin, cfg.timestep_s, heights, rates)
    i0 = int(round(cfg.lead_s / cfg.timestep_s))
    for p in POINTS:
        mujoco_rms = comfort.rms(res.signals[f"{p}_az_wk"])
        linear_rms = comfort.rms(comfort.weight(y[f"{p}_az"], cfg.output_rate_hz)[i0:])
        assert linear_rms == pytest.approx(mujoco_rms, rel=0.05), p  # docs/validation.md: 0.965-0.997


def test_linear_cli_json():
    r = subprocess.run([sys.executable, "-m", "ridesim", "linear", "--json", "--iso-class", "B"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    f = out["natural_frequencies_hz"]
    assert len(f) == 7 and f == sorted(f) and len(out["mode_names"]) == 7
    assert out["rms"]["front_floor_az_wk"] > 0
    r = subprocess.run([sys.executable, "-m", "ridesim", "linear", "--speed", "500"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "speed" in r.stderr
