"""The road under each tyre: the tandem elliptical cam (roads.envelope) of a vehicle's tyre, and
the enveloped road height and its rate at each time of a constant-speed run."""

from __future__ import annotations

import numpy as np

from ridesim.names import CORNER_AXLE, CORNERS
from ridesim.params import Vehicle
from roads.courses import Road
from roads.envelope import TandemCam, contact_length_m, effective_road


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


def enveloped_inputs(vehicle: Vehicle, road: Road, speed_mps: float, t: np.ndarray, s0: float) -> dict:
    """Enveloped road height and its time derivative under each tyre at times t.

    The enveloped profile of a track depends only on the road and the tyre, so it is
    memoised in ``road.cache`` (in memory) for every other spring/damper design on that road.
    """
    out = {}
    wc = vehicle.wheel_centres()
    for corner in CORNERS:
        cam = tandem_cam(vehicle, CORNER_AXLE[corner])
        key = ("tandem_cam", float(wc[corner][1]), cam)
        if key not in road.cache:
            height, _ = effective_road(road.track(wc[corner][1]), road.dx_m, cam)
            road.cache[key] = (height, np.gradient(height, road.dx_m))
        height, slope = road.cache[key]
        s = s0 + wc[corner][0] + speed_mps * t
        out[corner] = (np.interp(s, road.x_m, height), np.interp(s, road.x_m, slope) * speed_mps)
    return out
