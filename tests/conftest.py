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
