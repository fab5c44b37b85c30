"""Suspension force elements as tables: damper curves, progressive springs, jounce bumpers and
rebound stops, and the two compliances (strut top mount, wheel recession).

A table is a list of ``[x, force]`` points (TOML arrays, or a CSV read by ridesim.params.load).
Each is interpolated piecewise-linearly through its points (monotone: it keeps the table's
monotonicity, with no overshoot between points) and extrapolated linearly from its last
segment, which is exactly what the MuJoCo realisation computes (ridesim.model.elements: a
sum of force-clamped affine terms). Signs: every table is written with positive numbers; the
branch says the direction (a damper's ``bump`` is compression, ``rebound`` extension).

Frames and units: a damper's velocity is the rate of change of its own length (m/s, along its
axis; the strut axis on a MacPherson), its force along that axis (N). A spring's deflection is
its compression from its free length along its axis. A stop's deflection is the wheel centre's
vertical travel beyond the stop's free gap, measured from the static pose (jounce for the
bumper, rebound for the rebound stop), and its force acts at the wheel centre (N): a stop is
given as a kinematics-and-compliance rig measures it at the wheel.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Point = tuple[Annotated[float, Field(allow_inf_nan=False)], Annotated[float, Field(allow_inf_nan=False)]]
MAX_POINTS = 64  # a dyno sheet has 10-20 points


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _check_points(points: list[Point], x_name: str, *, strict_force: bool = False) -> list[Point]:
    """At least two points, x >= 0 rising strictly, force >= 0 and not falling; the origin first.

    The table is returned with the origin (0, 0) in front when its first x is above 0."""
    if len(points) < 2:
        raise ValueError(f"needs at least two [{x_name}, force] points, got {len(points)}")
    if len(points) > MAX_POINTS:
        raise ValueError(f"at most {MAX_POINTS} points, got {len(points)}")
    xs = [p[0] for p in points]
    fs = [p[1] for p in points]
    if min(xs) < 0.0:
        raise ValueError(f"{x_name} must be >= 0 (the branch gives the direction), got {min(xs)!r}")
    if min(fs) < 0.0:
        bad = next(p for p in points if p[1] < 0.0)
        raise ValueError(f"force of the wrong sign at {list(bad)}: forces are >= 0 on every branch (the "
                         "branch gives the direction)")
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ValueError(f"not monotone in {x_name}: {x_name} must rise strictly from point to point ({xs})")
    if any(b < a for a, b in zip(fs, fs[1:])):
        raise ValueError(f"force falls with {x_name} ({fs}): a table's force must not fall")
    if strict_force and any(b <= a for a, b in zip(fs, fs[1:])):
        raise ValueError(f"force must rise strictly with {x_name} ({fs})")
    if xs[0] == 0.0 and fs[0] != 0.0:
        raise ValueError(f"force at {x_name} 0 must be 0, got {fs[0]!r}")
    if xs[0] > 0.0:
        points = [(0.0, 0.0), *points]
    return [(float(x), float(f)) for x, f in points]


def slopes(points) -> np.ndarray:
    """The slopes of a table's segments (force per unit x)."""
    p = np.asarray(points, dtype=float)
    return np.diff(p[:, 1]) / np.diff(p[:, 0])


def interpolate(points, x) -> np.ndarray:
    """The table at ``x`` (>= 0): piecewise linear, extrapolated from the last segment."""
    p = np.asarray(points, dtype=float)
    x = np.asarray(x, dtype=float)
    f = np.interp(x, p[:, 0], p[:, 1])
    last = slopes(p)[-1]
    return np.where(x > p[-1, 0], p[-1, 1] + last * (x - p[-1, 0]), f)


def inverse(points, force: float) -> float:
    """x where the (strictly rising) table reaches ``force`` (extrapolated beyond it)."""
    p = np.asarray(points, dtype=float)
    if force <= p[-1, 1]:
        return float(np.interp(force, p[:, 1], p[:, 0]))
    return float(p[-1, 0] + (force - p[-1, 1]) / slopes(p)[-1])


class DamperCurve(_Model):
    """A damper: ``linear`` (the axle's ``damper_n_s_per_m``) or a force-velocity ``table``.

    ``bump`` and ``rebound``: [velocity m/s, force N] points, both positive (compression and
    extension of the damper). ``file``: the CSV the table was read from (velocity signed, + bump,
    - rebound; force signed alike), recorded only.
    """

    kind: Literal["linear", "table"] = "table"
    bump: list[Point] | None = None
    rebound: list[Point] | None = None
    file: str | None = None

    @field_validator("bump", "rebound")
    @classmethod
    def _table(cls, v):
        return None if v is None else _check_points(v, "velocity")

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "table" and (self.bump is None or self.rebound is None):
            raise ValueError("a table damper needs both a bump and a rebound table (or a file)")
        if self.kind == "linear" and (self.bump is not None or self.rebound is not None):
            raise ValueError("a linear damper takes no table (its coefficient is damper_n_s_per_m)")
        return self

    def force_n(self, velocity_m_s, linear_n_s_per_m: float) -> np.ndarray:
        """Damper force (N, + resisting compression) at a signed velocity (+ compression)."""
        v = np.asarray(velocity_m_s, dtype=float)
        if self.kind == "linear":
            return linear_n_s_per_m * v
        return np.where(v >= 0, interpolate(self.bump, np.abs(v)), -interpolate(self.rebound, np.abs(v)))

    def scaled(self, factor: float) -> dict:
        """The table's raw dict with every force multiplied by ``factor`` (the design variable)."""
        out = self.model_dump(mode="json")
        for branch in ("bump", "rebound"):
            if out[branch] is not None:
                out[branch] = [[x, f * factor] for x, f in out[branch]]
        return out


class SpringCurve(_Model):
    """A progressive spring: [compression from free length m, force N] points (force rising).
    Below its first point's slope it is linear to the free length, and beyond its last point
    linear with the last slope; above the free length it keeps the first slope (the spring stays
    seated: a car's static preload keeps it compressed)."""

    points: list[Point]
    file: str | None = None

    @field_validator("points")
    @classmethod
    def _table(cls, v):
        return _check_points(v, "deflection", strict_force=True)

    def force_n(self, compression_m) -> np.ndarray:
        """Spring force (N, + pushing) at a compression (m) from its free length."""
        x = np.asarray(compression_m, dtype=float)
        first = slopes(self.points)[0]
        return np.where(x < 0, first * x, interpolate(self.points, np.maximum(x, 0.0)))

    def compression_m(self, force_n: float) -> float:
        """Compression that carries ``force_n`` (the static preload solved on the curve)."""
        return inverse(self.points, force_n) if force_n >= 0 else force_n / float(slopes(self.points)[0])


class Stop(_Model):
    """A jounce bumper or a rebound stop: a free gap (m of wheel travel from the static pose), then
    [deflection m, force N] points at the wheel centre, and an optional damping that acts while
    it is engaged (N s/m at the wheel)."""

    gap_m: float = Field(ge=0.0, le=0.3)
    points: list[Point]
    damping_n_s_per_m: float = Field(default=0.0, ge=0.0, le=1.0e5)
    file: str | None = None

    @field_validator("points")
    @classmethod
    def _table(cls, v):
        return _check_points(v, "deflection")

    def force_n(self, travel_m) -> np.ndarray:
        """Stop force (N, >= 0) at a wheel travel towards it (m from the static pose)."""
        x = np.asarray(travel_m, dtype=float) - self.gap_m
        return np.where(x > 0, interpolate(self.points, np.maximum(x, 0.0)), 0.0)

    @property
    def reach_m(self) -> float:
        """Travel where the table's last point lies (gap plus the last deflection)."""
        return self.gap_m + self.points[-1][0]


class TopMount(_Model):
    """A MacPherson strut top mount: a compliance along the strut axis (about vertical) in series
    with the strut, between the strut rod and the body."""

    stiffness_n_per_m: float = Field(ge=1.0e4, le=1.0e8)
    damping_n_s_per_m: float = Field(default=0.0, ge=0.0, le=1.0e5)
    mass_kg: float = Field(default=0.5, gt=0.0, le=10.0)  # inner sleeve and bearing: part of strut_rod_mass_kg


class Recession(_Model):
    """Wheel recession: a longitudinal compliance at the wheel centre (the arm bushings), a slide
    along x between the wheel carrier and the hub."""

    stiffness_n_per_m: float = Field(ge=1.0e4, le=1.0e8)
    damping_n_s_per_m: float = Field(default=0.0, ge=0.0, le=1.0e5)
