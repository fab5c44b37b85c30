"""The ring maps (the ``ringmap`` and ``ringmap1`` envelopings): the fitted ring's own
quasi-static force, applied along the path the wheel really takes over the obstacle.

Why a map and not an effective road: on the study's 60 mm bump the ring's force is no function of
one effective road height (F(x, h) != F_flat(w(x) - h): the constant-height and constant-load
effective roads differ by 2x, docs/tyres.md). So the force is tabulated once per tyre and
obstacle as a map F(x, h) of the hub's road position x and height h (the ring solved at every
node of a grid: :func:`force_map`), and the run applies F(x(t), h(t)) along the hub's own path.

How it is applied in MuJoCo (exact, with no Python in the loop): as an iterated effective road
(the passes: ridesim.sim.iterated). The tyre is the tendon structure with the tyre's vertical
law; the road point under each wheel follows a height w(t) that makes the law give the map's
force on the path of the pass before (:func:`update`),

    w_{k+1}(t) = w_k(t) + r (W(x_k(t), h_k(t)) - w_k(t)),   W(x, h) = h - R0 + delta_law(F(x, h)),

with the full step r = 1 (it converges in 3-4 passes on the study's bump; halved if a pass grows
the residual). Pass 0 is the constant-axle-height road W(x, h_static) (:func:`nominal_path`).
The reference stops when the law's force along the pass's path is within FORCE_TOLERANCE of the
map's peak on that path and f1 moved by at most F1_TOLERANCE from the pass before.

Roughness around the obstacle is superposed as the ``rig`` enveloping does: the map is the ring
on the obstacle alone, the cam's effective road of the roughness is added, and the map is read
at the hub height above that roughness (:func:`tracks`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ridesim.names import CORNER_AXLE, CORNERS, HUB_POS, corner_part
from ridesim.tyre.elements import LAW_RANGE_M
from roads.envelope import effective_road
from roads.profile import RoadProfile

POSITION_STEP_M = 0.004  # map nodes along the obstacle (the rig's spacing)
HEIGHT_STEP_M = 0.002  # map nodes in hub height
DEPTH_BELOW_BOTTOMING_M = 0.03  # the map reaches this far below the bottoming depth
RELAXATION = 1.0  # the full step converges in 3-5 passes on the study's bump (halved if a pass grows the residual)
MAX_PASSES = 12
FORCE_TOLERANCE = 0.01  # of the map's peak force along the path (the reference must be tighter than 2 %)
F1_TOLERANCE = 0.002  # relative change of f1 between the last two passes


@dataclass(frozen=True, eq=False)
class ForceMap:
    """The ring's quasi-static hub force on one obstacle: Fz and Fx (N) at hub road position
    ``x_m`` and hub height ``h_m`` (above the obstacle's base level), with the radius R0 and the
    ring itself (its flat-road law is the map's law far from the obstacle)."""

    x_m: np.ndarray
    h_m: np.ndarray
    fz_n: np.ndarray  # (x, h)
    fx_n: np.ndarray
    radius_m: float
    solves: int

    def force(self, x, h) -> tuple[np.ndarray, np.ndarray]:
        """(Fz, Fx) at hub positions and heights, bilinear on the map (Fz: 0 above the map, where
        the ring does not reach the road; heights below the map are clipped to it)."""
        x, h = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(h, dtype=float))
        above = h > self.h_m[-1]
        fi = np.clip((x - self.x_m[0]) / (self.x_m[1] - self.x_m[0]), 0, self.x_m.size - 1 - 1e-9)
        hi = np.clip((h - self.h_m[0]) / (self.h_m[1] - self.h_m[0]), 0, self.h_m.size - 1 - 1e-9)
        i, j = fi.astype(int), hi.astype(int)
        a, b = fi - i, hi - j
        out = []
        for f in (self.fz_n, self.fx_n):
            v = ((1 - a) * (1 - b) * f[i, j] + a * (1 - b) * f[i + 1, j] + (1 - a) * b * f[i, j + 1]
                 + a * b * f[i + 1, j + 1])
            out.append(np.where(above, 0.0, v))
        return out[0], out[1]

    def covers(self, x) -> np.ndarray:
        """Whether hub positions lie on the map (elsewhere the ring does not reach the obstacle)."""
        x = np.asarray(x, dtype=float)
        return (x >= self.x_m[0]) & (x <= self.x_m[-1])


# the fitted ring's parameters moved within what the fit allows (ridesim.experiments.tyre_uncertainty): the
# belt tension k_ir, pinned only by the contact-length law (the cam wants 4-8x it), x0.8 and
# x1.25; the bending stiffness EI, 0 in the fit, to 1 N m^2, where the contact-length law still
# holds with k_ir rescanned (flexible_ring_fit's grid). The radial law (0.16 %) and the
# bottoming (BOTTOM_STIFF) are pinned by the file and stay.
RING_VARIANTS = {"nominal": {}, "belt tension x0.8": {"k_ir_scale": 0.8},
                 "belt tension x1.25": {"k_ir_scale": 1.25}, "bending stiffness 1 N m^2": {"bending_n_m2": 1.0}}


def map_ring(tyre, variant: str = "nominal"):
    """The ring that the map solves: the fit of ridesim.tyre.flexible_ring_fit (its best
    compromise is the radial ring with the belt tension of the contact-length law, which
    ``ring_fit.calibrate`` gives), or one of its RING_VARIANTS."""
    from ridesim.tyre import flexible_ring_fit
    from ridesim.tyre.ring_fit import calibrate

    change = RING_VARIANTS[variant]
    ring = calibrate(tyre)
    if not change:
        return ring
    k_ir = ring.k_ir * change.get("k_ir_scale", 1.0)
    ei = change.get("bending_n_m2", 0.0)
    if ei:
        k_ir = flexible_ring_fit._k_ir_for_contact(tyre, ring.k_ir, ei, ring.n_nodes)[0]
    return flexible_ring_fit.build(tyre, k_ir, ei, ring.n_nodes)


def force_map(ring, obstacle, tyre) -> ForceMap:
    """Solve the ring on the obstacle alone (base level 0) over the (x, h) grid, warm-started
    along x at each height. About 0.5 ms a solve; ~25,000 solves for the study's bump."""
    r0 = ring.radius_m
    x0, x1 = obstacle.start_m - r0 - POSITION_STEP_M, obstacle.end_m + r0 + POSITION_STEP_M
    xs = np.arange(x0, x1 + POSITION_STEP_M / 2, POSITION_STEP_M)
    depth = (tyre.bottoming_depth_m if math.isfinite(tyre.bottoming_depth_m) else LAW_RANGE_M) + DEPTH_BELOW_BOTTOMING_M
    top = max(obstacle.height_m, 0.0) + HEIGHT_STEP_M
    hs = np.arange(r0 - depth, r0 + top + HEIGHT_STEP_M / 2, HEIGHT_STEP_M)
    pad = np.linspace(x0 - 1.0, x1 + 1.0, 4001)
    road = RoadProfile(pad, obstacle.profile(pad))
    fz, fx = np.zeros((xs.size, hs.size)), np.zeros((xs.size, hs.size))
    states = [None] * hs.size
    solves = 0
    for i, xc in enumerate(xs):
        for j, h in enumerate(hs):
            g = ring.penetration(float(xc), float(h), road)
            if not (g > 0).any():
                states[j] = None
                continue
            u, lam, active = ring.equilibrium(g, states[j])
            states[j] = (u, lam, active)
            fz[i, j], fx[i, j] = ring.hub_force(lam)
            solves += 1
    return ForceMap(xs, hs, fz, fx, r0, solves)


MAP_VERSION = 1  # raise when the map's solution changes: it is part of the disk cache's key


@functools.lru_cache(maxsize=8)
def _cached_map(tyre_json: str, obstacle_json: str, variant: str = "nominal") -> ForceMap:
    import json

    from ridesim.io.cache import cached
    from ridesim.params.schema import Tyre
    from roads.courses import Obstacle

    def compute():
        tyre = Tyre.model_validate_json(tyre_json)
        fmap = force_map(map_ring(tyre, variant), Obstacle(**json.loads(obstacle_json)), tyre)
        return {"x_m": fmap.x_m, "h_m": fmap.h_m, "fz_n": fmap.fz_n, "fx_n": fmap.fx_n,
                "radius_m": np.array(fmap.radius_m), "solves": np.array(fmap.solves)}

    key = json.dumps({"map": MAP_VERSION, "tyre": json.loads(tyre_json), "obstacle": json.loads(obstacle_json),
                      "ring": RING_VARIANTS[variant],
                      "grid": [POSITION_STEP_M, HEIGHT_STEP_M, DEPTH_BELOW_BOTTOMING_M]}, sort_keys=True)
    a = cached("ringmap", key, compute)
    return ForceMap(a["x_m"], a["h_m"], a["fz_n"], a["fx_n"], float(a["radius_m"]), int(a["solves"]))


def obstacle_map(vehicle, obstacle, variant: str = "nominal") -> ForceMap:
    """The force map of the vehicle's tyre (or a RING_VARIANTS ring) on an obstacle: computed once
    per process, and kept in the user's cache (ridesim.io.cache) for every later process."""
    import json

    return _cached_map(vehicle.tyre.model_dump_json(), json.dumps(obstacle.to_dict(), sort_keys=True), variant)


@dataclass(frozen=True)
class Law:
    """The tendon's vertical law (the tyre's, as the run applies it) and its inverse."""

    deflection_m: np.ndarray
    force_n: np.ndarray

    @classmethod
    def of(cls, tyre) -> Law:
        """The law of a tyre, tabulated to 50 mm beyond bottoming."""
        top = tyre.bottoming_depth_m + 0.05 if tyre.has_rim else LAW_RANGE_M
        d = np.linspace(0.0, top, 4001)
        return cls(d, np.asarray(tyre.force_n(d), dtype=float))

    def force(self, deflection):
        """The law's force (N) at deflections (m); NaN beyond the table."""
        return np.interp(np.maximum(deflection, 0.0), self.deflection_m, self.force_n, right=np.nan)

    def deflection(self, force):
        """The deflection (m) that carries each force (0 for no force)."""
        return np.interp(np.maximum(force, 0.0), self.force_n, self.deflection_m)


@dataclass
class Track:
    """One corner's part of the iteration: where the map applies, and the roughness under it."""

    x_m: np.ndarray  # the hub's nominal road position per step (the road point's)
    dt_s: float
    on_map: np.ndarray  # bool per step: the nominal position is on the map
    roughness: np.ndarray  # cam effective road of the track less that of the obstacle alone (per step)


def tracks(vehicle, road, speed_mps, t, s0, fmap: ForceMap) -> dict[str, Track]:
    """Per corner, the steps on the map and the roughness the map is read above."""
    from ridesim.tyre.enveloping import tandem_cam

    obs = road.obstacle()
    wc = vehicle.wheel_centres()
    out = {}
    for corner in CORNERS:
        cam = tandem_cam(vehicle, CORNER_AXLE[corner])
        key = ("ringmap roughness", float(wc[corner][1]), cam)
        if key not in road.cache:  # memoised for every other design on the road, as the enveloped roads
            track = road.track(wc[corner][1])
            road.cache[key] = (effective_road(track, road.dx_m, cam)[0]
                               - effective_road(obs.profile(road.x_m), road.dx_m, cam)[0])
        rough = road.cache[key]
        s = s0 + wc[corner][0] + speed_mps * t
        out[corner] = Track(s, float(t[1] - t[0]), fmap.covers(s), np.interp(s, road.x_m, rough))
    return out


@dataclass
class Pass:
    """What one pass of the iteration measured."""

    force_residual: float  # max |law force - map force| along the path / the map's peak there
    peak_force_n: float
    f1: float | None


def hub_path(m, sensordata: np.ndarray, corner: str, s0: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """A hub's road position and height (road coordinates) at every step of a rollout."""
    adr = m.sensor(corner_part(corner, HUB_POS)).adr[0]
    return s0 + sensordata[:, adr], sensordata[:, adr + 2] + offset


def update(fmap: ForceMap, law: Law, track: Track, road: tuple, x: np.ndarray, h: np.ndarray,
           relaxation: float, fore_aft: bool = False) -> tuple[tuple, float, float]:
    """One pass's new effective road of a corner, ``(height, rate, tilt)`` (road coordinates; the
    tilt is 0 without ``fore_aft``), the force residual of the pass that ran on ``road`` along
    its path (x, h) and the map's peak on it.

    With ``fore_aft`` the road point lies on the normal of the map's force direction (tan = -Fx/Fz)
    and the law carries the whole force |F| (ridesim.tyre.couplings.road_following)."""
    w, dz, tilt = road
    on = track.on_map
    if not on.any():
        return road, 0.0, 0.0
    fz, fx = fmap.force(x[on], h[on] - track.roughness[on])
    xi = x[on] - track.x_m[on]  # the hub ahead of its road point
    cos = 1.0 / np.sqrt(1.0 + tilt[on] ** 2)
    applied = law.force(fmap.radius_m - ((h[on] - w[on]) * cos - xi * tilt[on] * cos))
    peak = float(np.max(np.hypot(fz, fx) if fore_aft else fz))
    error = np.hypot(applied * cos - fz, -applied * tilt[on] * cos - fx) if fore_aft else np.abs(applied - fz)
    residual = float(np.max(error) / peak) if peak > 0 else 0.0
    new_tilt = np.divide(-fx, fz, out=np.zeros_like(fz), where=fz > 1.0) if fore_aft else np.zeros_like(fz)
    c_new = 1.0 / np.sqrt(1.0 + new_tilt ** 2)
    force = np.hypot(fz, fx) if fore_aft else fz
    target = h[on] - xi * new_tilt - (fmap.radius_m - law.deflection(force)) / c_new
    # no force: keep the road at or below the tyre (the law gives nothing there either way)
    target = np.where(force > 0, target, np.minimum(w[on], target))
    new_w, new_t = w.copy(), tilt.copy()
    new_w[on] = w[on] + relaxation * (target - w[on])
    new_t[on] = tilt[on] + relaxation * (new_tilt - tilt[on])
    return (new_w, np.gradient(new_w, track.dt_s), new_t), residual, peak


def nominal_path(vehicle, corner: str, law: Law, track: Track) -> np.ndarray:
    """The hub height of pass 0: the static one, above the roughness (the constant-height road)."""
    static = float(law.deflection(vehicle.static_corner_load_n(CORNER_AXLE[corner])))
    return vehicle.tyre.unloaded_radius_m - static + track.roughness
