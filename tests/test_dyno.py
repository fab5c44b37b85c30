"""The virtual dyno (ridesim.dyno, ``ridesim dyno``): every element of every preset meets its input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ridesim import dyno
from ridesim.model.build import build_car
from ridesim.params import list_presets, load_vehicle


@pytest.mark.parametrize("preset", list_presets())
def test_dyno_meets_every_input_within_1_percent(preset):
    result = dyno.run_dyno(load_vehicle(preset))
    assert result["all_within_tolerance"]
    for a in result["axles"].values():
        elements = [a["damper"]["bump"], a["damper"]["rebound"], a["spring"], *a["stops"].values(),
                    *a["compliances"].values()]
        elements += [s["path"] for s in a["stops"].values()]  # in the car, along its own path
        for e in elements:
            assert e["max_error"] <= 0.01
            assert len(e["x"]) >= 2  # compared at points, not vacuously


def test_dyno_strokes_every_element_of_baseline_curves():
    result = dyno.run_dyno(load_vehicle("baseline_curves"))
    front, rear = result["axles"]["front"], result["axles"]["rear"]
    assert front["damper"]["kind"] == rear["damper"]["kind"] == "table"
    assert set(front["stops"]) == set(rear["stops"]) == {"jounce_bumper", "rebound_stop"}
    assert set(front["compliances"]) == {"top_mount", "recession"} and set(rear["compliances"]) == {"recession"}
    # the table's velocities are dyno points, and the standard 0.05..1.5 m/s are stroked as well
    assert set(dyno.DYNO_VELOCITIES_M_S) <= set(front["damper"]["velocities_m_s"])
    # digressive and asymmetric: rebound above bump at speed, slope falling
    curve = dict(map(tuple, front["damper"]["curve"]["rebound"])), dict(map(tuple, front["damper"]["curve"]["bump"]))
    assert curve[0][1.5] > 1.8 * curve[1][1.5]
    assert curve[1][1.5] / 1.5 < 0.5 * curve[1][0.05] / 0.05


def test_dyno_finds_an_element_that_is_not_its_table():
    """The dyno measures the compiled model: a damper term changed in the model shows as an error."""
    car = build_car(load_vehicle("baseline_curves"))
    m = car.model
    term = m.actuator("fl_damper_0").id
    m.actuator_biasprm[term, 2] *= 2.0
    result, _ = dyno._damper(car, "front", "fl")
    assert not result["within_tolerance"]


def test_dyno_strokes_the_stops_along_the_cars_own_path(monkeypatch):
    """The stops' path stroke walks the car's linkage: a travel measure that is not the wheel's
    rise (a wheel-travel anchor only 0.2 m above the hub, so the MacPherson's sideways path
    shortens the tendon) meets the element's own table on the one-joint dyno but not on the path."""
    from ridesim.model import elements

    good = dyno._stops(build_car(load_vehicle("baseline_curves")), "front", "fl")[0]
    assert good["jounce_bumper"]["path"]["max_error"] < 1e-4 and len(good["jounce_bumper"]["path"]["x"]) == 4
    assert good["rebound_stop"]["path"]["max_error"] < 1e-3  # the path's offsets squared over 200 m
    monkeypatch.setattr(elements, "TRAVEL_ANCHOR_M", 0.2)
    bad = dyno._stops(build_car(load_vehicle("baseline_curves")), "front", "fl")[0]["rebound_stop"]
    assert bad["within_tolerance"] and bad["path"]["max_error"] > 0.1  # measured: 21 %


def test_dyno_command_writes_its_tables_plots_report_and_manifest(tmp_path):
    out = tmp_path / "dyno"
    done = subprocess.run([sys.executable, "-m", "ridesim", "dyno", "--vehicle", "baseline_curves", "--out", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "within 1 %" in done.stdout
    for name in ("dyno.json", "front_damper.csv", "front_damper_loops.csv", "front_force_deflection.csv",
                 "rear_damper.csv", "plots/front_damper.png", "plots/rear_spring_stops.png", "report.html",
                 "manifest.json", "command.json"):
        assert (out / name).is_file(), name
    manifest = json.loads((out / "manifest.json").read_text())["files"]
    assert "dyno.json" in manifest and "plots/front_damper.png" in manifest
    html = (out / "report.html").read_text()
    assert "jounce bumper" in html and "front_damper.png" in html
    header, first = (out / "front_damper.csv").read_text().splitlines()[:2]
    assert header == "branch,velocity_m_s,input_n,dyno_n,rel_error" and first.startswith("bump,")
    # a second dyno into a run folder is refused
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{}")
    done = subprocess.run([sys.executable, "-m", "ridesim", "dyno", "--out", str(run)], capture_output=True, text=True)
    assert done.returncode == 2 and "run result" in done.stderr


def test_double_wishbone_tendon_elements_meet_their_tables_and_run():
    """The double wishbone's damper and spring are tendons: tables on them, stops on its travel."""
    from ridesim.params import load_raw, validate
    from ridesim.sim.config import SimConfig
    from ridesim.sim.simulate import simulate
    from roads.spec import RoadSpec

    raw, curves = load_raw("baseline_dw"), load_raw("baseline_curves")
    for key in ("damper", "jounce_bumper", "rebound_stop", "recession"):
        raw["front"][key] = curves["front"][key]
    raw["front"]["spring"] = {"points": [[0.05, 1000.0], [0.15, 3500.0], [0.3, 9000.0]]}
    v = validate(raw)
    result = dyno.run_dyno(v)
    assert result["all_within_tolerance"] and result["axles"]["front"]["spring"]["kind"] == "table"
    assert result["axles"]["front"]["damper"]["terms"] > 0
    r = simulate(v, RoadSpec().build(), SimConfig(speed_kmh=30.0))
    assert r.ok, r.error
    raw["front"]["top_mount"] = curves["front"]["top_mount"]  # a MacPherson part: refused on a double wishbone
    with pytest.raises(Exception, match="top_mount"):
        validate(raw)
