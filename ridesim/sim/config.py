"""Run settings of the runner (SimConfig) and their allowed ranges."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ridesim.errors import InputError
from ridesim.tyre import DEFAULT, tyre_model

STARTS = ("auto", "steady", "static")
# the unrecorded lead of each start when ``lead_s`` is not given (docs/validation.md, tests/test_steady_start.py)
DEFAULT_LEAD_S = {"static": 1.0, "steady": 0.1}


@dataclass(frozen=True)
class SimConfig:
    """Run settings (all SI but the speed); ``validate()`` names a bad field and its range."""

    speed_kmh: float = 30.0
    timestep_s: float = 0.001
    output_rate_hz: float = 1000.0
    tyre_model: str = DEFAULT
    # how a run starts: "steady" (the linearised multibody car's state after the road's history,
    # Wk filters included; ridesim.sim.steady), "static" (static equilibrium at speed), "auto"
    # (steady where the tyre model supports it, else static)
    start: str = "auto"
    # the obstacle's fore-aft force at the hub: the tyre force along the normal of the effective
    # road (cam, rig: its slope) or the ring's own Fx (ringmap). Off: the force is vertical, as
    # in the study; docs/tyres.md measures what it changes (the rigid links carry it to the body)
    tyre_fore_aft: bool = False
    lead_s: float | None = None  # simulated before recording starts (None: DEFAULT_LEAD_S of the start)
    pre_s: float = 1.0  # recorded before the front tyre meets the bump (at least 1.2 x MGlob)
    post_s: float = 2.0  # recorded after the rear tyre has left the bump
    duration_s: float | None = None  # random/flat courses: recorded time (default: the road)
    # lift-off is an event, recorded per wheel (summary.json lift_off); only a wheel off the road
    # longer than this divergence bound fails the run: a second in the air is a free fall of
    # 4.9 m, the car thrown off the road, which a ride run does not model (on the study's 60 mm
    # bump the heaviest corners fly 0.12-0.3 s)
    max_airborne_s: float = 1.0
    max_speed_error: float = 0.01
    max_wall_s: float = 120.0  # a run still going after this much wall time fails (never hangs)

    def validate(self) -> SimConfig:
        """Check every setting against its allowed range; returns self."""
        checks = [
            ("speed_kmh", self.speed_kmh, 5.0, 150.0),
            ("timestep_s", self.timestep_s, 1e-5, 0.004),
            # >= 1 kHz keeps the digital Wk filter within 2 % to 63 Hz; 250 Hz is its minimum
            ("output_rate_hz", self.output_rate_hz, 250.0, 10000.0),
            ("lead_s", self.lead, 0.0, 30.0),
            ("pre_s", self.pre_s, 0.1, 30.0),
            ("post_s", self.post_s, 0.1, 30.0),
            ("max_airborne_s", self.max_airborne_s, 0.0, 10.0),
            ("max_speed_error", self.max_speed_error, 1e-4, 1.0),
            ("max_wall_s", self.max_wall_s, 0.01, 86400.0),
        ]
        for name, value, lo, hi in checks:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                raise InputError(f"{name} = {value}: allowed range [{lo}, {hi}]")
        if self.duration_s is not None and not (0.5 <= self.duration_s <= 3600):
            raise InputError(f"duration_s = {self.duration_s}: allowed range [0.5, 3600] s")
        model = tyre_model(self.tyre_model)  # InputError names the allowed models and pairs
        if not isinstance(self.tyre_fore_aft, bool):
            raise InputError(f"tyre_fore_aft = {self.tyre_fore_aft!r}: allowed true or false")
        if self.tyre_fore_aft and not model.enveloping.road_following:
            raise InputError(f"tyre_fore_aft: the {model.name!r} tyre model has MuJoCo's contact, whose force "
                             "already has its fore-aft part (allowed only with a road-following model)")
        if self.start not in STARTS:
            raise InputError(f"start: {self.start!r} unknown (allowed {', '.join(STARTS)})")
        if self.start == "steady" and not model.steady_start:
            raise InputError(f"start = 'steady': the {self.tyre_model!r} tyre model starts from static "
                             f"equilibrium only (use start = 'static' or 'auto')")
        ratio = 1.0 / (self.timestep_s * self.output_rate_hz)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise InputError(
                f"timestep_s = {self.timestep_s}: must divide the output period 1/{self.output_rate_hz} s"
            )
        return self

    @property
    def speed_mps(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def resolved_start(self) -> str:
        """The start a run uses: ``start``, with "auto" resolved by the tyre model."""
        if self.start != "auto":
            return self.start
        try:
            return "steady" if tyre_model(self.tyre_model).steady_start else "static"
        except InputError:  # not validated yet: validate() names the field
            return "static"

    @property
    def lead(self) -> float:
        """The unrecorded lead, s: ``lead_s``, or the start's default (DEFAULT_LEAD_S)."""
        return DEFAULT_LEAD_S.get(self.resolved_start, 1.0) if self.lead_s is None else self.lead_s

    def to_dict(self) -> dict:
        """The settings as a plain dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> SimConfig:
        """Settings from a stored dict (summary.json ``sim.config``); unknown keys are refused."""
        if not isinstance(data, dict):
            raise InputError("sim.config: expected a table of settings")
        known = set(cls.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise InputError(f"sim.config: unknown settings {sorted(unknown)} (allowed {sorted(known)})")
        if "start" not in data:  # stored before the steady start existed: those runs started static
            data = {**data, "start": "static"}
        return cls(**data)
