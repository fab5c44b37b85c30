"""The linear screen (--screen linear) and the front indicator: the linear objectives against
MuJoCo where the car stays linear, the batched post-processing against ridesim.comfort, the
screen through the command line (files, store, resume after a kill), the Monte-Carlo
hypervolume on an exact case, and bad input."""

import csv
import json
import sqlite3
import subprocess
import sys

import numpy as np
import pytest
from helpers.kill import kill_after

from ridesim import comfort
from ridesim.names import AXLE_CORNERS, CORNERS, OBJECTIVE_NAMES, POINTS
from ridesim.optimize import OptimisationSpec, evaluate_designs
from ridesim.optimize.indicator import front_indicator, hypervolume, igd_plus
from ridesim.optimize.screen import LinearScreen, screen_seeds
from ridesim.optimize.store import Evaluation
from ridesim.params import load_vehicle
from roads.spec import RoadSpec

TINY = ["--pop", "8", "--gens", "2", "--seed", "3", "--workers", "1"]  # one process: the fastest for 17 runs


@pytest.fixture(scope="module")
def spec():
    return OptimisationSpec(load_vehicle("baseline"))


@pytest.fixture(scope="module")
def screen(spec):
    return LinearScreen(spec)  # the compiled kernel (the default)


@pytest.fixture(scope="module")
def modal(spec):
    return LinearScreen(spec, recursion="modal")  # the numpy reference, which keeps the records


def test_linear_objectives_match_mujoco_where_the_car_stays_linear():
    # a 10 mm half-sine bump 0.5 m long at 30 km/h: no tyre leaves the road (linear or MuJoCo)
    spec = OptimisationSpec(load_vehicle("baseline"), road=RoadSpec(bump_shape="half_sine", bump_height_m=0.01,
                                                             bump_base_m=0.5))
    lin = LinearScreen(spec).evaluate(np.ones((1, 4)))
    mb = evaluate_designs(spec, [[1.0, 1.0, 1.0, 1.0]])[0]
    assert mb.ok and lin.ok[0] and lin.airborne_s.max() == 0.0
    rel = {o: lin.objectives[0, j] / mb.objectives[o] - 1 for j, o in enumerate(OBJECTIVE_NAMES)}
    print({o: round(100 * v, 1) for o, v in rel.items()})
    # measured: f1..f8 -3.7 % to +0.7 % (the MuJoCo car's kinematics), f9..f12 -1.0 % to +0.6 %
    for o in OBJECTIVE_NAMES[:8]:
        assert abs(rel[o]) < 0.05, o
    for o in OBJECTIVE_NAMES[8:]:
        assert abs(rel[o]) < 0.02, o


def test_batched_post_processing_is_ridesim_comfort(spec, screen):
    xs = np.array([[1.0, 1.0, 1.0, 1.0], [0.6, 1.7, 1.9, 0.55]])
    batch = screen.evaluate(xs)
    for i, x in enumerate(xs):
        sig = screen.signals(x)
        t0 = float(sig["time_s"][0])
        points = {p: comfort.point_metrics(sig[f"{p}_az_wk"], screen.fs, screen.lin.wheelbase_m,
                                           spec.config.speed_kmh, screen.timing, t0) for p in POINTS}
        static = dict(zip(CORNERS, screen.static))
        fz = {c: sig[f"{c}_tire_fz_n"] for c in CORNERS}
        defl = {c: sig[f"{c}_susp_defl_m"] for c in CORNERS}
        axles = {a: comfort.axle_metrics(fz, static, defl, cs, spec.vehicle.axle(a).limit_travel_m)
                 for a, cs in AXLE_CORNERS.items()}
        ref = comfort.objectives(points, axles)
        np.testing.assert_allclose(batch.objectives[i], [ref[o] for o in OBJECTIVE_NAMES], rtol=1e-9)
        cons = comfort.travel_constraints(axles)
        np.testing.assert_allclose(batch.constraints[i], [cons["front_travel"], cons["rear_travel"]], rtol=1e-9)


def test_screen_step_and_split_do_not_change_the_model(spec, screen):
    xs = np.random.default_rng(5).uniform(0.5, 2.0, (6, 4))
    fine = LinearScreen(spec, dt_s=0.001).evaluate(xs).objectives
    # the 4 ms step against the run's 1 ms (measured: within 0.5 % on the cam's smooth road, 2.2 % on
    # the default ring map's road, whose flanks on the bump are steeper)
    np.testing.assert_allclose(screen.evaluate(xs).objectives, fine, rtol=0.03)
    # designs evaluated one at a time or together: the same numbers
    one = np.array([screen.evaluate(x[None]).objectives[0] for x in xs])
    np.testing.assert_allclose(one, screen.evaluate(xs).objectives, rtol=1e-10)


def test_screen_is_deterministic_and_refuses_what_it_cannot_model(spec, screen):
    a, rec = screen_seeds(spec, 8, seed=4, gens=3, screen=screen)
    b, _ = screen_seeds(spec, 8, seed=4, gens=3, screen=screen)
    assert a.shape == (8, 4) and np.array_equal(a, b) and rec["designs"] == 300
    assert ((a >= 0.5) & (a <= 2.0)).all()
    from ridesim.errors import InputError

    with pytest.raises(InputError, match="--screen linear"):
        LinearScreen(OptimisationSpec(load_vehicle("baseline"), variables=("front_spring", "tyre_stiffness")))


def test_hypervolume_of_a_known_2d_front():
    pts = np.array([[0.2, 0.8], [0.5, 0.5], [0.9, 0.1]])
    # exact: the staircase below (1.1, 1.1): 0.9*0.3 + 0.6*0.3 + 0.2*0.4
    exact = 0.9 * 0.3 + 0.6 * 0.3 + 0.2 * 0.4
    hv, se = hypervolume(pts)
    assert 0 < se < 0.002 * exact
    assert abs(hv - exact) < 3 * se
    assert hypervolume(pts[:1]) == (pytest.approx(0.9 * 0.3), 0.0)  # one box: exact
    assert hypervolume(np.array([[1.2, 0.1]])) == (0.0, 0.0)  # outside the reference point
    assert igd_plus(pts, pts) == 0.0
    base = Evaluation("b", [1, 1], True, None, {"f1": 2.0, "f2": 4.0}, {"front_travel": -1.0})
    front = [Evaluation(str(i), [0, 0], True, None, {"f1": 2 * p[0], "f2": 4 * p[1]}, {"front_travel": -1.0})
             for i, p in enumerate(pts)]
    infeasible = Evaluation("x", [0, 0], True, None, {"f1": 0.0, "f2": 0.0}, {"front_travel": 0.1})
    block = front_indicator(front + [infeasible, base], base, ("f1", "f2"), pareto_set=front[1:])
    assert block["hypervolume"] == pytest.approx(hv) and block["points"] == 3  # the infeasible one is ignored
    assert block["pareto_set_points"] == 2 and block["pareto_set_hypervolume"] < hv


def test_hypervolume_box_counts_are_the_comparison_of_every_box():
    """The compiled count of the boxes holding each sample is numpy's all-dimensions comparison,
    ties (a sample on a box's corner) included."""
    from ridesim.optimize.indicator import _holding

    rng = np.random.default_rng(5)
    boxes = rng.random((40, 6))
    samples = np.vstack([rng.random((500, 6)), boxes[:5]])  # the last five on a box's own corner
    expected = np.all(boxes[None, :, :] <= samples[:, None, :], axis=2).sum(axis=1)
    assert np.array_equal(_holding(boxes, samples), expected) and expected.min() >= 0 and expected[-5:].min() >= 1


def _run(out, *extra, check=True):
    r = subprocess.run([sys.executable, "-m", "ridesim", "optimize", *TINY, *extra, "--out", str(out)],
                       capture_output=True, text=True)
    if check:
        assert r.returncode == 0, r.stderr[-3000:]
    return r


def _csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def screened(tmp_path_factory):
    out = tmp_path_factory.mktemp("screen") / "screened"
    r = _run(out, "--screen", "linear")
    return out, r


def test_screened_run_end_to_end(screened, tmp_path):
    out, r = screened
    plain = tmp_path / "plain"
    _run(plain)
    files = {p.name for p in out.iterdir()}
    assert files - {p.name for p in plain.iterdir()} == {"screen.npz"}  # the same files, and the seeds
    assert {p.name for p in plain.iterdir()} <= files
    best = json.loads((out / "best.json").read_text())
    seeds = np.load(out / "screen.npz")["X"]
    assert best["screen"]["designs"] == 100 * 50 and best["screen"]["seeds"] == 8 == seeds.shape[0]
    # only multibody evaluations are stored: the baseline and the two generations of 8
    with sqlite3.connect(out / "evaluations.sqlite") as con:
        stored = [json.loads(x) for (x,) in con.execute("SELECT x FROM evaluations")]
    assert len(stored) == best["evaluations_stored"] <= 17
    assert all(list(s) in [list(map(float, x)) for x in stored] for s in seeds)  # the seeds were simulated
    for run in (out, plain):
        block = json.loads((run / "best.json").read_text())["indicator"]
        assert block["reference"] == 1.1 and block["samples"] > 0 and block["hypervolume"] >= 0
    lines = r.stderr.splitlines()
    assert any(line.startswith("screen") for line in lines) and any(line.startswith("multibody") for line in lines)
    assert all(len(line) <= 80 for line in lines), max(lines, key=len)
    assert "ev/s" in lines[-1] and "ETA" in lines[-1]


def test_screened_run_resumes_after_a_kill(screened, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ridesim", "optimize", *TINY, "--screen", "linear", "--out", str(out)]
    stored = kill_after(cmd, out / "evaluations.sqlite", 11)  # inside generation 2
    assert 9 < stored < 17, stored
    _run(out, "--screen", "linear", "--resume")
    best = json.loads((out / "best.json").read_text())
    assert best["simulated_this_session"] == best["evaluations_stored"] - stored  # nothing lost or repeated
    assert _csv(out / "pareto.csv") == _csv(screened[0] / "pareto.csv")  # the same optimisation
    r = _run(out, "--resume", check=False)  # the same folder without the screen: other options
    assert r.returncode == 2 and "--resume" in r.stderr


def test_bad_screen_option_exit_2(tmp_path):
    for args in (["--screen", "quadratic"], ["--screen", "linear", "--variables", "front_spring,tyre_stiffness"]):
        r = subprocess.run([sys.executable, "-m", "ridesim", "optimize", *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True)
        assert r.returncode == 2, r.stderr[-500:]
        assert "--screen" in r.stderr and "Traceback" not in r.stderr
        assert not (tmp_path / "x" / "evaluations.sqlite").exists()


def test_resume_refuses_damaged_seeds(screened, tmp_path):
    import shutil

    for label, damage in (("truncated", lambda p: p.write_bytes(p.read_bytes()[:100])),
                          ("foreign", lambda p: np.savez(p, format=np.array("something else"), X=np.ones((8, 4)),
                                                         record=np.array("{}")))):
        folder = tmp_path / label
        shutil.copytree(screened[0], folder)
        damage(folder / "screen.npz")
        before = (folder / "best.json").read_text()
        r = _run(folder, "--screen", "linear", "--resume", check=False)
        assert r.returncode == 2 and "screen.npz" in r.stderr and "Traceback" not in r.stderr, (label, r.stderr)
        assert (folder / "best.json").read_text() == before


def test_modal_recursion_is_the_direct_recursion(spec, modal):
    # the box's corners and centre (3^4 designs) and random designs: the modal recursion (the
    # numpy reference) against the direct recursion of the states (the one before it, kept)
    grid = np.array(np.meshgrid(*[[0.5, 1.0, 2.0]] * 4)).reshape(4, -1).T
    xs = np.vstack([grid, np.random.default_rng(11).uniform(0.5, 2.0, (40, 4))])
    screen = modal
    modal = screen.evaluate(xs)
    direct = LinearScreen(spec, recursion="direct").evaluate(xs)
    rel = np.abs(modal.objectives / direct.objectives - 1).max()
    print(f"largest relative difference in f1..f12: {rel:.1e}")  # measured: 7e-14
    assert rel < 1e-9
    np.testing.assert_allclose(modal.constraints, direct.constraints, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(modal.airborne_s, direct.airborne_s)
    np.testing.assert_array_equal(modal.ok, direct.ok)
    # the signals themselves, and a design the modal path hands to the direct one
    r_m, r_d = screen.responses(xs[:5]), LinearScreen(spec, recursion="direct").responses(xs[:5])
    for name in r_m:
        assert np.abs(r_m[name] - r_d[name]).max() <= 1e-11 * np.abs(r_d[name]).max(), name


def test_ill_conditioned_designs_fall_back_to_the_direct_recursion(spec, modal, monkeypatch):
    from ridesim.optimize import screen as screen_module

    screen = modal
    xs = np.random.default_rng(12).uniform(0.5, 2.0, (6, 4))
    ref = screen.evaluate(xs).objectives
    monkeypatch.setattr(screen_module, "MAX_MODAL_CONDITION", 0.0)  # every eigenbasis "ill-conditioned"
    out, bad = screen._modal_records(xs)
    assert bad.all()
    np.testing.assert_allclose(screen.evaluate(xs).objectives, ref, rtol=1e-9)


def test_longest_run_of_lift_off():
    from ridesim.optimize.screen import _longest_run

    rng = np.random.default_rng(4)
    flags = rng.random((5, 4, 50)) < 0.6
    flags[0, 0] = False  # never
    flags[0, 1] = True  # always
    flags[1, 2, -1], flags[1, 3, :] = True, False  # a run at the end of a row, then an empty row
    want = np.zeros(flags.shape[:-1], dtype=int)
    for idx in np.ndindex(*flags.shape[:-1]):
        run = 0
        for f in flags[idx]:
            run = run + 1 if f else 0
            want[idx] = max(want[idx], run)
    np.testing.assert_array_equal(_longest_run(flags), want)


def test_wk_partial_fractions_are_the_filter(screen):
    # the folded Wk filter (its poles and residues from the sections) has sosfilt's impulse response
    from scipy import signal

    from ridesim.optimize.screen import _sos_at

    impulse = np.zeros(400)
    impulse[0] = 1.0
    want = signal.sosfilt(screen.wk_sos, impulse)
    steps = np.arange(impulse.size)[:, None]
    got = np.real((screen.wk_res * screen.wk_poles**steps).sum(axis=1))
    got[0] += np.real(_sos_at(screen.wk_sos, 0.0) - screen.wk_res.sum())  # the direct term
    assert np.abs(got - want).max() < 1e-13 * np.abs(want).max()


def test_modes_near_a_wk_pole_fall_back_to_the_direct_recursion(spec, modal, monkeypatch):
    from ridesim.optimize import screen as screen_module

    screen = modal
    xs = np.random.default_rng(13).uniform(0.5, 2.0, (6, 4))
    ref = screen.evaluate(xs).objectives
    monkeypatch.setattr(screen_module, "WK_POLE_GAP", 10.0)  # every mode "at" a pole
    out, bad = screen._modal_records(xs)
    assert bad.all()
    np.testing.assert_allclose(screen.evaluate(xs).objectives, ref, rtol=1e-9)


def test_compiled_kernel_is_the_numpy_reference(spec, screen, modal, monkeypatch):
    # 3^4 box corners and centre, 240 random designs and the box's soft-spring, hard-damper edge
    # (the lift-off cases): the compiled kernel (exp by scaling and squaring, the direct recursion,
    # running sums) against the numpy modal path, and against it with every design on its
    # fallback (the direct recursion of the states), to 1e-9 in everything the screen returns
    from ridesim.optimize import screen as screen_module

    grid = np.array(np.meshgrid(*[[0.5, 1.0, 2.0]] * 4)).reshape(4, -1).T
    rng = np.random.default_rng(21)
    edge = np.column_stack([rng.uniform(0.5, 0.6, (20, 2)), rng.uniform(1.8, 2.0, (20, 2))])
    xs = np.vstack([grid, rng.uniform(0.5, 2.0, (240, 4)), edge])
    got = screen.evaluate(xs)
    refs = {"modal": modal.evaluate(xs)}
    monkeypatch.setattr(screen_module, "MAX_MODAL_CONDITION", 0.0)  # every eigenbasis "ill-conditioned"
    assert modal._modal_records(xs[:3])[1].all()
    refs["fallback"] = modal.evaluate(xs)
    assert got.airborne_s.max() > 0  # some tyres leave the road
    for name, ref in refs.items():
        rel = np.abs(got.objectives / ref.objectives - 1).max()
        print(f"compiled against {name}: largest relative difference in f1..f12 {rel:.1e}")  # measured: 2e-13
        assert rel < 1e-9, name
        np.testing.assert_allclose(got.constraints, ref.constraints, rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(got.airborne_s, ref.airborne_s)
        np.testing.assert_array_equal(got.ok, ref.ok)
    # a design of its own, or among others (its group of lanes, padded or not): the same numbers
    np.testing.assert_allclose(screen.evaluate(xs[5:6]).objectives[0], got.objectives[5], rtol=1e-12)


def test_compiled_kernel_refuses_an_unknown_recursion(spec):
    with pytest.raises(ValueError, match="compiled"):
        LinearScreen(spec, recursion="numba")


def test_compiled_kernel_runs_an_unsplit_car(screen, monkeypatch):
    # a split that couples (the original coordinates): the screen runs one block of all 14 states
    # and 8 inputs, as for an asymmetric car; the same numbers as the split car, compiled or modal
    import copy

    from ridesim.optimize import screen as screen_module

    split = (np.eye(14), np.eye(8), [(slice(0, 8), slice(0, 4)), (slice(8, 14), slice(4, 8))])
    monkeypatch.setattr(screen_module, "_symmetric_split", lambda: split)
    whole = copy.copy(screen)
    whole._basis()
    whole._buffers = {}
    assert whole.blocks == [(slice(0, 14), slice(0, 8))]
    xs = np.random.default_rng(22).uniform(0.5, 2.0, (70, 4))
    want = screen.evaluate(xs)
    got = whole.evaluate(xs)
    whole.recursion = "modal"
    for other in (got, whole.evaluate(xs)):
        np.testing.assert_allclose(other.objectives, want.objectives, rtol=1e-9)
        np.testing.assert_allclose(other.constraints, want.constraints, rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(other.airborne_s, want.airborne_s)
