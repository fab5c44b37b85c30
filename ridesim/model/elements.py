"""The suspension's force elements as native MuJoCo elements: each table is a sum of
force-clamped affine actuators (``biastype="affine"``, ``forcerange``) on the element's joint
or tendon, plus the element's own passive stiffness or damping.

Why this mechanism: a piecewise-linear curve is exactly a sum of clamped linear terms, so the
model reproduces the table at every point and between them, with no fit; the terms run inside
``mujoco.rollout`` (no Python per step); a clamped term drops out of the implicit integrator's
velocity derivative (measured: the ``implicitfast`` step of a clamped velocity term is exact),
while an unclamped one is integrated implicitly like passive damping, so the stiff low-speed
slope of a digressive damper stays stable at the run's step. MuJoCo's polynomial stiffness and
damping cannot take a table (nor a bump/rebound asymmetry), and a dead-band tendon gives one
kink, not a curve.

Decompositions (x >= 0 along each branch, table points (x_i, F_i), segment slopes s_1..s_n):
- damper: the signed force F(v) (v the compression velocity) = c v + sum_k d_k clamp(v, -a_k, b_k)
  + ramps: the slope's falls (a digressive damper's knees) are stacked as layers d_k, each
  saturating at one bump knee b_k and one rebound knee a_k, so every term is active around rest
  and none switches there (the steady start's linearisation is smooth at rest); a rising slope
  is a ramp from its knee; every term is a damping (MuJoCo 4 zeroes a positive velocity bias);
- spring / stop F(x) = s_1 max(0, x) + sum_{i<n} (s_{i+1} - s_i) max(0, x - x_i): ramps, each a
  length term clamped to one sign; a spring's first slope is its passive stiffness;
- a stop's damping is added to its first ramp before the clamp (so it can only push; it starts
  up to c v / s_1 before contact when the wheel closes in fast, the price of staying affine: a sum
  of clamped affine terms has whole lines in (x, v) as kinks, so one that is zero over the free
  gap has no velocity term anywhere; docs/vehicles.md).
Stops act on the corner's wheel-travel tendon, from the hub to an anchor on the body
``TRAVEL_ANCHOR_M`` above the design wheel centre, with gear -1: the actuator's length is the
wheel's travel from the design pose (relative to the body, along its z, exact to the path's
sideways and fore-aft offsets squared over twice the anchor's height: below 1e-6 m), and its
force is the force on the wheel centre along the body's z. The force's line runs through the hub,
so the body takes it there, as from a strut. (The rigid travel limits, a last stop far beyond
the tables, stay on the arm hinge through its gear at the design pose.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ridesim.names import corner_part
from ridesim.params.elements import DamperCurve, SpringCurve, Stop, slopes

FORCE_BOUND_N = 1.0e9  # the open side of a one-sided clamp: far beyond any suspension force
LAST_STOP_MARGIN_M = 0.03  # the rigid travel limit this far past a stop table's last point
TRAVEL_ANCHOR_M = 100.0  # the wheel-travel tendon's body end this far above the design wheel centre
TRAVEL = "wheel_travel"  # the wheel-travel tendon (a corner part); its anchor site is TRAVEL_anchor
JOUNCE, REBOUND = "jounce_bumper", "rebound_stop"


@dataclass(frozen=True)
class Term:
    """One force-clamped affine actuator: force = clamp(b0 + b1 L + b2 dL/dt, lo, hi), L the
    actuator length (gear times the joint coordinate, or the tendon length)."""

    name: str
    target: str  # "joint" or "tendon"
    element: str  # its MJCF name
    bias: tuple[float, float, float]
    range: tuple[float, float]
    gear: float = 1.0
    group: str = ""  # damper, spring, jounce_bumper or rebound_stop

    def force_n(self, length, velocity) -> np.ndarray:
        """The term's force at actuator length(s) and velocity(ies) (what MuJoCo computes)."""
        b0, b1, b2 = self.bias
        return np.clip(b0 + b1 * np.asarray(length, float) + b2 * np.asarray(velocity, float), *self.range)


def _one_sided(value_sign: float) -> tuple[float, float]:
    return (0.0, FORCE_BOUND_N) if value_sign > 0 else (-FORCE_BOUND_N, 0.0)


def _rectangles(knots: list[float], values: list[float]) -> tuple[float, list[tuple[float, float, float]]]:
    """A step function (``values`` on the intervals between ``knots``, the outer ones unbounded)
    as a floor plus rectangles: (floor, [(height, left, right)]) with slope = floor + the sum of
    the heights of the rectangles over it (the layers of a histogram; identical spans merged)."""
    floor = min(values)
    levels = sorted(set(values))
    edges = [-math.inf, *knots, math.inf]
    spans: dict[tuple[float, float], float] = {}
    for lo, hi in zip(levels, levels[1:]):
        i = 0
        while i < len(values):
            if values[i] >= hi:
                j = i
                while j + 1 < len(values) and values[j + 1] >= hi:
                    j += 1
                key = (edges[i], edges[j + 1])
                spans[key] = spans.get(key, 0.0) + (hi - lo)
                i = j + 1
            else:
                i += 1
    return floor, [(h, a, b) for (a, b), h in spans.items()]


def damper_terms(curve: DamperCurve, corner: str, target: str, element: str) -> tuple[float, list[Term]]:
    """(passive damping along the element, N s/m; its clamped terms) of a table damper.

    The signed force F(v) (v = -dL/dt the compression velocity; the element's length L rises in
    extension; F + resisting bump) has a slope that is a step function over v, bump knees at +v_i,
    rebound knees at -u_j. It is written as a floor (the passive damping, the lowest slope) plus
    rectangles, each a damping term d clamp(v, a, b) shifted to give no force at rest: a term
    whose span holds v = 0 is active around rest, so none switches there unless the branches'
    first slopes differ; every term damps (MuJoCo 4 zeroes a positive velocity bias)."""
    sb, sr = slopes(curve.bump), slopes(curve.rebound)
    scale = max(float(np.max(np.abs(sb))), float(np.max(np.abs(sr))), 1.0)
    knees_b = [p[0] for p in curve.bump[1:-1]]
    knees_r = [p[0] for p in curve.rebound[1:-1]]
    knots = [-u for u in knees_r[::-1]] + [0.0] + knees_b
    values = [float(r) for r in sr[::-1]] + [float(b) for b in sb]
    # merge equal neighbours (a collinear point, the two first slopes alike): fewer terms, no kink
    merged_k, merged_v = [], [values[0]]
    for k, val in zip(knots, values[1:]):
        if abs(val - merged_v[-1]) <= 1e-9 * scale:
            continue
        merged_k.append(k)
        merged_v.append(val)
    floor, rects = _rectangles(merged_k, merged_v)
    terms = []
    for d, a, b in rects:
        c = min(max(0.0, a), b)  # the span's value at rest: the term gives no force at rest
        lo = -FORCE_BOUND_N if a == -math.inf else d * (a - c)
        hi = FORCE_BOUND_N if b == math.inf else d * (b - c)
        # along L: force = clamp(d (v - c), lo, hi), v = -dL/dt
        terms.append(Term(corner_part(corner, f"damper_{len(terms)}"), target, element, (-d * c, 0.0, -d),
                          (float(lo), float(hi)), group="damper"))
    return max(floor, 0.0), terms


def spring_terms(curve: SpringCurve, corner: str, target: str, element: str, free_length_m: float
                 ) -> tuple[float, list[Term]]:
    """(passive stiffness, N/m; the ramps) of a progressive spring of free length ``free_length_m``
    (a joint spring: the joint coordinate at which the spring is free)."""
    s = slopes(curve.points)
    xs = [p[0] for p in curve.points[1:]]
    terms = []
    for i in range(len(s) - 1):
        e = float(s[i + 1] - s[i])  # force e max(0, x - x_i), x = L_free - L, pushing (+ along L)
        if e == 0.0:
            continue
        terms.append(Term(corner_part(corner, f"spring_{len(terms)}"), target, element,
                          (e * (free_length_m - xs[i]), -e, 0.0), _one_sided(e), group="spring"))
    return float(s[0]), terms


def stop_terms(stop: Stop, which: str, corner: str, travel_tendon: str) -> list[Term]:
    """The ramps of a jounce bumper (``which`` = JOUNCE) or a rebound stop on the wheel-travel
    tendon.

    In the wheel travel z (+ jounce), the force on the wheel (+ up) is a bumper's -F(z - gap) in
    jounce, a rebound stop's +F(-z - gap) in rebound; the actuator's length is z - TRAVEL_ANCHOR_M
    (gear -1 on the tendon of length TRAVEL_ANCHOR_M - z), so each term's bias is shifted by it."""
    s = slopes(stop.points)
    offsets = [stop.gap_m] + [stop.gap_m + p[0] for p in stop.points[1:-1]]
    increments = [float(s[0])] + [float(s[i + 1] - s[i]) for i in range(len(s) - 1)]
    sign = -1.0 if which == JOUNCE else 1.0  # direction of the stop's force along z
    terms = []
    for i, (z0, e) in enumerate(zip(offsets, increments)):
        if e == 0.0:
            continue
        damping = stop.damping_n_s_per_m if i == 0 else 0.0
        if which == JOUNCE:  # force -e max(0, z - z0) - c dz/dt
            bias = (e * (z0 - TRAVEL_ANCHOR_M), -e, -damping)
        else:  # force e max(0, -z - z0) - c dz/dt
            bias = (-e * (z0 + TRAVEL_ANCHOR_M), -e, -damping)
        terms.append(Term(corner_part(corner, f"{which}_{len(terms)}"), "tendon", travel_tendon, bias,
                          _one_sided(sign * e), gear=-1.0, group=which))
    return terms


def rigid_limits(axle) -> tuple[float, float]:
    """(jounce, rebound) wheel travel of the rigid joint limits: the axle's travel, or a stop
    table's reach plus a margin where the axle has that stop (a last stop far beyond it)."""
    jounce, rebound = axle.limit_travel_m, axle.rebound_travel_m
    if axle.jounce_bumper is not None:
        jounce = max(jounce, axle.jounce_bumper.reach_m) + LAST_STOP_MARGIN_M
    if axle.rebound_stop is not None:
        rebound = max(rebound, axle.rebound_stop.reach_m) + LAST_STOP_MARGIN_M
    return jounce, rebound


def stop_sensor(term: Term) -> str:
    """Name of the actuator-force sensor of a stop term."""
    return f"{term.name}_frc"


def travel_tendon(axle, corner: str, wheel_in_body) -> dict | None:
    """Template context of a corner's wheel-travel tendon (None where the axle has no stop):
    its MJCF name, its anchor site's name and position in the body frame."""
    if axle.jounce_bumper is None and axle.rebound_stop is None:
        return None
    anchor = np.asarray(wheel_in_body, dtype=float) + [0.0, 0.0, TRAVEL_ANCHOR_M]
    name = corner_part(corner, TRAVEL)
    return {"name": name, "anchor": f"{name}_anchor", "anchor_pos": anchor}


def corner_terms(axle, corner: str, suspension, spring_free_length: float) -> tuple[float, float, list[Term]]:
    """(passive spring rate, passive damping, the clamped terms) of one corner's elements."""
    damper_el, spring_el = suspension.damper, suspension.spring
    rate, damping, terms = axle.spring_rate_n_per_m, axle.damper_n_s_per_m, []
    if axle.table_damper is not None:
        damping, t = damper_terms(axle.table_damper, corner, damper_el.kind, damper_el.name(corner))
        terms += t
    if axle.spring is not None:
        rate, t = spring_terms(axle.spring, corner, spring_el.kind, spring_el.name(corner), spring_free_length)
        terms += t
    for which in (JOUNCE, REBOUND):
        stop = getattr(axle, which)
        if stop is not None:
            terms += stop_terms(stop, which, corner, corner_part(corner, TRAVEL))
    return rate, damping, terms


def stop_forces(m, sensordata: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Per corner and stop (JOUNCE, REBOUND) the stop's force at the wheel centre (N, >= 0) over
    the rows of ``sensordata`` (steps x nsensordata), from the stop terms' force sensors; corners
    without a stop are left out."""
    import mujoco

    out: dict[str, dict[str, np.ndarray]] = {}
    for i in range(m.nsensor):
        if m.sensor_type[i] != mujoco.mjtSensor.mjSENS_ACTUATORFRC:
            continue
        name = m.sensor(i).name
        corner, _, rest = name.partition("_")
        which = JOUNCE if rest.startswith(JOUNCE) else REBOUND if rest.startswith(REBOUND) else None
        if which is None:
            continue
        col = np.abs(sensordata[:, int(m.sensor_adr[i])])
        group = out.setdefault(corner, {})
        group[which] = group[which] + col if which in group else col.copy()
    return out


def stop_summary(forces: dict[str, dict[str, np.ndarray]], dt: float) -> dict[str, dict[str, dict]]:
    """summary.json's ``stops``: per corner and stop the time on it (s: force above zero) and
    the peak force (N)."""
    return {c: {which: {"time_on_s": float(np.count_nonzero(f > 0.0) * dt), "peak_force_n": float(f.max(initial=0.0))}
                for which, f in groups.items()} for c, groups in forces.items()}


def spring_tangent_n_per_m(axle, static_force_n: float) -> float:
    """The spring's rate along its axis at the static pose (what a linear model takes): a table's
    slope at the static compression (the segment above it at a point), the linear rate otherwise;
    a top mount, in series with the strut, softens it to k k_m / (k + k_m)."""
    k = axle.spring_rate_n_per_m
    if axle.spring is not None:
        x = axle.spring.compression_m(static_force_n)
        pts = np.asarray(axle.spring.points, dtype=float)
        s = slopes(pts)
        k = float(s[min(int(np.searchsorted(pts[1:, 0], x, side="right")), len(s) - 1)])
    mount = getattr(axle, "top_mount", None)
    if mount is not None:
        k = k * mount.stiffness_n_per_m / (k + mount.stiffness_n_per_m)
    return k


def damper_tangent_n_s_per_m(axle) -> float:
    """The damper's coefficient at rest (what a linear model takes): a table's first slopes of
    bump and rebound averaged (a symmetric linear damper doing the same work over a small
    symmetric stroke), the linear coefficient otherwise. Valid while the damper stays below its
    first knee; above it a digressive damper gives less force than this coefficient."""
    table = axle.table_damper
    if table is None:
        return axle.damper_n_s_per_m
    return 0.5 * float(slopes(table.bump)[0] + slopes(table.rebound)[0])
