"""The tyre-road couplings (tyre issue): every model stands on its static loads, agrees with the
others on a long smooth wave, bottoms on the rim, and bad tyre input is refused."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import ridesim
from ridesim.errors import InputError
from ridesim.model.build import build_car, flat_road_ctrl
from ridesim.names import CORNERS, HUB, POINTS, ROAD, TYRE, TYRE_FZ, corner_part
from ridesim.tyre import ALIASES, DEFAULT
from ridesim.tyre import NAMED as COUPLINGS
from ridesim.tyre.elements import segments
from ridesim.tyre.structures import spring_load

ROAD_FOLLOWING = [name for name in COUPLINGS if name != "contact"]


@pytest.fixture(scope="module")
def vehicle():
    return ridesim.load_vehicle("baseline")


@pytest.mark.parametrize("model", ROAD_FOLLOWING)
def test_flat_road_static_loads(vehicle, model):
    road = ridesim.build_road("flat", length_m=100.0)
    res = ridesim.simulate(vehicle, road, 50.0, tyre_model=model, duration_s=2.0)
    assert res.ok, res.error
    for c in CORNERS:
        np.testing.assert_allclose(res.signals[f"{c}_tire_fz_n"], res.static_loads_n[c], rtol=0.002)


def test_law_segments_interpolate_the_law_and_keep_the_static_load(vehicle):
    t = vehicle.tyre
    statics = [vehicle.static_tyre_deflection_m(a) for a in ("front", "rear")]
    segs = segments(t, statics)
    d = np.linspace(0.0, t.bottoming_depth_m, 500)
    pieces = sum(s.stiffness_n_per_m * np.maximum(d - s.offset_m, 0.0) for s in segs)
    law = t.model_copy(update={"rim_radius_m": None}).force_n(d)
    assert np.max(np.abs(pieces - law)) < 15.0  # N, between the 8 mm nodes
    for axle, delta in zip(("front", "rear"), statics):
        exact = sum(s.stiffness_n_per_m * max(delta - s.offset_m, 0.0) for s in segs)
        assert exact == pytest.approx(vehicle.static_corner_load_n(axle), rel=1e-9)
    linear = t.model_copy(update={"quadratic_stiffness_coeff": 0.0})
    one = [(s.offset_m, s.stiffness_n_per_m) for s in segments(linear, statics)]
    assert one == [(0.0, t.vertical_stiffness_n_per_m)]


def test_tendon_tyre_elements_are_the_law_in_mujoco(vehicle):
    """The tendon tyre's actuator plus its tendon spring give the MF law (bottoming included) at
    every deflection, zero off the road; and MuJoCo's spring force is the one the tyre load
    reports (its polynomial stiffness's sign convention is pinned here)."""
    car = build_car(vehicle)
    m, d = car.model, mujoco.MjData(car.model)
    d.qpos[:] = car.qpos_eq
    d.ctrl[:] = flat_road_ctrl(m, vehicle)
    tendon = m.tendon(corner_part("fl", TYRE)).id
    road = m.body_mocapid[m.body(corner_part("fl", ROAD)).id]
    mujoco.mj_forward(m, d)
    free = m.tendon_lengthspring[tendon, 0]  # the spring's free length is the actuator's (flat road)
    assert d.ctrl[m.actuator(corner_part("fl", TYRE)).id] == pytest.approx(free, abs=1e-12)
    for deflection in (-0.01, 0.0, 0.004, 0.0165, 0.05, 0.12):  # off the road .. on the rim
        for _ in range(3):  # raise the road point until the tendon has that deflection (it is near vertical)
            d.mocap_pos[road, 2] += d.ten_length[tendon] - (free - deflection)
            mujoco.mj_forward(m, d)
        total = d.sensordata[m.sensor(corner_part("fl", TYRE_FZ)).adr[0]] + spring_load(m, d.sensordata, "fl")
        assert total == pytest.approx(float(vehicle.tyre.force_n(deflection)), rel=1e-6, abs=1e-6)
        # MuJoCo's own passive force on the tendon (the spring's generalised force on the tyre's path)
        passive = d.qfrc_passive.copy()
        saved = m.tendon_stiffnesspoly[tendon].copy()
        m.tendon_stiffnesspoly[tendon] = 0.0
        mujoco.mj_forward(m, d)
        m.tendon_stiffnesspoly[tendon] = saved
        jac = np.zeros(m.nv)  # the tendon's Jacobian row (stored sparse)
        adr, nnz = m.ten_J_rowadr[tendon], m.ten_J_rownnz[tendon]
        jac[m.ten_J_colind[adr : adr + nnz]] = d.ten_J[adr : adr + nnz]
        spring = float((passive - d.qfrc_passive) @ jac / (jac @ jac))
        assert spring == pytest.approx(float(spring_load(m, d.sensordata, "fl")), rel=1e-9, abs=1e-9)
    assert m.nu == 1 + 4 * 2  # drive, and per corner the linear element and bottoming


@pytest.fixture(scope="module")
def long_wave_rms(vehicle):
    """The point accelerations' RMS on a 10 m, 20 mm half-sine wave, per tyre model (run once each)."""
    road = ridesim.build_road("bump", iso_class="none", bump_shape="half_sine", bump_base_m=10.0,
                              bump_height_m=0.02)
    rms = {}

    def of(model):
        if model not in rms:
            res = ridesim.simulate(vehicle, road, 40.0, tyre_model=model)
            assert res.ok, res.error
            rms[model] = {p: float(np.sqrt(np.mean(res.signals[f"{p}_az"] ** 2))) for p in POINTS}
        return rms[model]

    return of


# the ring map of a 10 m wave and the rig's roll over it cost minutes: those models run with -m slow
# (by default test_tyre_rig's long wave checks the ring's effective road is the road on a long wave)
WAVE_SLOW = ("rig", "ringmap", "ringmap1")


@pytest.mark.parametrize("model", [pytest.param(m, marks=pytest.mark.slow) if m in WAVE_SLOW else m
                                   for m in ROAD_FOLLOWING if m != "point"])
def test_long_smooth_wave_same_response_in_every_road_following_model(long_wave_rms, model):
    """A 10 m, 20 mm wave is far longer than the contact patch: every model must feel the road
    itself, so the point accelerations agree within 3 % (of the point follower's)."""
    values, reference = long_wave_rms(model), long_wave_rms("point")
    print(model, {p: round(v, 4) for p, v in values.items()})
    for p in POINTS:
        assert values[p] == pytest.approx(reference[p], rel=0.03), (model, p)


@pytest.mark.parametrize("model", ROAD_FOLLOWING)
def test_bottoming_on_a_100mm_cleat(vehicle, model):
    road = ridesim.build_road("bump", iso_class="none", bump_shape="cleat", bump_height_m=0.10, bump_base_m=0.1)
    res = ridesim.simulate(vehicle, road, 30.0, tyre_model=model, max_airborne_s=5.0)
    if not res.ok:  # a clean failure with its reason is allowed
        assert res.error and not res.signals
        return
    m = res.car.model
    d = mujoco.MjData(m)
    r0 = vehicle.tyre.unloaded_radius_m
    worst = 0.0
    for time_s, q in zip(res.poses["time_s"], res.poses["qpos"]):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for c in CORNERS:
            hub = d.site_xpos[m.site(corner_part(c, HUB)).id][2]
            road_z = np.interp(time_s, res.signals["time_s"], res.signals[f"{c}_road_z_m"])
            worst = max(worst, r0 - (hub - road_z + res.placement["road_offset_m"]))
    depth = vehicle.tyre.bottoming_depth_m
    print(f"{model}: largest tyre deflection {1000 * worst:.1f} mm, bottoming at {1000 * depth:.0f} mm")
    assert worst <= vehicle.tyre.bottoming_depth_m + 0.005


def test_follower_is_an_alias_of_the_default(vehicle):
    assert ALIASES["follower"] == DEFAULT
    road = ridesim.build_road("bump")
    a = ridesim.simulate(vehicle, road, 30.0, tyre_model="follower")
    b = ridesim.simulate(vehicle, road, 30.0, tyre_model=DEFAULT)
    np.testing.assert_array_equal(a.signals["rear_seat_rail_az_wk"], b.signals["rear_seat_rail_az_wk"])
    summary = ridesim.summarise(a, vehicle, road, 30.0, tyre_model="follower")
    assert summary["sim"]["tire_model"] == DEFAULT


def test_ring_belt_mode_where_such_tyres_have_it(vehicle):
    from ridesim.tyre.elements import belt_stiffness_n_per_m

    t = vehicle.tyre
    c_bz = belt_stiffness_n_per_m(t)
    free = np.sqrt(c_bz / t.belt_mass_kg) / (2 * np.pi)
    c_res = 1.0 / (1.0 / t.stiffness_n_per_m(vehicle.static_tyre_deflection_m("front")) - 1.0 / c_bz)
    on_road = np.sqrt((c_bz + c_res) / t.belt_mass_kg) / (2 * np.pi)
    print(f"belt mode: {free:.1f} Hz on a fixed rim, {on_road:.1f} Hz on the road")
    assert free == pytest.approx(t.belt_frequency_hz, rel=1e-9)
    assert 60.0 < on_road < 100.0


def cli(*args):
    return subprocess.run([sys.executable, "-m", "ridesim", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args, words", [
    (["--tyre-model", "magic"], "allowed point, envelope, cam, ring, rig, ringmap, ringmap1, contact, follower"),
    (["--set", "tyre.cam_exponent=0.5"], "tyre.cam_exponent"),
    (["--set", "tyre.tandem_base_ratio=3"], "tyre.tandem_base_ratio"),
    (["--set", "tyre.belt_frequency_hz=5"], "tyre.belt_frequency_hz"),
    (["--set", "tyre.belt_mass_kg=0"], "tyre.belt_mass_kg"),
    (["--tyre-model", "ring", "--set", "tyre.belt_frequency_hz=25"], "must be stiffer than the tyre"),
    (["--tyre-model", "contact"], "smooth roads only"),
    (["--set", "tyre.bottom_stiffness_n_per_m=-1"], "tyre.bottom_stiffness_n_per_m"),
    (["--set", "tyre.rim_radius_m=0.31"], "rim_radius_m"),
    (["--set", "tyre.quadratic_stiffness_coeff=80"], "quadratic_stiffness_coeff"),
])
def test_bad_tyre_input_exit_2(tmp_path, args, words):
    r = cli("run", *args, "--no-plots", "--out", str(tmp_path / "x"))
    assert r.returncode == 2, r.stderr[-500:]
    assert words in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()


def test_a_car_built_for_another_coupling_is_refused(vehicle):
    from ridesim.sim.config import SimConfig
    from ridesim.sim.simulate import simulate

    car = ridesim.build_car(vehicle)  # road-following tyres from the hub
    road = ridesim.build_road("bump")
    smooth = ridesim.build_road("bump", iso_class="none")
    for model, rd in (("ring", road), ("contact", smooth)):
        with pytest.raises(InputError, match="car"):
            simulate(vehicle, rd, SimConfig(tyre_model=model), car=car)
    assert simulate(vehicle, road, SimConfig(tyre_model="point"), car=car).ok


def test_tyre_rig_command_compares_every_model(tmp_path):
    import json

    r = cli("tyre-rig", "--out", str(tmp_path / "rig"))
    assert r.returncode == 0, r.stderr[-1500:]
    result = json.loads((tmp_path / "rig" / "comparison.json").read_text())
    for axle in ("front", "rear"):
        assert all(result["rig_checks"][axle].values()), result["rig_checks"][axle]
        bump = result["comparison"][axle]["cleat_60mm"]
        assert set(bump) == {"point", "envelope", "cam", "rig"}
        # the point follower keeps the bump's own area; the rig swallows part of its height
        assert bump["point"]["area_m2"] == pytest.approx(0.0375 * 0.1, rel=0.02)
        assert bump["rig"]["peak_effective_height_m"] < 0.06
    assert (tmp_path / "rig" / "plots" / "models_vs_rig.png").stat().st_size > 20_000
    assert (tmp_path / "rig" / "front" / "cleat_60mm.csv").exists()


@pytest.mark.parametrize("preset", ["baseline", "baseline_dw", "compact"])
def test_tendon_spring_keeps_every_objective_within_0p1_percent_of_the_segment_law(preset):
    """Issue 14 replaced the tendon tyre's 20 chord segments per corner (within 10 N of the law)
    by the exact law (one actuator and the tendon's quadratic spring): every objective of 20
    designs per preset stays within 0.1 % of the segment law's (tests/data, computed on main
    13887a1). A later change of the physics that moves them is a new reference, not a fix here."""
    from dataclasses import replace

    from ridesim.optimize import OptimisationSpec
    from ridesim.sim.simulate import simulate
    from ridesim.summary import build_summary

    ref = json.loads((Path(__file__).parent / "data" / "objectives_segment_tyre.json").read_text())
    spec = OptimisationSpec(ridesim.load_vehicle(preset))
    road = spec.road.build()
    cfg = replace(spec.config, tyre_model="cam")  # the model the reference was computed with
    worst = 0.0
    for design in ref["designs"][preset]:
        v = spec.vehicle_for(design["x"])
        res = simulate(v, road, cfg)
        assert res.ok, res.error
        objectives = build_summary(res, v, road, cfg)["objectives"]
        got = np.array([objectives[o] for o in ref["objectives"]])
        worst = max(worst, float(np.max(np.abs(got / np.array(design["f"]) - 1.0))))
    assert worst < 1e-3, f"largest relative change {100 * worst:.3f} %"


def test_tyre_pairs_by_name_and_by_parts(tmp_path):
    """A named model is a (structure, enveloping) pair; any pair that makes sense runs under the
    name ``STRUCTURE/ENVELOPING`` (a named pair is always called by its name); a senseless pair or
    an unknown name is exit 2 naming what is allowed, before anything is written."""
    from typer.testing import CliRunner

    from ridesim.cli import app
    from ridesim.tyre import NAMED, choose, tyre_model

    for name, (structure, enveloping) in NAMED.items():
        assert choose(None, structure, enveloping) == name
        model = tyre_model(name)
        assert (model.structure.name, model.enveloping.name) == (structure, enveloping)
    assert choose("cam", "ring", None) == "ring" and choose("ring", None, "point") == "ring/point"
    runner = CliRunner()
    for args, allowed in ((["--tyre-structure", "disc", "--enveloping", "cam"], "takes enveloping contact"),
                          (["--tyre-structure", "tendon", "--enveloping", "contact"], "takes enveloping point"),
                          (["--tyre-model", "bogus"], "tendon, ring, disc"),
                          (["--enveloping", "wobbly"], "point, envelope, cam, rig, ringmap, ringmap1, contact")):
        result = runner.invoke(app, ["run", *args, "--out", str(tmp_path / "x")])
        assert result.exit_code == 2 and allowed in result.output, (args, result.output)
        assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not (tmp_path / "x").exists()
    ok = runner.invoke(app, ["run", "--tyre-structure", "ring", "--enveloping", "point", "--course", "flat",
                             "--length", "40", "--no-plots", "--no-report", "--out", str(tmp_path / "y")])
    assert ok.exit_code == 0, ok.output
    assert json.loads((tmp_path / "y" / "summary.json").read_text())["sim"]["tire_model"] == "ring/point"
