"""The runner: flat-road statics, bump-course timing and symmetry, objectives, failures, files."""

import csv
import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from conftest import cached_car

from ridesim.io.readers import read_signals
from ridesim.names import CORNERS, POINTS, signal_columns
from ridesim.params import load_vehicle
from ridesim.sim.simulate import SimConfig, simulate
from ridesim.summary import build_summary
from roads import make_course


def read_csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module", params=["baseline", "baseline_dw"])
def vehicle(request):
    """Every runner check runs on each suspension type (MacPherson and double-wishbone fronts)."""
    return load_vehicle(request.param)


def test_flat_road_is_quiet_and_loads_static(vehicle):
    road = make_course("flat", length_m=100)
    res = simulate(vehicle, road, SimConfig(speed_kmh=50, duration_s=3.0), car=cached_car(vehicle.name))
    assert res.ok, res.error
    for p in POINTS:
        assert np.sqrt(np.mean(res.signals[f"{p}_az"] ** 2)) < 0.005
    for c in CORNERS:
        np.testing.assert_allclose(res.signals[f"{c}_tire_fz_n"], res.static_loads_n[c], rtol=0.002)
        assert np.abs(res.signals[f"{c}_susp_defl_m"]).max() < 2e-4
    assert res.placement["speed_error"] < 1e-3


@pytest.fixture(scope="module")
def smooth_bump_run(vehicle):
    road = make_course("bump", iso_class="none")
    cfg = SimConfig(speed_kmh=30)
    return road, cfg, simulate(vehicle, road, cfg, car=cached_car(vehicle.name))


def test_lane_wide_bump_left_equals_right(smooth_bump_run):
    _, _, res = smooth_bump_run
    s = res.signals
    for left, right in (("fl", "fr"), ("rl", "rr")):
        for q in ("road_z_m", "tire_fz_n", "susp_defl_m"):
            scale = max(1.0, np.abs(s[f"{left}_{q}"]).max())
            np.testing.assert_allclose(s[f"{left}_{q}"], s[f"{right}_{q}"], atol=1e-6 * scale)
    assert np.abs(s["body_roll_rad"]).max() < 1e-9


def test_axle_inputs_delayed_by_wheelbase_and_two_hits(smooth_bump_run, vehicle):
    # the cam's effective road is a function of the road alone (a ring map's also of the hub's path)
    road, cfg, _ = smooth_bump_run
    cfg = SimConfig(speed_kmh=30, tyre_model="cam")
    res = simulate(vehicle, road, cfg, car=cached_car(vehicle.name))
    s, fs = res.signals, res.fs_hz
    t_front = s["time_s"][np.argmax(s["fl_road_z_m"])]
    t_rear = s["time_s"][np.argmax(s["rl_road_z_m"])]
    assert t_rear - t_front == pytest.approx(vehicle.wheelbase_m / cfg.speed_mps, abs=1.0 / fs)
    # each point response has a peak after each axle's hit
    for p in ("front_floor", "rear_seat_rail"):
        a = np.abs(s[f"{p}_az"])
        t = s["time_s"]
        first = a[(t > t_front - 0.02) & (t < t_front + 0.12)].max()
        second = a[(t > t_rear - 0.02) & (t < t_rear + 0.12)].max()
        quiet = a[t < t_front - 0.3].max()
        assert first > 10 * quiet and second > 10 * quiet


def test_tyre_loads_return_to_static(smooth_bump_run):
    _, _, res = smooth_bump_run
    t = res.signals["time_s"]
    tail = t > t[-1] - 0.4
    for c in CORNERS:
        mean = res.signals[f"{c}_tire_fz_n"][tail].mean()
        assert mean == pytest.approx(res.static_loads_n[c], rel=0.02)


def test_loop_closure_over_the_bump(smooth_bump_run):
    _, _, res = smooth_bump_run
    m = res.car.model
    d = mujoco.MjData(m)
    worst = 0.0
    for q in res.poses["qpos"]:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        worst = max(worst, np.abs(d.efc_pos[rows]).max())
    assert worst < 5e-4


def test_objectives_finite_positive_on_the_study_course(vehicle):
    road = make_course("bump")
    cfg = SimConfig(speed_kmh=30)
    res = simulate(vehicle, road, cfg, car=cached_car(vehicle.name))
    assert res.ok, res.error
    summary = build_summary(res, vehicle, road, cfg)
    obj = summary["objectives"]
    assert list(obj) == [f"f{i}" for i in range(1, 13)]
    assert all(np.isfinite(v) and v > 0 for v in obj.values()), obj
    assert obj["f1"] == summary["points"]["front_floor"]["delta_rms_local"]
    assert obj["f10"] == summary["axles"]["rear"]["rel_dyn_load_rms"]
    assert set(summary["constraints"]) == {"front_travel", "rear_travel"}
    json.dumps(summary)  # serialisable


def test_divergent_design_fails_cleanly(tmp_path):
    args = ["--set", "unsprung.total_mass_kg=5", "--set", "tyre.vertical_stiffness_n_per_m=2e6",
            "--timestep", "0.004", "--output-rate", "250", "--no-plots", "--out", str(tmp_path)]
    r = subprocess.run([sys.executable, "-m", "ridesim", "run", *args], capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ok"] is False and "unstable" in summary["error"]
    assert summary["objectives"] is None and not (tmp_path / "signals.parquet").exists()


def test_contact_coupling_runs_and_refuses_rough_roads(vehicle):
    road = make_course("bump", iso_class="none", length_m=120, bump_start_m=60)
    res = simulate(vehicle, road, SimConfig(speed_kmh=30, tyre_model="contact", max_airborne_s=2))
    assert res.ok, res.error
    static = res.signals["fl_tire_fz_n"][:200].mean()
    assert static == pytest.approx(res.static_loads_n["fl"], rel=0.02)  # calibrated stiffness
    from ridesim.errors import InputError

    with pytest.raises(InputError, match="smooth roads"):
        simulate(vehicle, make_course("bump"), SimConfig(tyre_model="contact"))


def test_sweep_writes_the_contract(tmp_path_factory, tmp_path):
    import shutil

    from helpers.report_folders import COMMANDS, result_folder

    # the session's sweep (30 and 40 km/h on 2 processes), copied: the re-run below changes it
    out = tmp_path / "sw"
    shutil.copytree(result_folder(tmp_path_factory, "sweep"), out)
    cmd = [sys.executable, "-m", "ridesim", *COMMANDS["sweep"][0], "--out", str(out)]
    assert COMMANDS["sweep"][0] == ("sweep", "--speeds", "30,40", "--jobs", "2")
    rows = read_csv(out / "sweep.csv")
    assert [float(r["speed_kmh"]) for r in rows] == [30.0, 40.0]
    assert all(f"f{i}" in rows[0] for i in range(1, 13))
    for row in rows:
        folder = out / row["folder"]
        for name in ("signals.parquet", "summary.json", "model.xml", "plots/accelerations.png",
                     "plots/running_rms.png", "plots/psd.png"):
            assert (folder / name).exists(), name
        sig = read_signals(folder / "signals.parquet")
        assert list(sig) == signal_columns()
    for name in ("overlay_floor.png", "overlay_seat_rail.png", "overlay_wheels.png", "objectives.png"):
        assert (out / "plots" / name).exists()
    # an interrupted sweep re-run reuses finished speeds: delete one, keep the other
    (out / rows[1]["folder"] / "summary.json").unlink()
    stamp = (out / rows[0]["folder"] / "signals.parquet").stat().st_mtime_ns
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (out / rows[0]["folder"] / "signals.parquet").stat().st_mtime_ns == stamp
    assert (out / rows[1]["folder"] / "summary.json").exists()


def test_vary_sweep(tmp_path):
    out = tmp_path / "vary"
    r = subprocess.run([sys.executable, "-m", "ridesim", "sweep", "--vary", "rear_spring=0.5,2",
                        "--jobs", "1", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = read_csv(out / "sweep.csv")
    assert [float(r["rear_spring"]) for r in rows] == [0.5, 2.0]
    soft, stiff = (json.loads((out / r["folder"] / "summary.json").read_text()) for r in rows)
    assert soft["vehicle"]["rear"]["spring_rate_n_per_m"] == pytest.approx(22730 * 0.5)
    assert stiff["vehicle"]["rear"]["spring_rate_n_per_m"] == pytest.approx(22730 * 2)


def test_sweep_units_are_checked_before_any_work(tmp_path):
    bad = subprocess.run([sys.executable, "-m", "ridesim", "sweep", "--units", "furlong", "--out", str(tmp_path / "b")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "m/s2, g" in bad.stderr and not (tmp_path / "b").exists()


@pytest.mark.slow  # two runs and some 50 plots: 25 s
def test_sweep_plots_in_g_with_every_metric_on_request(tmp_path):
    out = tmp_path / "sw"
    r = subprocess.run([sys.executable, "-m", "ridesim", "sweep", "--speeds", "30,60", "--units", "g",
                        "--all-metrics", "--jobs", "2", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / "plots" / "objectives.png").stat().st_size > 50_000
    metrics = list((out / "plots" / "metrics").glob("*.png"))
    assert len(metrics) > 40  # one readable plot per metric of sweep.csv, not a mosaic
    assert not (out / "plots" / "metrics.png").exists()


def test_lift_off_is_an_event_and_the_contact_model_xml_reproduces_its_run():
    """The contact car jumps the study's smooth bump (a rear wheel in the air for ~0.27 s): the run
    completes and records the lift-off per wheel; the run's model.xml (its scene, with the
    calibrated contact stiffness written into it) gives the same rollout bit for bit."""
    import mujoco
    from mujoco import rollout

    from ridesim.sim.scene import run_scene
    from ridesim.sim.simulate import prepare_run

    vehicle = load_vehicle("baseline")
    road, cfg = make_course("bump", iso_class="none"), SimConfig(speed_kmh=30, tyre_model="contact")
    res = simulate(vehicle, road, cfg)
    assert res.ok, res.error
    flying = {c: v for c, v in res.lift_off.items() if v["total_s"] > 0}
    assert flying and max(v["longest_s"] for v in flying.values()) > 0.1
    assert all(0.0 < v["max_gap_m"] < 0.2 for v in flying.values())  # the unloaded tyre above the road
    assert all(v == {"longest_s": 0.0, "total_s": 0.0, "max_gap_m": 0.0}
               for c, v in res.lift_off.items() if c not in flying)
    setup = prepare_run(vehicle, road, cfg)
    written = mujoco.MjModel.from_xml_string(run_scene(res, vehicle, road, cfg))
    runs = []
    for m in (setup.prep.car.model, written):
        d = mujoco.MjData(m)
        _, sensordata = rollout.rollout(m, d, setup.state0[None], setup.prep.control[None],
                                        control_spec=setup.prep.control_spec)
        runs.append(sensordata)
    assert np.array_equal(runs[0], runs[1])
