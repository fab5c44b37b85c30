"""Enveloping: the road a tyre feels. One object per kind, each knowing its effective profile
of a track and what that profile depends on (its cache key).

Road-following envelopings (``point``, ``envelope``, ``cam``, ``rig``) turn a track into an
*effective road* under the wheel before the run (roads.envelope); the ``contact`` enveloping is
MuJoCo's own geometry (the rigid disc on the road's surface), computed in the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridesim.names import CORNER_AXLE, CORNERS
from ridesim.params import Vehicle
from roads.courses import Road
from roads.envelope import TandemCam, contact_length_m, disc_envelope, effective_road

RIG_POSITION_STEP_M = 0.004  # rig solves along the obstacle (interpolated between)
RIG_MARGIN_M = 0.6  # rig solves from this far before the obstacle to this far after it


def tandem_cam(vehicle: Vehicle, axle: str) -> TandemCam:
    """The tandem cam of one axle's tyre at its static deflection (preset's cam parameters)."""
    t = vehicle.tyre
    length = contact_length_m(t.unloaded_radius_m, vehicle.static_tyre_deflection_m(axle),
                              t.contact_half_length_coeff)
    return TandemCam(t.cam_semi_length_ratio * t.unloaded_radius_m,
                     t.cam_semi_height_ratio * t.unloaded_radius_m, t.cam_exponent,
                     t.tandem_base_ratio * length)


def envelope_reach_m(vehicle: Vehicle) -> float:
    """How far ahead of (and behind) the wheel centre a tyre feels the road."""
    return max(tandem_cam(vehicle, a).semi_length_m + tandem_cam(vehicle, a).base_m / 2 for a in ("front", "rear"))


@dataclass(frozen=True)
class Enveloping:
    """A way for the tyre to feel the road (base: the road height under the wheel centre)."""

    name: str
    description: str
    road_following: bool = True  # an effective road computed before the run (False: MuJoCo contact)
    # the effective road is iterated over passes of the run (ridesim.tyre.ringmap); it needs the
    # tendon structure, whose law alone carries the tyre's force
    iterated: bool = False
    passes: int | None = None  # an iterated road's correction passes (None: until converged)

    def profile(self, vehicle: Vehicle, axle: str, track: np.ndarray, road: Road) -> np.ndarray:
        """The effective road a tyre of ``axle`` feels along ``track`` (a line of ``road``)."""
        return np.asarray(track, dtype=float)

    def cache_key(self, vehicle: Vehicle, axle: str, y: float) -> tuple:
        """What the profile of the track at lateral position ``y`` depends on (so spring and
        damper designs share it)."""
        return ("point", y)

    def notes(self, vehicle: Vehicle, road: Road) -> list[str]:
        """What a user should know about this enveloping on this road (summary.json ``notes``)."""
        return []


class _Envelope(Enveloping):
    def profile(self, vehicle, axle, track, road):
        t = vehicle.tyre
        return disc_envelope(track, road.dx_m, t.unloaded_radius_m, vehicle.static_tyre_deflection_m(axle))

    def cache_key(self, vehicle, axle, y):
        return ("envelope", y, vehicle.tyre.unloaded_radius_m, vehicle.static_tyre_deflection_m(axle))


class _Cam(Enveloping):
    def profile(self, vehicle, axle, track, road):
        return effective_road(track, road.dx_m, tandem_cam(vehicle, axle))[0]

    def notes(self, vehicle, road):
        # TNO fits the cam to steps and cleats up to ELLIPS_MAX_STEP: above it, it extrapolates
        obstacle = road.obstacle()
        limit = vehicle.tyre.cam_max_step_m
        if obstacle is None or abs(obstacle.height_m) <= limit:
            return []
        return [f"the cam enveloping meets a {1000 * abs(obstacle.height_m):.0f} mm obstacle, above the "
                f"{1000 * limit:.0f} mm its fit covers (ELLIPS_MAX_STEP): its effective road there is an "
                "extrapolation (docs/tyres.md)"]

    def cache_key(self, vehicle, axle, y):
        return ("tandem_cam", y, tandem_cam(vehicle, axle))


class _Rig(Enveloping):
    def profile(self, vehicle, axle, track, road):
        return CAM.profile(vehicle, axle, track, road) + rig_correction(vehicle, axle, road)

    def notes(self, vehicle, road):
        return []  # the rig envelopes the obstacle itself; the cam only the roughness around it

    def cache_key(self, vehicle, axle, y):
        return ("rig", y, vehicle.tyre.model_dump_json(), vehicle.static_corner_load_n(axle))


class _RingMap(Enveloping):
    # the cam's effective road of the roughness; the passes of ridesim.tyre.ringmap replace it on
    # the obstacle by the ring's force along the hub's path
    def profile(self, vehicle, axle, track, road):
        return CAM.profile(vehicle, axle, track, road)

    def cache_key(self, vehicle, axle, y):
        return CAM.cache_key(vehicle, axle, y)


class _Contact(Enveloping):
    def profile(self, vehicle, axle, track, road):
        raise ValueError("the contact enveloping has no effective road: MuJoCo's contact computes it in the run")


POINT = Enveloping("point", "the road height under the wheel centre (single-point contact)")
ENVELOPE = _Envelope("envelope", "disc overlap area at the static load, as an equivalent depth (Chrono ENVELOPE)")
CAM = _Cam("cam", "tandem elliptical cam effective road (MF-Swift style enveloping)")
RIG = _Rig("rig", "the virtual flexible-ring rig's effective road of the obstacle at the static load")
RINGMAP = _RingMap("ringmap", "the fitted ring's own force along the hub's real path over the obstacle "
                   "(iterated effective road until converged; the reference on obstacles)", iterated=True)
RINGMAP1 = _RingMap("ringmap1", "the fitted ring's own force along the hub's path over the obstacle, from one "
                    "correction pass of the iterated effective road", iterated=True, passes=1)
CONTACT = _Contact("contact", "MuJoCo geometric contact of the tyre with the road surface", road_following=False)
ENVELOPINGS = {e.name: e for e in (POINT, ENVELOPE, CAM, RIG, RINGMAP, RINGMAP1, CONTACT)}
# effective profiles of a track alone (the rig's needs the road's obstacle)
PROFILES = tuple(n for n, e in ENVELOPINGS.items() if e.road_following and e not in (RIG, RINGMAP, RINGMAP1))


def effective_profile(vehicle: Vehicle, axle: str, track: np.ndarray, dx_m: float, profile: str) -> np.ndarray:
    """The effective road a tyre of one axle feels along a track: ``point`` (the road itself),
    ``envelope`` (disc overlap area at the static load) or ``cam`` (tandem elliptical cam)."""
    if profile not in PROFILES:
        raise ValueError(f"profile {profile!r}: allowed {PROFILES}")
    return ENVELOPINGS[profile].profile(vehicle, axle, track, _Spacing(dx_m))


@dataclass(frozen=True)
class _Spacing:
    dx_m: float  # what a track-only profile reads of its road


def rig_correction(vehicle: Vehicle, axle: str, road: Road) -> np.ndarray:
    """What the virtual rig (ridesim.tyre.rolling) changes on the road's obstacle against the cam:
    the rig's constant-load effective height of the obstacle alone minus the cam's, at the
    axle's static load (zero away from the obstacle).

    The ``rig`` enveloping adds it to the cam's effective road of the whole track: the rig
    (1-2 ms per position) envelopes the obstacle, and the cam the roughness around it, whose
    millimetres the tyre follows nearly linearly (superposition; the cross term of roughness
    on the obstacle is left out).
    """
    from ridesim.tyre import rolling

    correction = np.zeros(road.x_m.size)
    obs = road.obstacle()
    if obs is None:
        return correction
    window = (road.x_m >= obs.start_m - RIG_MARGIN_M) & (road.x_m <= obs.end_m + RIG_MARGIN_M)
    x = road.x_m[window]
    z = obs.profile(x)
    positions = np.arange(x[0], x[-1], RIG_POSITION_STEP_M)
    w_rig = rolling.effective_profile(vehicle.tyre, x, z, load_n=vehicle.static_corner_load_n(axle),
                                      positions=positions)
    w_cam = effective_road(z, road.dx_m, tandem_cam(vehicle, axle))[0]
    correction[window] = np.interp(x, positions, w_rig) - w_cam
    return correction


def enveloped_inputs(vehicle: Vehicle, road: Road, speed_mps: float, t: np.ndarray, s0: float,
                     profile: str | Enveloping = "cam") -> dict:
    """Effective road height and its time derivative under each tyre at times t.

    The effective profile of a track depends only on the road and the tyre, so it is
    memoised in ``road.cache`` (in memory) for every other spring/damper design on that road.
    """
    enveloping = ENVELOPINGS[profile] if isinstance(profile, str) else profile
    out = {}
    wc = vehicle.wheel_centres()
    for corner in CORNERS:
        axle = CORNER_AXLE[corner]
        key = enveloping.cache_key(vehicle, axle, float(wc[corner][1]))
        if key not in road.cache:
            height = enveloping.profile(vehicle, axle, road.track(wc[corner][1]), road)
            road.cache[key] = (height, np.gradient(height, road.dx_m))
        height, slope = road.cache[key]
        s = s0 + wc[corner][0] + speed_mps * t
        out[corner] = (np.interp(s, road.x_m, height), np.interp(s, road.x_m, slope) * speed_mps)
    return out
