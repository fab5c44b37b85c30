"""The road under each tyre: the effective profiles of the road-following couplings (point,
disc envelope, tandem cam: roads.envelope) for a vehicle's tyre, and the effective road height
and its rate at each time of a constant-speed run."""

from __future__ import annotations

import numpy as np

from ridesim.names import CORNER_AXLE, CORNERS
from ridesim.params import Vehicle
from roads.courses import Road
from roads.envelope import TandemCam, contact_length_m, disc_envelope, effective_road

PROFILES = ("point", "envelope", "cam")  # effective profiles of a track alone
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


def effective_profile(vehicle: Vehicle, axle: str, track: np.ndarray, dx_m: float, profile: str) -> np.ndarray:
    """The effective road a tyre of one axle feels along a track: ``point`` (the road itself),
    ``envelope`` (disc overlap area at the static load) or ``cam`` (tandem elliptical cam)."""
    if profile == "point":
        return np.asarray(track, dtype=float)
    if profile == "envelope":
        t = vehicle.tyre
        return disc_envelope(track, dx_m, t.unloaded_radius_m, vehicle.static_tyre_deflection_m(axle))
    if profile == "cam":
        return effective_road(track, dx_m, tandem_cam(vehicle, axle))[0]
    raise ValueError(f"profile {profile!r}: allowed {PROFILES}")


def rig_correction(vehicle: Vehicle, axle: str, road: Road) -> np.ndarray:
    """What the virtual rig (ridesim.tyre_rig) changes on the road's obstacle against the cam:
    the rig's constant-load effective height of the obstacle alone minus the cam's, at the
    axle's static load (zero away from the obstacle).

    The ``rig`` coupling adds it to the cam's effective road of the whole track: the rig
    (1-2 ms per position) envelopes the obstacle, and the cam the roughness around it, whose
    millimetres the tyre follows nearly linearly (superposition; the cross term of roughness
    on the obstacle is left out).
    """
    from ridesim import tyre_rig

    correction = np.zeros(road.x_m.size)
    obs = road.obstacle()
    if obs is None:
        return correction
    window = (road.x_m >= obs.start_m - RIG_MARGIN_M) & (road.x_m <= obs.end_m + RIG_MARGIN_M)
    x = road.x_m[window]
    z = obs.profile(x)
    positions = np.arange(x[0], x[-1], RIG_POSITION_STEP_M)
    w_rig = tyre_rig.effective_profile(vehicle.tyre, x, z, load_n=vehicle.static_corner_load_n(axle),
                                       positions=positions)
    w_cam = effective_road(z, road.dx_m, tandem_cam(vehicle, axle))[0]
    correction[window] = np.interp(x, positions, w_rig) - w_cam
    return correction


def _cache_key(vehicle: Vehicle, axle: str, y: float, profile: str) -> tuple:
    """What the effective profile depends on (so spring/damper designs share it)."""
    t = vehicle.tyre
    if profile == "point":
        return ("point", y)
    if profile == "envelope":
        return ("envelope", y, t.unloaded_radius_m, vehicle.static_tyre_deflection_m(axle))
    if profile == "rig":
        return ("rig", y, t.model_dump_json(), vehicle.static_corner_load_n(axle))
    return ("tandem_cam", y, tandem_cam(vehicle, axle))


def enveloped_inputs(vehicle: Vehicle, road: Road, speed_mps: float, t: np.ndarray, s0: float,
                     profile: str = "cam") -> dict:
    """Effective road height and its time derivative under each tyre at times t.

    The effective profile of a track depends only on the road and the tyre, so it is
    memoised in ``road.cache`` (in memory) for every other spring/damper design on that road.
    """
    out = {}
    wc = vehicle.wheel_centres()
    for corner in CORNERS:
        axle = CORNER_AXLE[corner]
        key = _cache_key(vehicle, axle, float(wc[corner][1]), profile)
        if key not in road.cache:
            track = road.track(wc[corner][1])
            if profile == "rig":
                height = effective_profile(vehicle, axle, track, road.dx_m, "cam") + rig_correction(vehicle, axle, road)
            else:
                height = effective_profile(vehicle, axle, track, road.dx_m, profile)
            road.cache[key] = (height, np.gradient(height, road.dx_m))
        height, slope = road.cache[key]
        s = s0 + wc[corner][0] + speed_mps * t
        out[corner] = (np.interp(s, road.x_m, height), np.interp(s, road.x_m, slope) * speed_mps)
    return out
