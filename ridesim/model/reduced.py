"""The reduced-coordinate corner: one hinge per wheel on the linkage's own laws.

The linkage (every link a body, its loops closed by soft equality constraints) is the
reference; its loop closures are stiff modes that need a small step. The reduced corner has
no constraint rows: a carrier body (knuckle, arms and strut lumped) on one hinge carries the
wheel. Its laws are taken from the linkage of the same car, sampled along its travel with the
body held (``sample_linkage``), and fitted (``fit_corner``):

- the hinge: the axis that best fits the wheel centre's path and the wheel's camber over the
  travel (least squares, weighted by PATH_WEIGHTS and CAMBER_WEIGHT_M_PER_RAD; the rise is the
  travel by construction), the best of three starts (``_fit_axis``);
- the spring and the damper: spatial tendons between a body point and a carrier point fitted so
  that the tendon's length follows the linkage's spring (damper) length over the travel, which
  gives the installation ratio and its change with travel (the wheel rate's preload term with
  it): laws, not parts (``_fit_tendon``);
- the masses: the links' mass is split into a carrier mass (on the lever, near the wheel) and a
  share the body holds, so that the linkage's weight-effective mass (sum m_i dz_i/dz, what the
  tyre carries) and kinetic-energy mass at the wheel centre (the wheel free to spin) are both
  kept, with the corner's mass and its fore-aft moment (the static load split). The carrier's
  own inertia is small: a lumped inertia would do for the hinge, but add to the body's pitch and
  roll inertia where the body carries the corner (on a 2 m lever, tens of kg m^2).

What is not reproduced, by construction: the knuckle's screw pitch (its translation along
the axis), the curvature of the paths beyond what one circle gives, the camber where it does
not follow the path's circle, and the links' own rotations beyond the energy they carry.
``CornerLaws.path_error`` reports the remainder.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.optimize import least_squares

from ridesim.model.kinematics import ratios_at, walk_travel
from ridesim.model.suspensions import suspension_of
from ridesim.names import CORNER_AXLE, HUB, WHEEL, corner_part

TRAVEL_MARGIN_M = 0.008  # sampled beyond the rigid travel limits (for the ratios at the ends)
TRAVEL_STEP_M = 0.004  # wheel-centre rise between samples
# weights of the hinge's fit to the wheel centre's path (x, y, z) and camber (the rise is the
# travel itself, exact by the hinge angle of each sample: _hinge_angles); the fore-aft path
# carries the obstacle's fore-aft force and the
# wheelbase change; the lateral path and the camber carry no force in a ride model (the tyre has
# no lateral force) and cannot all be had from one hinge (on the baseline MacPherson the wheel
# centre's front-view path curves with a 0.4 m radius while the camber gain is that of a 3.5 m
# swing arm), so they weigh less: 1 mrad of camber as 0.3 mm of path
PATH_WEIGHTS = np.array([1.0, 0.3, 1.0])
CAMBER_WEIGHT_M_PER_RAD = 0.3
RIDE_TRAVEL_M = 0.05  # scale of the ratio's slope in the tendon fit (a ride's travel)
TANGENT_WEIGHT = 10.0  # weight of the ratio and its slope at the design pose in the tendon fit
TENDON_PULL = 1e-4  # weight of the fitted tendon points' distance from the real mounts (m of length per m)


@dataclass(frozen=True)
class LinkageSamples:
    """One corner of the linkage along its travel (body held), in the world at the design pose."""

    travel_m: np.ndarray  # wheel-centre rise from the design pose
    hub: np.ndarray  # (n, 3) wheel-centre positions
    spin_axis: np.ndarray  # (n, 3) the wheel's spin axis (its y axis)
    spring_length: np.ndarray  # the spring element's length (a joint's coordinate)
    damper_length: np.ndarray
    weight_mass_kg: float  # at the design pose: sum m_i dz_i/dz_wheel
    kinetic_mass_kg: float  # kinetic-energy mass at the wheel centre (wheel free to spin)
    corner_mass_kg: float  # every body of the corner
    parts_com: np.ndarray  # centre of mass of the corner's bodies but the wheel, at the design pose
    knuckle_twist: tuple[np.ndarray, np.ndarray]  # (omega, velocity of the hub) per unit rise at the design pose


def sample_linkage(m: mujoco.MjModel, vehicle, corner: str, jounce_m: float, rebound_m: float) -> LinkageSamples:
    """Walk one corner of the compiled linkage ``m`` of ``vehicle`` (its linkage tier; the model
    at its design pose qpos0) from the design pose up to ``jounce_m`` and down to ``rebound_m`` of
    wheel-centre travel, closing its loops after every step, and record the wheel's pose and the
    spring and damper lengths."""
    linkage = suspension_of(vehicle, CORNER_AXLE[corner])
    hub_site = m.site(corner_part(corner, HUB)).id
    wheel = m.body(corner_part(corner, WHEEL)).id
    d = mujoco.MjData(m)

    def record(d):
        return (float(d.site_xpos[hub_site][2]), d.site_xpos[hub_site].copy(), d.xmat[wheel].reshape(3, 3)[:, 1].copy(),
                linkage.spring.length(m, d, corner), linkage.damper.length(m, d, corner))

    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    z0 = float(d.site_xpos[hub_site][2])
    rows = [record(d)]
    for sign, reach in ((1.0, jounce_m), (-1.0, rebound_m)):
        travels = [(k + 1) * TRAVEL_STEP_M for k in range(int(np.ceil(reach / TRAVEL_STEP_M)))]
        side = [record(moved) for moved, _ in walk_travel(m, vehicle, corner, travels, sign)]
        rows = (side[::-1] + rows) if sign < 0 else (rows + side)
    z, hub, spin, spring, damper = (np.array(col) for col in zip(*rows))
    r0 = ratios_at(m, vehicle, m.qpos0, corner)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, jacr, hub_site)
    bodies = [b for b in range(m.nbody) if m.body(b).name.startswith(corner + "_") and b != wheel]
    parts = sum(float(m.body_mass[b]) for b in bodies)
    parts_com = sum(float(m.body_mass[b]) * d.xipos[b] for b in bodies) / parts
    return LinkageSamples(z - z0, hub, spin, spring, damper, r0["weight_mass"], r0["kinetic_mass"],
                          parts + float(m.body_mass[wheel]), parts_com, (jacr @ r0["q"], jacp @ r0["q"]))


def _rotate(axis: np.ndarray, angle: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rodrigues' rotation of ``vectors`` (n, 3) by ``angle`` (n,) about the unit ``axis``."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return vectors * c + np.cross(axis, vectors) * s + np.outer(vectors @ axis, axis) * (1.0 - c)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _hinge_angles(point, axis, s: LinkageSamples, i0: int) -> np.ndarray:
    """The hinge angle of each sample that puts the wheel centre at the sample's height: the
    hub's height on its circle is z0 + a (cos t - 1) + b sin t, a the z of its offset from the
    axis (closed form; the root nearest the design pose, clipped where the circle does not reach)."""
    r = s.hub[i0] - point
    a = -float(np.cross(axis, np.cross(axis, r))[2])  # the z of the hub's offset from the axis
    b = float(np.cross(axis, r)[2])  # dz/dt at t = 0
    rho = np.hypot(a, b)
    phase = np.arctan2(b, a)
    # a cos t + b sin t = rho cos(t - phase) = dz + a
    c = np.clip((s.travel_m + a) / rho, -1.0, 1.0)
    roots = np.stack([phase + np.arccos(c), phase - np.arccos(c)])
    roots = (roots + np.pi) % (2 * np.pi) - np.pi
    return roots[np.argmin(np.abs(roots), axis=0), np.arange(c.size)]


def _hinge_pose(params, s: LinkageSamples, i0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wheel centres, spin axes, angles) of a hinge (params: point, direction) over the samples."""
    point, axis = params[:3], _unit(params[3:6])
    angles = _hinge_angles(point, axis, s, i0)
    hub = point + _rotate(axis, angles, np.tile(s.hub[i0] - point, (angles.size, 1)))
    return hub, _rotate(axis, angles, np.tile(s.spin_axis[i0], (angles.size, 1))), angles


def _camber_error(spin: np.ndarray, s: LinkageSamples) -> np.ndarray:
    return np.arcsin(np.clip(spin[:, 2], -1, 1)) - np.arcsin(np.clip(s.spin_axis[:, 2], -1, 1))


def _path_residual(params, s: LinkageSamples, i0: int) -> np.ndarray:
    hub, spin, _ = _hinge_pose(params, s, i0)
    err = (hub - s.hub) * PATH_WEIGHTS
    return np.concatenate([err.ravel(), CAMBER_WEIGHT_M_PER_RAD * _camber_error(spin, s)])


@dataclass(frozen=True)
class CornerLaws:
    """A reduced corner at the design pose (the template's numbers; positions relative to the
    design wheel centre, world axes) and how far it is from the linkage over the sampled travel."""

    axis_point: np.ndarray  # the point of the hinge axis nearest the wheel centre
    axis: np.ndarray  # its unit direction (signed so that a positive angle lifts the wheel)
    spring_upper: np.ndarray  # body point of the spring tendon (fitted)
    spring_lower: np.ndarray  # carrier point of the spring tendon (fitted)
    damper_upper: np.ndarray
    damper_lower: np.ndarray
    mount: np.ndarray  # the linkage's upper spring mount (a strut top mount's place)
    carrier_mass_kg: float
    carrier_com: np.ndarray
    carrier_inertia_kg_m2: float  # isotropic, about its centre of mass
    held_mass_kg: float  # the parts' mass the body holds (the unsprung mass's sprung share)
    held_com: np.ndarray
    path_error: dict = field(default_factory=dict)  # max wheel-centre (m) and camber (rad) errors, ratio errors


def _fit_axis(s: LinkageSamples, i0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(axis point, unit axis, hinge angle per sample): the hinge that best fits the path and the
    camber (PATH_WEIGHTS, CAMBER_WEIGHT_M_PER_RAD), the best of three starts: the knuckle's
    instantaneous rotation axis, a front-view and a side-view swing arm."""
    omega, v_hub = s.knuckle_twist
    w2 = float(omega @ omega)
    starts = [(s.hub[i0] + np.cross(omega, v_hub) / w2, omega / np.sqrt(w2)),
              (s.hub[i0] + [0.0, -np.sign(s.hub[i0][1]) * 2.0, 0.0], np.array([1.0, 0.0, 0.0])),
              (s.hub[i0] + [-2.0, 0.0, 0.0], np.array([0.0, 1.0, 0.0]))]
    best = None
    for point, axis in starts:
        fit = least_squares(_path_residual, np.concatenate([point, axis]), args=(s, i0), method="lm")
        best = fit if best is None or fit.cost < best.cost else best
    point, axis = best.x[:3], _unit(best.x[3:6])
    angles = _hinge_angles(point, axis, s, i0)
    # the axis point nearest the wheel centre; the axis signed so that angle rises with travel
    point = point + axis * float((s.hub[i0] - point) @ axis)
    if angles[-1] < angles[0]:
        axis, angles = -axis, -angles
    return point, axis, angles


def _tendon_lengths(upper, lower, point, axis, angles) -> np.ndarray:
    """Length of a tendon from the body point ``upper`` to the carrier point ``lower`` at each angle."""
    moved = point + _rotate(axis, angles, np.tile(lower - point, (angles.size, 1)))
    return np.linalg.norm(moved - upper, axis=1)


def _ratio_and_slope(lengths: np.ndarray, travel: np.ndarray, i: int) -> np.ndarray:
    """(ratio -dL/dz, its slope) at sample ``i`` by central differences."""
    h = 0.5 * (travel[i + 1] - travel[i - 1])
    return np.array([-(lengths[i + 1] - lengths[i - 1]) / (2 * h),
                     -(lengths[i + 1] - 2 * lengths[i] + lengths[i - 1]) / h**2])


def _fit_tendon(upper: np.ndarray, lower: np.ndarray, lengths: np.ndarray, point, axis, angles, i0: int,
                travel: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(body point, carrier point) of a tendon whose length changes as ``lengths`` over the
    travel ``inside``, with the ratio and its slope at the design pose exact (the static wheel
    rate and its preload term: the linear model's tangent), started from the linkage's mounts
    and drawn to them by a weak term (so the answer is unique). A hinge's carrier rotates little,
    so a tendon between the real mounts changes its ratio little with travel; the fitted points
    lie where the tendon's own rotation gives the linkage's ratio change (metres away: the tendon
    is a law, not a part; the body's loads do not depend on where it lies, as the carrier passes
    its force to the hinge)."""
    target = lengths - lengths[i0]
    tangent = _ratio_and_slope(lengths, travel, i0)
    start = np.concatenate([upper, lower])

    def residual(x):
        length = _tendon_lengths(x[:3], x[3:], point, axis, angles)
        exact = (_ratio_and_slope(length, travel, i0) - tangent) * [1.0, RIDE_TRAVEL_M]
        return np.concatenate([(length - length[i0] - target)[inside], TANGENT_WEIGHT * exact,
                               TENDON_PULL * (x - start)])

    x = least_squares(residual, start, method="lm").x
    return x[:3], x[3:]


def fit_corner(s: LinkageSamples, spring_points: tuple[np.ndarray, np.ndarray],
               damper_points: tuple[np.ndarray, np.ndarray], wheel_mass_kg: float, wheel_inertia_perp: float,
               travel_m: tuple[float, float]) -> CornerLaws:
    """The reduced corner fitted to the samples. ``spring_points`` and ``damper_points`` are the
    linkage's (upper on the body, lower on the moving side) at the design pose; the errors are
    reported over ``travel_m`` = (rebound, jounce) of wheel travel."""
    i0 = int(np.argmin(np.abs(s.travel_m)))
    inside = (s.travel_m >= -travel_m[0] - 1e-9) & (s.travel_m <= travel_m[1] + 1e-9)
    point, axis, angles = _fit_axis(s, i0)
    tendons = {}
    for key, (upper, lower), lengths in (("spring", spring_points, s.spring_length),
                                         ("damper", damper_points, s.damper_length)):
        tendons[key] = _fit_tendon(np.asarray(upper, float), np.asarray(lower, float), lengths, point, axis, angles,
                                   i0, s.travel_m, inside)
    # masses at the design pose: a carrier point r moves with v = gain axis x (r - point) per unit rise
    hub = s.hub[i0]
    gain = float(np.gradient(angles, s.travel_m)[i0])  # hinge angle per wheel rise
    v_hub = np.cross(axis * gain, hub - point)
    # the masses, as a lumped unsprung mass and its sprung share: the carrier (its centre of mass
    # on the line from the axis to the wheel centre, at a share s of the lever, so it moves at s
    # per unit wheel rise) and a part of the parts' mass held by the body, m_c s = W - m_w and
    # m_c s^2 = K - m_w (W, K the linkage's weight and kinetic-energy masses beyond the wheel's);
    # the held part sits where the corner's fore-aft moment stays (the static load split)
    foot = point + axis * float((hub - point) @ axis)
    weight_rest = s.weight_mass_kg - wheel_mass_kg * v_hub[2]
    kinetic_rest = s.kinetic_mass_kg - wheel_mass_kg * float(v_hub @ v_hub) - wheel_inertia_perp * gain**2
    parts = s.corner_mass_kg - wheel_mass_kg
    share = float(np.clip(kinetic_rest / weight_rest / float(v_hub @ v_hub), 0.05, 1.0)) if weight_rest > 0 else 1.0
    mass = float(np.clip(weight_rest / (share * v_hub[2]), 0.0, parts))
    com = foot + share * (hub - foot)
    held = parts - mass
    held_com = s.parts_com.copy()
    if held > 1e-9:
        held_com[0] = (parts * s.parts_com[0] - mass * com[0]) / held
    inertia = 1e-3 * max(mass, 1e-3)  # small: a carrier of about 3 cm gyration radius
    kinetic_error = float(mass * share**2 * (v_hub @ v_hub) - kinetic_rest)
    # the remaining errors over the travel
    hub_r, spin_r, _ = _hinge_pose(np.concatenate([point, axis]), s, i0)
    err = np.abs(hub_r - s.hub)[inside]
    errors = {"travel_m": [-float(travel_m[0]), float(travel_m[1])],
              "wheel_centre_m": float(np.max(np.linalg.norm(err, axis=1))),
              "fore_aft_m": float(err[:, 0].max()), "lateral_m": float(err[:, 1].max()),
              "vertical_m": float(err[:, 2].max()),
              "camber_rad": float(np.max(np.abs(_camber_error(spin_r, s)[inside]))),
              "kinetic_mass_kg": kinetic_error + inertia * gain**2}
    for key, lengths in (("spring", s.spring_length), ("damper", s.damper_length)):
        linkage = -np.gradient(lengths, s.travel_m)
        reduced = -np.gradient(_tendon_lengths(*tendons[key], point, axis, angles), s.travel_m)
        # relative to the ratio at the design pose, over the travel
        errors[f"{key}_ratio"] = float(np.max(np.abs(reduced - linkage)[inside]) / abs(linkage[i0]))
    (su, sl), (du, dl) = tendons["spring"], tendons["damper"]
    return CornerLaws(point - hub, axis, su - hub, sl - hub, du - hub, dl - hub, np.asarray(spring_points[0]) - hub,
                      mass, com - hub, inertia, held, held_com - hub, errors)
