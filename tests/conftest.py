"""Shared fixtures: built cars are cached per (preset, scale) because building takes ~0.3 s."""

from __future__ import annotations

import functools
import os

import mujoco
import numpy as np
import pytest

from ridesim.model.build import build_car, flat_road_ctrl
from ridesim.params import load_vehicle


@functools.lru_cache(maxsize=16)
def cached_car(preset: str = "baseline", scale: tuple = ()):
    return build_car(load_vehicle(preset, scale=dict(scale)))


@pytest.fixture(scope="session")
def baseline_car():
    return cached_car("baseline")


def step_flat(car, seconds: float):
    """Step a car at rest on a flat road; returns the data and the per-step sensor log."""
    m = car.model
    d = mujoco.MjData(m)
    d.qpos[:] = car.qpos_eq
    d.ctrl[:] = flat_road_ctrl(m, car.vehicle)
    log = []
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
        log.append(d.sensordata.copy())
    return d, np.array(log)


@pytest.fixture(scope="session", autouse=True)
def _work_in_a_temporary_folder(tmp_path_factory):
    """Run every test (and the subprocesses it starts) outside the repository, so nothing a
    run leaves in its working folder (MUJOCO_LOG.TXT on a warning) lands in the checkout."""
    old = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    # the ring maps' disk cache: one per test session, shared with the subprocesses (a developer's
    # own RIDESIM_CACHE_DIR is kept)
    os.environ.setdefault("RIDESIM_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    yield
    os.chdir(old)


# The ring maps of the default tyre that the default suite needs (10-40 s a map), in the order it first
# needs them: the study's bump (the README's example and most runs), the 10 mm half-sine 0.5 m long
# (tests/test_linear, tests/test_screen) and the 100 mm cleat (tests/test_suspension_elements,
# tests/test_tyre_models).
PREFETCHED_MAPS = (
    {"course": "bump"},
    {"course": "bump", "iso_class": "none", "bump_shape": "half_sine", "bump_height_m": 0.01, "bump_base_m": 0.5},
    {"course": "bump", "iso_class": "none", "bump_shape": "cleat", "bump_height_m": 0.10, "bump_base_m": 0.1},
)
_PREFETCH = """
import json, sys
import ridesim
from ridesim.tyre.ringmap import obstacle_map
vehicle = ridesim.load_vehicle("baseline")
for road in json.loads(sys.argv[1]):
    obstacle_map(vehicle, ridesim.build_road(road.pop("course"), **road).obstacle())
"""


@pytest.fixture(scope="session", autouse=True)
def _ring_maps_in_the_background(_work_in_a_temporary_folder):
    """Compute PREFETCHED_MAPS into the session's cache in a process of their own, on the second core
    while the first tests run. A test that needs a map first waits on the cache's lock for it and
    reads it (ridesim.io.cache), so each map is still computed once, by the same code; a map the
    process has not made by then (or fails to make) the test computes itself."""
    import json
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", _PREFETCH, json.dumps(PREFETCHED_MAPS)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    yield
    if proc.poll() is None:  # a short session: the maps are not needed
        proc.kill()
    proc.wait()
