"""Hardening: property-based input checks, edge cases, reproducibility, faults and locking."""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.kill import stored_evaluations
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from ridesim.cli import app
from ridesim.errors import InputError, RunFailed
from ridesim.io.readers import read_signals
from ridesim.model.build import build_car
from ridesim.params import load_vehicle
from ridesim.sim.simulate import SimConfig, simulate
from roads import make_course
from roads.errors import RoadError
from roads.iso8608 import band_std_m

WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10, max_value=10),
    st.floats(min_value=1e-3, max_value=1e6),
    st.integers(-5, 10**7),
    st.sampled_from(["", "abc", "1e400", "nan", "[1, 2]", "true"]),
)
FIELDS = ["body.sprung_mass_kg", "body.cog_height_m", "body.cog_to_rear_axle_m", "unsprung.total_mass_kg",
          "unsprung.front_axle_share", "tyre.vertical_stiffness_n_per_m", "tyre.unloaded_radius_m",
          "tyre.vertical_damping_n_s_per_m", "front.spring_rate_n_per_m", "rear.damper_n_s_per_m",
          "front.limit_travel_m", "rear.twist_beam_torsion_n_m_per_rad", "front.track_m"]
def examples(n: int):
    """Reproducible property tests (derandomised), no per-example deadline (a build takes 0.2 s)."""
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _as_toml(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, float) and not np.isfinite(value):
        return {True: "inf", False: "-inf"}.get(value > 0, "nan") if not np.isnan(value) else "nan"
    return repr(value)


@examples(30)
@given(field=st.sampled_from(FIELDS), value=WILD)
def test_vehicle_inputs_are_refused_clearly_or_give_a_sane_car(field, value):
    try:
        vehicle = load_vehicle("baseline", [f"{field}={_as_toml(value)}"])
    except InputError as exc:
        assert field in str(exc) or field.split(".")[-1] in str(exc)
        return
    try:
        car = build_car(vehicle)
    except (InputError, RunFailed):
        return  # refused with a message (impossible linkage, diverging equilibrium)
    loads = car.static_loads_n
    assert all(np.isfinite(v) and v > 0 for v in loads.values())
    assert sum(loads.values()) == pytest.approx(float(sum(car.model.body_mass)) * 9.81, rel=1e-3)
    assert abs(car.info["ride_height_error_m"]) < 0.01


@examples(60)
@given(course=st.sampled_from(["bump", "random", "flat", "oval"]),
       iso_class=st.one_of(st.none(), st.sampled_from(["A", "c", "H", "none", "Z", ""])),
       length=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.floats(1, 400)),
       seed=st.one_of(st.integers(-3, 2**64), st.floats()),
       dx=st.one_of(st.none(), st.floats(allow_nan=True), st.floats(0.0005, 0.05)))
def test_road_inputs_are_refused_clearly_or_give_a_sane_road(course, iso_class, length, seed, dx):
    try:
        road = make_course(course, iso_class=iso_class, length_m=length, seed=seed, dx_m=dx)
    except RoadError as exc:
        assert str(exc)
        return
    assert np.isfinite(road.z_m).all() and road.z_m.shape == (road.y_m.size, road.x_m.size)
    # sane heights: within 6 standard deviations of the class's band (class H: 0.49 m, so a
    # 250 m class H road reaches 1.4-2 m) plus the obstacle
    cls = road.meta["iso_class"]
    rough = 6.0 * band_std_m(cls) if cls else 0.0
    obstacle = abs(road.meta["bump"]["height_m"]) if road.meta["bump"] else 0.0
    assert np.abs(road.z_m).max() < rough + obstacle + 1e-9


RUNNER = CliRunner()


@examples(25)
@given(speed=WILD, timestep=st.one_of(WILD, st.just(0.0005)), rate=st.one_of(WILD, st.just(2000)),
       scale=st.one_of(st.just("front_spring=1"), st.text(max_size=12), WILD.map(lambda v: f"rear_damper={v}")))
def test_run_command_lines_exit_0_1_or_2_without_traceback(tmp_path_factory, speed, timestep, rate, scale):
    out = tmp_path_factory.mktemp("cli")
    args = ["run", "--no-plots", "--course", "flat", "--length", "40", "--speed", str(speed), "--timestep",
            str(timestep), "--output-rate", str(rate), "--scale", str(scale), "--out", str(out / "r")]
    result = RUNNER.invoke(app, args)
    assert result.exit_code in (0, 1, 2), result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    if result.exit_code == 2:
        assert not (out / "r" / "summary.json").exists()  # refused before anything is written
    if result.exit_code == 0:
        summary = json.loads((out / "r" / "summary.json").read_text())
        assert summary["ok"] and all(np.isfinite(p["rms"]) for p in summary["points"].values())


@examples(25)
@given(args=st.lists(st.sampled_from(["--iso-class", "--length", "--seed", "--bump", "--bump-height",
                                      "--bump-base", "--dx", "--course", "x", "-1", "nan", "0.3", "1e9",
                                      "cleat", "pothole", "B"]), max_size=6))
def test_road_command_lines_exit_0_or_2(tmp_path_factory, args):
    out = tmp_path_factory.mktemp("road")
    result = RUNNER.invoke(app, ["road", *args, "--length", "20", "--out", str(out)])
    assert result.exit_code in (0, 2), result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)


# the cases on the study's bump share the default tyre's ring map; a new tyre or obstacle needs its own
# (40-80 s): soft_tyres and cleat_150mm run with -m slow (test_tyre_models' 100 mm cleat still runs or
# fails cleanly on every tyre model by default)
@pytest.mark.parametrize("case", ["all_soft", "all_stiff", pytest.param("soft_tyres", marks=pytest.mark.slow),
                                  "speed_120", pytest.param("cleat_150mm", marks=pytest.mark.slow)])
def test_extreme_but_legal_designs_run_or_fail_cleanly(case):
    factors = {"all_soft": 0.5, "all_stiff": 2.0}.get(case)
    scale = {n: factors for n in ("front_spring", "rear_spring", "front_damper", "rear_damper")} if factors else {}
    # a 20 kN/m tyre cannot have the MF quadratic term of 15.4 (the law needs Cz >= 100 kN/m): linear
    soft = ["tyre.vertical_stiffness_n_per_m=20000", "tyre.quadratic_stiffness_coeff=0"]
    overrides = soft if case == "soft_tyres" else []
    vehicle = load_vehicle("baseline", overrides, scale)
    from roads.obstacles import obstacle

    bump = obstacle("cleat", height_m=0.15, base_m=0.2) if case == "cleat_150mm" else None
    road = make_course("bump", bump=bump)
    cfg = SimConfig(speed_kmh=120.0 if case == "speed_120" else 30.0, max_wall_s=60.0)
    from ridesim.tyre.ringmap import obstacle_map

    obstacle_map(vehicle, road.obstacle())  # the default tyre's map: once per tyre and obstacle, then cached
    t0 = time.perf_counter()
    res = simulate(vehicle, road, cfg)
    assert time.perf_counter() - t0 < 60
    from ridesim.summary import build_summary

    summary = build_summary(res, vehicle, road, cfg)
    if res.ok:
        assert all(np.isfinite(v).all() for v in res.signals.values())
        assert all(np.isfinite(v) for v in summary["objectives"].values())
    else:  # a failed run reports why, never numbers
        assert res.error and summary["error"] == res.error
        assert summary["points"] is None and summary["objectives"] is None
    print(case, res.ok, res.error)


def test_wall_time_limit_stops_a_run():
    res = simulate(load_vehicle("baseline"), make_course("bump"), SimConfig(max_wall_s=0.01))
    assert not res.ok and "wall-time limit" in res.error


def _ridesim(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ridesim", *args], capture_output=True, text=True, **kw)


def test_reproducible_runs_and_rerun_from_summary(tmp_path):
    for name in ("a", "b"):
        r = _ridesim("run", "--no-plots", "--scale", "rear_damper=1.7", "--out", str(tmp_path / name))
        assert r.returncode == 0, r.stderr
    r = _ridesim("run", "--no-plots", "--from", str(tmp_path / "a" / "summary.json"), "--out", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    ref = read_signals(tmp_path / "a" / "signals.parquet")
    summaries = [json.loads((tmp_path / n / "summary.json").read_text()) for n in "abc"]
    for n, s in zip("abc", summaries):
        sig = read_signals(tmp_path / n / "signals.parquet")
        assert all(np.array_equal(sig[k], ref[k]) for k in ref), n
        assert s["objectives"] == summaries[0]["objectives"] and s["points"] == summaries[0]["points"]
        assert s["versions"]["mujoco"] and s["sim"]["config"] == summaries[0]["sim"]["config"]


def test_serial_and_parallel_sweeps_are_identical(tmp_path_factory, tmp_path):
    from helpers.report_folders import COMMANDS, result_folder

    parallel = result_folder(tmp_path_factory, "sweep")  # the session's sweep: 30 and 40 km/h on 2 processes
    assert COMMANDS["sweep"][0][-2:] == ("--jobs", "2")
    r = _ridesim("sweep", "--speeds", "30,40", "--jobs", "1", "--out", str(tmp_path / "1"))
    assert r.returncode == 0, r.stderr
    for folder in ("v030.0kmh", "v040.0kmh"):
        a = read_signals(tmp_path / "1" / folder / "signals.parquet")
        b = read_signals(parallel / folder / "signals.parquet")
        assert all(np.array_equal(a[k], b[k]) for k in a)


def _check_sweep_folder(out: Path, speeds):
    import csv

    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["speed_kmh"]) for r in rows] == speeds  # one row per speed, none twice
    for row in rows:
        folder = out / row["folder"]
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["ok"]
        read_signals(folder / "signals.parquet")
        assert not list(folder.glob(".*.tmp*"))


@pytest.mark.parametrize("trial", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_sweep_survives_sigkill_at_random_points(tmp_path, trial):
    out = tmp_path / "sw"
    cmd = [sys.executable, "-m", "ridesim", "sweep", "--speeds", "30,45,60", "--jobs", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    rng = random.Random(trial)
    finished = rng.randint(0, 2)  # runs already written when the kill comes
    deadline = time.time() + 120
    while proc.poll() is None and len(list(out.glob("v*/summary.json"))) < finished and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(rng.uniform(0.0, 1.0))
    assert proc.poll() is None, "the sweep ended before the kill: this trial would test nothing"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    _check_sweep_folder(out, [30.0, 45.0, 60.0])


def test_second_job_on_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "busy"
    cmd = [sys.executable, "-m", "ridesim", "sweep", "--speeds", "30,40", "--jobs", "1", "--out", str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not (out / "v030.0kmh").exists() and time.time() < deadline:
        time.sleep(0.1)
    second = subprocess.run(cmd, capture_output=True, text=True)
    assert second.returncode == 2 and "another ridesim job" in second.stderr
    assert first.wait(timeout=120) == 0
    _check_sweep_folder(out, [30.0, 40.0])


@pytest.mark.filterwarnings("ignore")
def test_dask_worker_killed_mid_run(tmp_path):
    import threading

    from distributed import Client, LocalCluster

    from ridesim.optimize import OptimisationSpec, Settings, run_optimization
    from ridesim.optimize.store import EvalStore

    spec = OptimisationSpec(load_vehicle("baseline"))
    reference = run_optimization(spec, Settings(pop=8, gens=2, seed=5, workers=2), tmp_path / "ref", progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster.scheduler_address) as client:
        result = {}
        job = threading.Thread(target=lambda: result.update(run_optimization(
            spec, Settings(pop=8, gens=2, seed=5, scheduler=cluster.scheduler_address), tmp_path / "dask",
            progress=False)))
        job.start()
        db = tmp_path / "dask" / "evaluations.sqlite"
        deadline = time.time() + 120
        while time.time() < deadline:
            if db.exists() and stored_evaluations(db) >= 5:
                break
            time.sleep(0.05)
        pids = client.run(os.getpid)
        os.kill(next(iter(pids.values())), signal.SIGKILL)  # one worker dies mid-generation
        job.join(timeout=300)
    assert result, "the optimisation did not finish after the worker was killed"
    store = EvalStore(db)
    assert store.count() == reference["evaluations_stored"] == 17  # baseline + 2 x 8, none lost
    assert sum(n for _, n in store.sessions()) == 17  # none stored twice
    store.close()
    assert result["best"] == reference["best"]


@pytest.mark.slow
@pytest.mark.parametrize("trial", range(3))
def test_optimisation_survives_sigkill_at_random_points(tmp_path, trial):
    out = tmp_path / "opt"
    base = [sys.executable, "-m", "ridesim", "optimize", "--pop", "10", "--gens", "3", "--seed", "11",
            "--workers", "2", "--out"]
    ref = subprocess.run([*base, str(tmp_path / "ref")], capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    proc = subprocess.Popen([*base, str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    stored = random.Random(100 + trial).randint(1, 30)  # of the run's 31 evaluations, when the kill comes
    deadline = time.time() + 120
    while proc.poll() is None and stored_evaluations(out / "evaluations.sqlite") < stored and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the optimisation ended before the kill: this trial would test nothing"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    r = subprocess.run([*base, str(out), "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads((out / "best.json").read_text())
    want = json.loads((tmp_path / "ref" / "best.json").read_text())
    assert got["best"] == want["best"] and got["evaluations_stored"] == want["evaluations_stored"]


def test_an_out_holding_another_kind_of_result_is_refused(tmp_path):
    """A model written into a run's folder (replay would show another car), or a run into an
    optimisation's, is exit 2 naming what is there; nothing in the folder changes."""
    run = tmp_path / "run"
    assert RUNNER.invoke(app, ["run", "--no-plots", "--no-report", "--course", "flat", "--length", "40",
                               "--out", str(run)]).exit_code == 0
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    for command in (["model"], ["road"], ["linear"], ["sweep", "--speeds", "30"]):
        result = RUNNER.invoke(app, [*command, "--out", str(run)])
        assert result.exit_code == 2, (command, result.output)
        assert "holds a run result (summary.json)" in result.output and str(run) in result.output
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


def test_a_design_variable_given_twice_and_vary_ranges_name_their_option(tmp_path):
    twice = RUNNER.invoke(app, ["run", "--scale", "front_spring=2,front_spring=3", "--out", str(tmp_path / "a")])
    assert twice.exit_code == 2 and "front_spring is given twice" in twice.output
    vary = RUNNER.invoke(app, ["sweep", "--vary", "front_spring=0.001", "--out", str(tmp_path / "b")])
    assert vary.exit_code == 2 and "--vary front_spring" in vary.output and "--scale" not in vary.output
    assert not (tmp_path / "a").exists() and not (tmp_path / "b" / "sweep.csv").exists()


def test_a_vehicle_name_with_xml_characters_gives_a_model_xml_parsers_read(tmp_path):
    import xml.etree.ElementTree as ET

    result = RUNNER.invoke(app, ["model", "--set", 'name="Golf & Polo <2>"', "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    root = ET.parse(tmp_path / "model.xml").getroot()
    assert root.get("model") == "Golf & Polo <2>"


def test_a_run_past_its_travel_limit_warns_on_the_console(tmp_path):
    result = RUNNER.invoke(app, ["run", "--no-plots", "--no-report", "--set", "rear.limit_travel_m=0.03",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "warning" in result.output and "rear suspension travelled" in result.output
