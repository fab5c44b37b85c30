"""The three-stage optimisation (--suspension-model reduced): the linkage's numbers are the results,
both tiers' numbers in best.json, the store keys carry the tier, kill and resume, Dask, bad input."""

import csv
import json
import sqlite3
import subprocess
import sys

import numpy as np
import pytest
from helpers.dask import on_local_cluster
from helpers.kill import kill_after
from typer.testing import CliRunner

from ridesim.cli import app
from ridesim.names import CONSTRAINT_NAMES, OBJECTIVE_NAMES
from ridesim.optimize import OptimisationSpec, evaluate_designs
from ridesim.optimize.store import Evaluation
from ridesim.optimize.tiers import EXPLORE_TIMESTEP_S, explored_front, model_tiers, stage_designs
from ridesim.params import load_vehicle, with_suspension_model

TINY = ["--pop", "4", "--gens", "2", "--seed", "3", "--suspension-model", "reduced"]
VARIABLES = ("front_spring", "rear_spring", "front_damper", "rear_damper")


def optimize(out, *extra):
    cmd = [sys.executable, "-m", "ridesim", "optimize", *TINY, *extra, "--no-report", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def read_csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def store_rows(folder):
    with sqlite3.connect(folder / "evaluations.sqlite") as con:
        return sorted(con.execute("SELECT key, x, ok, error, objectives, constraints FROM evaluations").fetchall())


def reduced_spec():
    return OptimisationSpec(with_suspension_model(load_vehicle("baseline"), "reduced"))


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiers") / "staged"
    optimize(out, "--workers", "2")
    return out


def test_tiers_of_a_spec():
    plain = OptimisationSpec(load_vehicle("baseline"))
    tiers = model_tiers(plain)
    assert not tiers.staged and tiers.explore is plain and tiers.result is plain
    tiers = model_tiers(reduced_spec())
    assert tiers.staged
    assert tiers.explore.vehicle.suspension_model == "reduced" and tiers.result.vehicle.suspension_model == "linkage"
    assert tiers.explore.config.timestep_s == EXPLORE_TIMESTEP_S == 0.002
    assert tiers.explore.config.output_rate_hz == 500.0  # one sample a step: the output period divides
    assert tiers.result.config == plain.config  # the results at the run's own step and rate
    # the linkage's evaluations are keyed as a plain linkage run's; the explored ones apart
    x = [1.0, 1.2, 0.8, 1.0]
    assert tiers.result.design_key(x) == plain.design_key(x)
    assert len({tiers.explore.design_key(x), tiers.result.design_key(x), reduced_spec().design_key(x)}) == 3
    assert model_tiers(reduced_spec(), 0.0005).explore.config.output_rate_hz == 1000.0


def test_explored_front_is_the_indicators_ranked_by_volume_and_order_free():
    def ev(x, f, ok=True, g=-0.01):
        return Evaluation(str(x), list(x), ok, None, {"f1": f[0], "f2": f[1]}, {c: g for c in CONSTRAINT_NAMES})

    base = ev((1.0, 1.0), (1.0, 1.0))
    evals = [base, ev((0.5, 1.0), (0.8, 1.05)), ev((0.6, 1.0), (1.05, 0.7)), ev((0.7, 1.0), (0.9, 1.08)),  # dominated
             ev((0.8, 1.0), (0.5, 1.2)),  # outside the reference (1.1)
             ev((0.9, 1.0), (0.4, 0.4), g=0.01),  # infeasible
             ev((1.1, 1.0), (0.1, 0.1), ok=False)]  # failed
    front = explored_front(evals, base, ("f1", "f2"))
    # the baseline is inside its own reference; ranked by the box each dominates up to 1.1:
    # 0.05 x 0.4, 0.3 x 0.05, 0.1 x 0.1
    assert front == [[0.6, 1.0], [0.5, 1.0], [1.0, 1.0]]
    assert explored_front(evals[::-1], base, ("f1", "f2")) == front
    assert explored_front(evals, base, ("f1", "f2"), limit=2) == front[:2]
    tie = [base, ev((0.4, 1.0), (1.05, 0.7)), ev((0.6, 1.0), (1.05, 0.7))]  # equal volumes: by their factors
    assert explored_front(tie[::-1], base, ("f1", "f2"), limit=1) == [[0.4, 1.0]]
    spec = OptimisationSpec(load_vehicle("baseline"), variables=("front_spring", "rear_spring"))
    designs = stage_designs(np.array([[0.6, 1.0], [1.0, 1.0]]), front, spec)
    assert designs == [[1.0, 1.0], [0.6, 1.0], [1.0, 1.0], [0.5, 1.0]]  # baseline, Pareto set as is, the rest


def test_results_are_the_linkages(staged):
    best = json.loads((staged / "best.json").read_text())
    tiers = best["tiers"]
    assert tiers["explore"] == {"suspension_model": "reduced", "timestep_s": 0.002, "output_rate_hz": 500.0}
    assert tiers["result"] == {"suspension_model": "linkage", "timestep_s": 0.001, "output_rate_hz": 1000.0}
    pareto = read_csv(staged / "pareto.csv")
    assert len(pareto) == best["pareto_size"] == len(tiers["pareto_set"]) >= 1
    xs = [[float(row[v]) for v in VARIABLES] for row in pareto]
    # pareto.csv holds the linkage's numbers: a direct linkage evaluation of its designs, bit for bit
    linkage = OptimisationSpec(load_vehicle("baseline"))
    direct = evaluate_designs(linkage, [[1.0] * 4] + xs)
    for row, e in zip(pareto, direct[1:]):
        assert e.ok and all(float(row[o]) == e.objectives[o] for o in OBJECTIVE_NAMES)
        assert all(float(row[c]) == e.constraints[c] for c in CONSTRAINT_NAMES)
    assert best["baseline"]["objectives"] == direct[0].objectives
    assert best["best"]["objectives"] in [e.objectives for e in direct[1:]]
    # the reduced tier's numbers of the same designs, and the largest difference between them
    reduced = [tiers["baseline"]] + tiers["pareto_set"]
    assert [list(r["factors"].values()) for r in tiers["pareto_set"]] == xs
    assert tiers["best"]["factors"] == best["best"]["factors"]
    assert tiers["best"]["objectives"] != best["best"]["objectives"]  # a 2 ms step gives other numbers
    diff = tiers["max_relative_difference"]
    assert set(diff["per_objective"]) == set(OBJECTIVE_NAMES)
    assert diff["overall"] == max(diff["per_objective"].values()) > 0
    assert diff["per_objective"][diff["overall_objective"]] == diff["overall"]
    seen = {o: max(abs(r["objectives"][o] / e.objectives[o] - 1) for r, e in zip(reduced, direct)) for o in
            OBJECTIVE_NAMES}
    assert all(seen[o] <= diff["per_objective"][o] for o in OBJECTIVE_NAMES)  # over these and the explored front
    assert tiers["evaluations"]["explore"] == 1 + 4 * 2
    assert best["evaluations_stored"] == tiers["evaluations"]["explore"] + tiers["evaluations"]["result"]
    assert best["indicator"]["hypervolume"] is not None and tiers["indicator"]["hypervolume"] is not None
    study = json.loads((staged / "study.json").read_text())
    assert study["tiers"] == {k: tiers[k] for k in ("explore", "result")}


def test_store_keys_carry_the_tier(staged):
    rows = store_rows(staged)
    baseline = [r for r in rows if json.loads(r[1]) == [1.0] * 4]
    tiers = model_tiers(reduced_spec())
    assert sorted(r[0] for r in baseline) == sorted([tiers.explore.design_key([1.0] * 4),
                                                     tiers.result.design_key([1.0] * 4)])
    assert baseline[0][4] != baseline[1][4]  # the same design, two tiers' numbers


def test_kill_in_the_linkage_stage_and_resume(staged, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ridesim", "optimize", *TINY, "--workers", "2", "--no-report", "--out", str(out)]
    total = len(store_rows(staged))
    stored = kill_after(cmd, out / "evaluations.sqlite", 11)  # explored: 9 rows; then the linkage's
    assert 9 < stored < total, (stored, total)
    optimize(out, "--workers", "2", "--resume")
    best = json.loads((out / "best.json").read_text())
    assert best["simulated_this_session"] == total - stored  # nothing lost, nothing repeated
    assert store_rows(out) == store_rows(staged)
    assert read_csv(out / "pareto.csv") == read_csv(staged / "pareto.csv")
    reference = json.loads((staged / "best.json").read_text())
    for key in ("best", "baseline", "tiers", "indicator", "pareto_size", "feasible_pareto_size"):
        assert best[key] == reference[key], key


@pytest.mark.slow  # a Dask cluster and a third run: about 30 s on the loaded 2-core machine
@pytest.mark.filterwarnings("ignore")
def test_dask_gives_the_same_three_stages(staged, tmp_path):
    on_local_cluster(optimize, tmp_path / "dask")
    assert read_csv(tmp_path / "dask" / "pareto.csv") == read_csv(staged / "pareto.csv")
    dask, local = (json.loads((f / "best.json").read_text()) for f in (tmp_path / "dask", staged))
    for key in ("best", "baseline", "indicator", "pareto_size", "feasible_pareto_size"):
        assert dask[key] == local[key], key
    # every row bit for bit, both tiers': an evaluation runs on one BLAS thread wherever it runs
    assert store_rows(tmp_path / "dask") == store_rows(staged)


@pytest.mark.parametrize("args, says", [
    (["--suspension-model", "reduced", "--explore-timestep", "0.01"], "--explore-timestep = 0.01: allowed range"),
    (["--suspension-model", "reduced", "--explore-timestep", "0"], "--explore-timestep = 0.0: allowed range"),
    (["--suspension-model", "reduced", "--explore-timestep", "0.0003"], "--explore-timestep = 0.0003"),
    (["--explore-timestep", "0.002"], "only with --suspension-model reduced"),
])
def test_bad_tier_options_exit_2(tmp_path, args, says):
    r = CliRunner().invoke(app, ["optimize", *args, "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and says in r.output, r.output[-500:]
    assert not (tmp_path / "x" / "evaluations.sqlite").exists()
