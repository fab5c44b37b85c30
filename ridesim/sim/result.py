"""What a run returns: the signals (names per docs/contract.md#signals), the checks and what replay needs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ridesim import comfort
from ridesim.model.build import BuiltCar


@dataclass(kw_only=True)
class SimResult:
    """Signals (names per docs/contract.md#signals) and what the post-processing needs."""

    ok: bool
    error: str | None
    signals: dict[str, np.ndarray]
    fs_hz: float
    timing: comfort.BumpTiming | None
    static_loads_n: dict[str, float]
    wall_time_s: float
    build_time_s: float
    steps: int
    placement: dict = field(default_factory=dict)
    poses: dict[str, np.ndarray] = field(default_factory=dict)  # for replay: qpos at ~100 Hz
    car: BuiltCar | None = None
    # per corner: longest_s and total_s with no tyre load, max_gap_m above the road while in the air
    lift_off: dict[str, dict[str, float]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)  # what a user should know (the tyre model's range)
    # an iterated tyre model (ringmap): per pass its force residual, the map's peak and f1
    tyre_passes: list[dict] | None = None
    # an iterated tyre model: the effective road it converged to, per corner at every step (road
    # coordinates), what a linear model of the same run feels (ridesim.optimize.screen)
    effective_road: dict[str, np.ndarray] | None = None
    # per corner and stop (jounce_bumper, rebound_stop): its force at the wheel over the record (N),
    # for cars with stop tables (ridesim.model.elements); empty otherwise
    stop_forces: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    stops: dict[str, dict[str, dict]] = field(default_factory=dict)  # summary.json's "stops" (full rate)


def failure(reason: str, **kw) -> SimResult:
    """A failed run: no signals, the reason in words."""
    return SimResult(ok=False, error=reason, signals={}, fs_hz=kw.get("fs", 0.0), timing=None, static_loads_n={},
                     wall_time_s=kw.get("wall", 0.0), build_time_s=kw.get("build", 0.0), steps=kw.get("steps", 0),
                     placement=kw.get("placement", {}), car=kw.get("car"))
