"""Suspension optimisation: local and Dask agree, kill and resume, failures, constraints, decision."""

import csv
import json
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers.dask import on_local_cluster
from helpers.kill import kill_after
from typer.testing import CliRunner

from ridesim.cli import app
from ridesim.optimize import OptimisationSpec, Settings, run_optimization
from ridesim.params import load_vehicle
from ridesim.sim.config import SimConfig

SMALL = ["--pop", "12", "--gens", "3", "--seed", "7"]


def optimize(out, *extra, check=True):
    r = subprocess.run([sys.executable, "-m", "ridesim", "optimize", *SMALL, *extra, "--out", str(out)],
                       capture_output=True, text=True)
    if check:
        assert r.returncode == 0, r.stderr[-3000:]
    return r


def read_csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("opt") / "local"
    optimize(out, "--workers", "2")
    return out


def test_outputs_and_decision(local_run):
    best = json.loads((local_run / "best.json").read_text())
    assert best["evaluations_stored"] == 37  # baseline + 3 generations of 12
    b = best["best"]
    assert b is not None and all(g <= 0 for g in b["constraints"].values())
    changes = b["change_percent"]
    # reported as it is: dominates (nothing worse, something better) or trades off
    assert b["dominates_baseline"] == (not b["worsened"] and bool(b["improved"]))
    assert set(b["improved"]) == {k for k, v in changes.items() if v < 0}
    rows = read_csv(local_run / "comparison.csv")
    assert [r["item"] for r in rows][:4] == ["front_spring", "rear_spring", "front_damper", "rear_damper"]
    assert float(rows[0]["before"]) == pytest.approx(2.13e4)
    assert len(rows) == 16 and rows[4]["item"] == "f1"
    pareto = read_csv(local_run / "pareto.csv")
    assert len(pareto) == best["pareto_size"] >= 1
    for name in ("pareto_pairs.png", "parallel_coordinates.png", "convergence.png"):
        assert (local_run / "plots" / name).exists()


def test_comparison_matches_a_rerun_of_the_compromise(local_run, tmp_path):
    best = json.loads((local_run / "best.json").read_text())["best"]
    scale = ",".join(f"{k}={v!r}" for k, v in best["factors"].items())
    r = subprocess.run([sys.executable, "-m", "ridesim", "run", "--scale", scale, "--no-plots",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    rows = {r["item"]: r for r in read_csv(local_run / "comparison.csv")}
    for k, v in summary["objectives"].items():
        assert float(rows[k]["after"]) == pytest.approx(v, rel=1e-12)
    assert summary["vehicle"]["front"]["spring_rate_n_per_m"] == pytest.approx(float(rows["front_spring"]["after"]))


# a second Dask cluster and optimisation: by default test_hardening's test_dask_worker_killed_mid_run
# checks a Dask optimisation's result equals the local one's
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore")
def test_dask_cluster_gives_the_same_result(local_run, tmp_path):
    on_local_cluster(optimize, tmp_path / "dask")
    assert read_csv(tmp_path / "dask" / "pareto.csv") == read_csv(local_run / "pareto.csv")
    assert json.loads((tmp_path / "dask" / "best.json").read_text())["best"] == \
        json.loads((local_run / "best.json").read_text())["best"]


def test_kill_mid_generation_and_resume(local_run, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ridesim", "optimize", *SMALL, "--workers", "2", "--out", str(out)]
    db = out / "evaluations.sqlite"
    stored = kill_after(cmd, db, 18)  # inside generation 2
    assert 13 < stored < 37, stored
    r = optimize(out, "--workers", "2", check=False)
    assert r.returncode == 2 and "--resume" in r.stderr  # a plain re-run does not clobber it
    optimize(out, "--workers", "2", "--resume")
    best = json.loads((out / "best.json").read_text())
    assert best["evaluations_stored"] == 37
    assert best["simulated_this_session"] == 37 - stored  # nothing lost, nothing repeated
    with sqlite3.connect(db) as con:
        sessions = con.execute("SELECT simulations FROM sessions ORDER BY id").fetchall()
    assert sum(s for (s,) in sessions) == 37
    # and it is the same optimisation as the uninterrupted one
    assert read_csv(out / "pareto.csv") == read_csv(local_run / "pareto.csv")


def test_failures_penalised_and_infeasible_region_avoided(tmp_path):
    # a rear limit travel of 40 mm (std <= 13.3 mm) makes soft, under-damped rears infeasible,
    # and a 0.125 s lift-off limit makes stiff-damped rears fail outright (the wheel is kicked off);
    # on the cam's harsher input, where the rear's time in the air varies with the design (the
    # default ring map's 0.064-0.074 s barely does)
    vehicle = load_vehicle("baseline", ["rear.limit_travel_m=0.04"])
    spec = OptimisationSpec(vehicle, config=SimConfig(speed_kmh=30.0, max_airborne_s=0.125, tyre_model="cam"))
    summary = run_optimization(spec, Settings(pop=10, gens=3, seed=3, workers=2), tmp_path, progress=False)
    from ridesim.optimize.store import EvalStore

    store = EvalStore(tmp_path / "evaluations.sqlite")
    evals = store.all()
    store.close()
    assert any(not e.ok for e in evals), "expected some failed simulations"
    assert any(e.ok and e.constraints["rear_travel"] > 0 for e in evals), "expected infeasible designs"
    pareto = read_csv(tmp_path / "pareto.csv")
    feasible = [p for p in pareto if float(p["rear_travel"]) <= 0 and float(p["front_travel"]) <= 0]
    assert summary["best"] is not None and len(feasible) == summary["feasible_pareto_size"] >= 1
    assert summary["best"]["constraints"]["rear_travel"] <= 0
    # the final population has left the infeasible and failing regions
    assert summary["feasible_pareto_size"] == len(pareto)


def test_bad_options_exit_2(tmp_path):
    for args in (["--pop", "2"], ["--algorithm", "sga"], ["--variables", "front_spring,wings"],
                 ["--bounds", "2,1"], ["--objectives", "f1,f99"], ["--scheduler", "tcp://127.0.0.1:1"],
                 ["--algorithm", "nsga3", "--pop", "6"],  # fewer reference directions than objectives
                 ["--tyre-model", "contact"],  # the bump course is rough: contact runs smooth roads only
                 ["--variables", "tyre_stiffness", "--bounds", "0.3,2"]):  # 0.3 x Cz breaks the MF law
        # in-process (typer's runner): each is refused before any work, so a subprocess's imports
        # would be all its cost
        r = CliRunner().invoke(app, ["optimize", *args, "--out", str(tmp_path / "x")])
        assert r.exit_code == 2, (args, r.output[-500:])
        assert r.exception is None or isinstance(r.exception, SystemExit), (args, repr(r.exception))
        assert not (tmp_path / "x" / "evaluations.sqlite").exists(), args


@pytest.mark.slow
def test_study_scale_benchmark(tmp_path):
    """pop 100 x 50 generations on this machine's cores (target <= 5 min); prints the figures."""
    t0 = time.perf_counter()
    optimize(tmp_path / "study", "--pop", "100", "--gens", "50", "--workers", "2")
    seconds = time.perf_counter() - t0
    best = json.loads((tmp_path / "study" / "best.json").read_text())
    print(f"study scale: {best['evaluations_stored']} evaluations in {seconds:.0f} s "
          f"({best['evaluations_stored'] / seconds:.1f} per s); compromise {best['best']['factors']}")
    assert seconds <= 300
    assert np.isfinite(list(best["best"]["objectives"].values())).all()


def test_extra_design_variables_act_on_the_car():
    from ridesim.optimize import evaluate_designs

    # on the cam: each new tyre stiffness would need its own ring map on the bump (30-40 s each), and
    # whether a variable reaches the car does not depend on the enveloping
    spec = OptimisationSpec(load_vehicle("baseline"), config=SimConfig(speed_kmh=30.0, tyre_model="cam"),
                            variables=("front_spring", "tyre_stiffness", "twist_beam"))
    soft, stiff = evaluate_designs(spec, [[1.0, 0.7, 1.0], [1.0, 1.5, 2.0]])
    assert soft.ok and stiff.ok, (soft.error, stiff.error)
    assert stiff.objectives["f9"] != soft.objectives["f9"]  # tyre stiffness changes the tyre loads
    v = spec.vehicle_for([1.0, 1.5, 2.0])
    assert v.tyre.vertical_stiffness_n_per_m == pytest.approx(1.5 * spec.vehicle.tyre.vertical_stiffness_n_per_m)
    assert v.rear.twist_beam_torsion_n_m_per_rad == pytest.approx(4000.0)


# U-NSGA-III is NSGA-III with another mating selection on the same reference directions: nsga3 in the
# default suite, unsga3 with -m slow
@pytest.mark.parametrize("algorithm", ["nsga3", pytest.param("unsga3", marks=pytest.mark.slow)])
def test_reference_direction_algorithms_run(tmp_path, algorithm):
    summary = run_optimization(OptimisationSpec(load_vehicle("baseline")),
                               Settings(pop=12, gens=2, algorithm=algorithm, seed=2, workers=2), tmp_path,
                               progress=False)
    assert summary["evaluations_stored"] == 25 and summary["best"] is not None


def test_double_wishbone_car_optimises(tmp_path):
    """The optimiser runs on the double-wishbone car unchanged (architecture issue)."""
    out = tmp_path / "dw"
    r = subprocess.run([sys.executable, "-m", "ridesim", "optimize", "--vehicle", "baseline_dw", "--pop", "6",
                        "--gens", "2", "--workers", "2", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    best = json.loads((out / "best.json").read_text())
    assert best["evaluations_stored"] == 13 and best["best"] is not None
    assert best["baseline"]["ok"] and all(np.isfinite(list(best["baseline"]["objectives"].values())))
    study = json.loads((out / "study.json").read_text())
    assert study["vehicle"]["front"]["suspension"] == "double_wishbone"


@pytest.mark.parametrize("preset, speed", [("baseline", 30.0), ("compact", 45.0)])
def test_evaluation_objectives_are_the_summarys_bit_for_bit(preset, speed):
    """An optimiser's evaluation computes f1..f12 and the constraints without summary.json's
    other blocks, with exactly the summary's numbers."""
    from ridesim.sim.simulate import simulate
    from ridesim.summary import build_summary, study_objectives
    from roads.spec import RoadSpec

    vehicle, road, cfg = load_vehicle(preset), RoadSpec().build(), SimConfig(speed_kmh=speed)
    result = simulate(vehicle, road, cfg)
    summary = build_summary(result, vehicle, road, cfg)
    assert summary["objectives"] is not None
    assert study_objectives(result, vehicle, cfg) == (summary["objectives"], summary["constraints"])
