"""The ring's own force along the wheel's real path (``ringmap``), the default built on it
(``ringmap1``), the obstacle's fore-aft force, and the tyre's uncertainty band."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import ridesim
from ridesim.cli import app
from ridesim.sim.config import SimConfig
from ridesim.sim.simulate import simulate
from ridesim.summary import study_objectives
from ridesim.tyre import DEFAULT, ringmap
from roads.obstacles import obstacle

CRITERIA = ("f1", "f2", "f5", "f6", "f9", "f10")


@pytest.fixture(scope="module")
def vehicle():
    return ridesim.load_vehicle("baseline")


@pytest.fixture(scope="module")
def bump():
    return ridesim.build_road("bump")


def objectives(vehicle, road, **settings):
    cfg = SimConfig(**settings)
    result = simulate(vehicle, road, cfg)
    assert result.ok, result.error
    return study_objectives(result, vehicle, cfg)[0], result


def converged(result):
    """The issue's convergence: force within 2 % of the map's peak, f1 within 1 % of the pass before."""
    passes = result.tyre_passes
    with_f1 = [p for p in passes if p["f1"] is not None]
    return (passes[-1]["force_residual"] <= 0.02 and len(with_f1) >= 2
            and abs(with_f1[-1]["f1"] / with_f1[-2]["f1"] - 1.0) <= 0.01)


def test_map_is_the_ring_on_the_obstacle_and_the_law_beside_it(vehicle, bump):
    fmap = ringmap.obstacle_map(vehicle, bump.obstacle())
    law = ringmap.Law.of(vehicle.tyre)
    # at the map's ends the ring does not reach the obstacle: its force is the flat road's law
    # (the ring's fit to the law: within 0.5 %)
    h = fmap.radius_m - vehicle.static_tyre_deflection_m("front")
    fz, fx = fmap.force(fmap.x_m[[0, -1]], np.array([h, h]))
    np.testing.assert_allclose(fz, law.force(fmap.radius_m - h), rtol=0.005)
    assert np.all(np.abs(fx) < 0.01 * fz)
    # on the bump at that height the ring pushes up harder and back while climbing
    top = fmap.force(np.array([bump.obstacle().start_m + 0.02]), np.array([h]))
    assert top[0][0] > 1.5 * fz[0] and top[1][0] < 0.0


def test_ringmap_converges_at_30_kmh(vehicle, bump):
    _, result = objectives(vehicle, bump, speed_kmh=30, tyre_model="ringmap")
    assert converged(result), result.tyre_passes
    assert result.effective_road is not None


@pytest.mark.slow
@pytest.mark.parametrize("speed", [30, 45, 60])
@pytest.mark.parametrize("shape", ["trapezoid", "cleat"])
def test_ringmap_converges(vehicle, speed, shape):
    road = ridesim.build_road("bump", bump=obstacle(shape))
    _, result = objectives(vehicle, road, speed_kmh=speed, tyre_model="ringmap")
    assert converged(result), result.tyre_passes


def test_default_is_within_ten_percent_of_ringmap_at_30_kmh(vehicle, bump):
    assert DEFAULT == "ringmap1"
    ref, _ = objectives(vehicle, bump, speed_kmh=30, tyre_model="ringmap")
    got, result = objectives(vehicle, bump, speed_kmh=30, tyre_model=DEFAULT)
    for f in CRITERIA:
        assert got[f] == pytest.approx(ref[f], rel=0.10), f
    # measured: within 2 %; its own check says how far its force is from the map's on its path
    assert result.tyre_passes[-1]["force_residual"] < 0.1


def test_a_road_without_an_obstacle_is_the_cams(vehicle):
    road = ridesim.build_road("random", length_m=60.0, iso_class="C")
    ra = simulate(vehicle, road, SimConfig(speed_kmh=50, tyre_model="ringmap1", duration_s=2.0))
    rb = simulate(vehicle, road, SimConfig(speed_kmh=50, tyre_model="cam", duration_s=2.0))
    assert ra.ok and rb.ok and ra.signals.keys() == rb.signals.keys()
    for key in ra.signals:
        np.testing.assert_array_equal(ra.signals[key], rb.signals[key], err_msg=key)


@pytest.mark.parametrize("model", ["cam", "ringmap1"])
def test_fore_aft_force_is_zero_on_a_flat_road(vehicle, model):
    road = ridesim.build_road("flat", length_m=100.0)
    on = simulate(vehicle, road, SimConfig(speed_kmh=50, tyre_model=model, duration_s=2.0, tyre_fore_aft=True))
    off = simulate(vehicle, road, SimConfig(speed_kmh=50, tyre_model=model, duration_s=2.0))
    for key in on.signals:
        np.testing.assert_array_equal(on.signals[key], off.signals[key], err_msg=key)


def test_fore_aft_force_pushes_the_hub_back_on_the_climb(vehicle, bump):
    """With the tilt the tendon carries the map's Fx: the converged run applies it."""
    _, result = objectives(vehicle, bump, speed_kmh=30, tyre_model="ringmap", tyre_fore_aft=True)
    assert converged(result), result.tyre_passes
    plain, _ = objectives(vehicle, bump, speed_kmh=30, tyre_model="ringmap")
    with_fx, _ = objectives(vehicle, bump, speed_kmh=30, tyre_model="ringmap", tyre_fore_aft=True)
    assert with_fx["f1"] != plain["f1"]


def test_bad_tyre_choices_exit_2_naming_what_is_allowed(tmp_path):
    runner = CliRunner()
    for args, allowed in ((["--tyre-structure", "ring", "--tyre-model", "ringmap"], "use --tyre-structure tendon"),
                          (["--tyre-model", "contact", "--tyre-fore-aft"], "only with a road-following model"),
                          (["--set", "tyre.belt_frequency_hz=5", "--tyre-model", "ring"], "belt_frequency_hz")):
        result = runner.invoke(app, ["run", *args, "--out", str(tmp_path / "x")])
        assert result.exit_code == 2 and allowed in result.output, (args, result.output)
        assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not (tmp_path / "x").exists()
