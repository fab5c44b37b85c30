"""Rerun replay: entity paths, frame count and signal values read back from the .rrd."""

import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers.report_folders import result_folder
from helpers.rrd import read_rrd, recording_ids

from ridesim.io.readers import read_signals
from ridesim.names import CORNERS, POINTS

MAX_RRD_BYTES = 8_000_000  # documented bound for a 30 km/h bump run (docs/commands/replay.md)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rr") / "run30"
    r = subprocess.run([sys.executable, "-m", "ridesim", "run", "--rerun", "--no-plots", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def test_recording_has_the_run(run_dir):
    path = run_dir / "replay.rrd"
    assert 0 < path.stat().st_size < MAX_RRD_BYTES
    data = read_rrd(path)
    for entity in ["/world/road", "/world/car/body", "/world/car/fl_knuckle", "/world/car/rl_trailing_arm",
                   "/world/car/fl_wheel", *[f"/world/car/body/{p}" for p in POINTS],
                   *[f"/world/tyre_load/{c}" for c in CORNERS], "/signals/front_floor_az_wk",
                   "/signals/rms_local/rear_seat_rail"]:
        assert entity in data, entity
    with np.load(run_dir / "poses.npz") as f:
        n_frames = f["time_s"].size
    body = data["/world/car/body"]
    assert len(body["sim_time"]) == n_frames
    sig = read_signals(run_dir / "signals.parquet")
    logged = np.array([v[0] for v in data["/signals/fl_tire_fz_n"]["Scalars:scalars"]])
    np.testing.assert_array_equal(logged, sig["fl_tire_fz_n"])
    np.testing.assert_allclose(data["/signals/fl_tire_fz_n"]["sim_time"], sig["time_s"], atol=1e-9)
    # the body moves forward at the run's speed
    x = np.array([v[0][0] for v in body["Transform3D:translation"]])  # one [x, y, z] per row
    t = body["sim_time"]
    assert (x[-1] - x[0]) / (t[-1] - t[0]) == pytest.approx(30 / 3.6, rel=0.01)


def test_sweep_replay_one_recording_per_speed(tmp_path_factory, tmp_path):
    sweep = tmp_path / "sw"
    # the session's sweep (30 and 40 km/h, tests/helpers/report_folders.py), copied: not a sweep of its own
    shutil.copytree(result_folder(tmp_path_factory, "sweep"), sweep)
    r = subprocess.run([sys.executable, "-m", "ridesim", "replay", str(sweep), "--save", str(tmp_path / "rrd")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    files = sorted((tmp_path / "rrd").glob("*.rrd"))
    assert [f.name for f in files] == ["v030.0kmh.rrd", "v040.0kmh.rrd"]
    ids = [recording_ids(f)[0] for f in files]
    assert ids[0][0] == ids[1][0] == "ridesim-sweep-sw"  # common application id
    assert ids[0][1] != ids[1][1]


def test_replay_bad_folder_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ridesim", "replay", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "no finished run" in r.stderr


def test_replay_opens_on_the_bump():
    from ridesim.replay import AFTER_S, LEAD_S, bump_window

    bump = {"t_bump_first_s": 1.1, "t_bump_last_s": 1.43}
    assert bump_window(bump, 0.1, 3.43) == pytest.approx((1.1 - LEAD_S, 1.43 + AFTER_S))
    assert bump_window(bump, 1.0, 2.0) == (1.0, 2.0)  # within the recorded run
    assert bump_window({"t_bump_first_s": None, "t_bump_last_s": None}, 0.1, 3.0) == (0.1, 3.0)  # no obstacle
