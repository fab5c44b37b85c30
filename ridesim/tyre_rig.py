"""Quasi-static 2-D flexible-ring virtual tyre test rig (numpy/scipy, no MuJoCo).

What it is
----------
A radial / inter-radial spring ring tyre after Badalamenti & Doyle (1988), "Radial-
interradial spring tyre models", Journal of Vibration, Acoustics, Stress, and Reliability
in Design 110(1), 70-75 (the discrete form of the Gillespie / Davis radial-spring tyre
with springs between neighbouring spokes). It is rolled quasi-statically over obstacles
to give the forces at the hub and the tyre's *effective road* (the enveloping a rigid-
point tyre model lacks), as a virtual version of a cleat test rig.

Model (every choice)
--------------------
* Geometry: ``N`` tread nodes (default 360, one per degree: a pitch of 5.4 mm on a 0.31 m
  tyre, five nodes on the 25 mm flat of the study's bump) at fixed angles ``theta_i``
  from the downward vertical (positive towards +x, the direction of travel) around the
  hub at (x_c, h). The node grid does not turn with the wheel: quasi-statically and
  without friction the turning only moves the same nodes along, and keeping the grid
  fixed makes the previous position an exact warm start. The price is a small ripple of
  the forces at the node pitch when an edge passes the nodes.
* Unknowns: the inward radial deflection ``u_i >= 0`` of each node along its own ray
  (the nodes move radially only, as in the radial-spring tyre; no tangential freedom).
* Energy: ``E = sum e_r(u_i) + k_ir/2 sum (u_{i+1} - u_i)^2 + sum e_b(u_i)`` with
  - radial springs ``f_r(u) = e_r'(u)``: a piecewise-linear force law through knots
    (``knots_u``, ``knots_f``), fitted once by :func:`calibrate` (below). A linear
    radial + inter-radial ring gives a flat-road force between ~deflection^1 (stiff
    inter-radial springs) and deflection^1.5 (none), which two constants cannot make
    follow the MF-Tyre law F = Fz0 (q1 x + q2 x^2) over the whole range; so the radial
    law is nonlinear (a base stiffness scaled by a tabulated factor of the node's own
    deflection; it softens: for the TNO-like 205/60 R15 tyre the secant stiffness falls
    to ~0.46 of its initial value at 20 mm and ~0.36 at 50 mm), the inter-radial
    stiffness ``k_ir`` a constant;
  - inter-radial springs between neighbours, ``k_ir`` (N/m per pair): they spread a
    local deflection over the neighbours and set the contact length;
  - bottoming springs per node beyond the bottoming depth ``d_b = R0 - rim radius -
    bottom offset`` (the rim reaching the road through the tyre):
    ``f_b(v) = c v / sqrt(v + v0)``, ``v = u - d_b > 0``, ``v0 = 0.5 mm``. On a flat road
    the number of bottomed nodes grows as sqrt(v), so a per-node law ~ sqrt(v) makes the
    whole tyre's bottoming force linear, as the MF-Swift bottoming spring
    (BOTTOM_STIFF); ``c`` is set so that the tyre's rate equals
    ``bottom_stiffness_n_per_m`` (analytic first value, corrected on the ring). ``v0``
    keeps the per-node stiffness finite at the onset.
  All three terms are convex, so the equilibrium is unique.
* Contact: the road is a profile z(x) (linear between its samples, constant beyond its
  ends). For node i the ray from the hub at angle ``theta_i`` is followed outwards and
  its *first* crossing with the road at distance ``s_i`` gives the radial penetration
  ``g_i = R0 - s_i`` (the tread cannot pass through an obstacle to reach a lower road
  behind it); a ray that stays above the road within R0 has ``g_i <= 0``. The crossing
  is found by sampling the ray (48 points between the highest road point of the
  window and R0) and bisecting the first sign change. Contact is frictionless and acts
  along the node's ray (the radial-spring idealisation).
* Equilibrium (quasi-static): minimise E subject to ``u >= l = max(0, g)``. Solved by a
  primal-dual active-set (semismooth) Newton method: on the free nodes the Newton step
  solves the tridiagonal (cyclic, broken at an active node) stiffness with
  ``scipy.linalg.solveh_banded``; nodes enter or leave the active set by the sign of
  their multiplier. Warm-started from the previous position it takes 1-3 iterations.
  L-BFGS-B with the analytic gradient is the fallback if it does not converge.
* Hub forces: the multiplier ``lambda_i`` of an active node is its contact reaction,
  along its ray towards the hub; ``Fz = sum lambda_i cos theta_i`` (up positive),
  ``Fx = -sum lambda_i sin theta_i`` (forward positive, so a climbed obstacle gives
  Fx < 0). This is the projected contact reaction, as the radial-spring tyre defines it;
  because the nodes are tied to their rays it is not exactly the derivative of the
  stored energy with respect to the axle height (sum lambda_i / cos theta_i: larger by
  0.6 %, 1.7 %, 6 % at 10, 20, 50 mm flat-road deflection). The calibration uses the
  same Fz, so the law is matched as defined.
* Contact length: the horizontal extent of the nodes in contact (lambda_i > 0) plus
  one node pitch (each node stands for the arc of one pitch around it).

Calibration (:func:`calibrate`)
-------------------------------
On a flat road at hub height R0 - delta:
1. the radial force law is fitted by a multiplicative fixed point on the knots,
   ``f_j <- f_j F_MF(u_j) / F_ring(u_j)`` (the ring's force at a deflection delta depends
   on the radial law at u <= delta, so the correction converges in ~10 passes), the
   target being ``tyre.force_n`` without bottoming;
2. ``k_ir`` is set so the contact length at the nominal load equals
   ``roads.envelope.contact_length_m(R0, delta_nominal, contact_half_length_coeff)``: the
   length moves in steps of two node pitches as k_ir grows, so k_ir is scanned (log grid)
   and put in the middle of the step nearest the target (quantisation: +-1 pitch, ~4 %
   at N = 360); steps 1-2 are repeated four times, then step 1 once more;
3. the bottoming coefficient ``c`` is corrected until the ring's force beyond d_b
   exceeds its bottoming-free force by ``bottom_stiffness (delta - d_b)``.
The ring's own flat-road law (force against deflection, tabulated) is kept with the
calibration: it converts a force into the *effective height* consistently.

Rig (:func:`run_rig`)
---------------------
Steps (10, 20, 40 mm, staying up) and trapezoid cleats (100 mm base, 25 mm top; 10, 20,
40, 60 mm high, the 60 mm one being the study's bump) on a flat road, each rolled over
in two modes: (a) constant axle height (the flat-road height at the static load) giving
Fz(x), Fx(x); (b) constant load (the axle height solved at each position, safeguarded
secant) giving the axle height. Effective height: (a) ``w = h - R0 + delta_ring(Fz)``,
the flat-road height that gives the same force at the same axle height (ring's own
law inverted); (b) ``w = h(x) - h_flat``, the axle-height rise.
:func:`effective_profile` gives (b) for any road, for a coupling to use.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.linalg import solveh_banded
from scipy.optimize import minimize

from ridesim.errors import InputError
from roads.envelope import contact_length_m
from roads.obstacles import obstacle

DEFAULT_NODES = 360
RAY_SAMPLES = 48
BOTTOM_V0_M = 5e-4
EFFECTIVE_THRESHOLD_M = 0.005


# ----------------------------------------------------------------------------- road


class Road:
    """A road profile z(x): linear between samples, constant beyond the ends."""

    def __init__(self, x, z):
        x = np.asarray(x, dtype=float)
        z = np.asarray(z, dtype=float)
        if x.ndim != 1 or x.shape != z.shape or x.size < 2:
            raise InputError("road: x and z must be 1-D arrays of the same length (>= 2)")
        if np.any(np.diff(x) <= 0):
            raise InputError("road: x must increase strictly")
        self.x, self.z = x, z

    @classmethod
    def flat(cls, level_m: float = 0.0) -> Road:
        """A flat road at one height."""
        return cls(np.array([-1e3, 1e3]), np.array([level_m, level_m]))

    def height(self, xq):
        """Road height at xq (m)."""
        return np.interp(xq, self.x, self.z)

    def window_max(self, x0: float, x1: float) -> float:
        """Highest road point over [x0, x1]."""
        i0, i1 = np.searchsorted(self.x, [x0, x1])
        inner = self.z[i0:i1]
        ends = self.height(np.array([x0, x1]))
        return float(max(ends.max(), inner.max() if inner.size else -np.inf))

    def window_is_flat(self, x0: float, x1: float) -> bool:
        """Whether the road is one constant height over [x0, x1]."""
        i0, i1 = np.searchsorted(self.x, [x0, x1])
        seg = np.concatenate([self.height(np.array([x0, x1])), self.z[i0:i1]])
        return bool(np.ptp(seg) < 1e-12)


# ----------------------------------------------------------------------------- ring


@dataclass(frozen=True, eq=False)
class RingTyre:
    """A calibrated radial / inter-radial spring ring (per-node values, SI units)."""

    radius_m: float  # R0
    n_nodes: int
    k_ir: float  # inter-radial stiffness, N/m per neighbour pair
    knots_u: np.ndarray  # radial law knots: deflection (m) ...
    knots_f: np.ndarray  # ... and radial spring force (N) per node
    bottoming_depth_m: float = math.inf
    bottom_coeff: float = 0.0  # c of f_b(v) = c v / sqrt(v + v0), N/m^0.5
    bottom_v0_m: float = BOTTOM_V0_M
    flat_deflection_m: np.ndarray | None = None  # the ring's flat-road law, tabulated
    flat_force_n: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    # --- geometry
    @property
    def theta(self) -> np.ndarray:
        """Node angles from the downward vertical, rad (node 0 at the bottom)."""
        return 2.0 * np.pi * np.arange(self.n_nodes) / self.n_nodes

    @property
    def pitch_m(self) -> float:
        """Arc length between nodes on the unloaded ring."""
        return 2.0 * np.pi * self.radius_m / self.n_nodes

    # --- spring laws
    def _slopes(self) -> np.ndarray:
        return np.diff(self.knots_f) / np.diff(self.knots_u)

    def radial_force(self, u):
        """Radial spring force per node (N) at deflection u; linear beyond the last knot."""
        ku, kf, k = self.knots_u, self.knots_f, self._slopes()
        j = np.clip(np.searchsorted(ku, u, side="right") - 1, 0, ku.size - 2)
        return kf[j] + k[j] * (u - ku[j])

    def _radial_all(self, u):
        ku, kf, k = self.knots_u, self.knots_f, self._slopes()
        j = np.clip(np.searchsorted(ku, u, side="right") - 1, 0, ku.size - 2)
        du = u - ku[j]
        ecum = np.concatenate([[0.0], np.cumsum(kf[:-1] * np.diff(ku) + 0.5 * k * np.diff(ku) ** 2)])
        energy = ecum[j] + kf[j] * du + 0.5 * k[j] * du * du
        return energy, kf[j] + k[j] * du, k[j]

    def _bottom_all(self, u):
        if not (math.isfinite(self.bottoming_depth_m) and self.bottom_coeff > 0):
            z = np.zeros_like(u)
            return z, z, z
        c, v0 = self.bottom_coeff, self.bottom_v0_m
        v = np.maximum(u - self.bottoming_depth_m, 0.0)
        s = np.sqrt(v + v0)
        on = u > self.bottoming_depth_m
        energy = c * ((2.0 / 3.0) * s**3 - 2.0 * v0 * s + (4.0 / 3.0) * v0**1.5)
        force = c * v / s
        stiff = np.where(on, c * (0.5 * v + v0) / s**3, 0.0)
        return energy, force, stiff

    def energy_grad_hess(self, u):
        """Energy (J), gradient (N) and the Hessian's diagonal (N/m) at the deflections u."""
        er, fr, kr = self._radial_all(u)
        eb, fb, kb = self._bottom_all(u)
        du = np.roll(u, -1) - u
        energy = float(er.sum() + eb.sum() + 0.5 * self.k_ir * np.dot(du, du))
        grad = fr + fb + self.k_ir * (2.0 * u - np.roll(u, 1) - np.roll(u, -1))
        return energy, grad, kr + kb + 2.0 * self.k_ir

    # --- contact geometry
    def penetration(self, xc: float, h: float, road: Road) -> np.ndarray:
        """Radial penetration g_i of the road into the unloaded ring along each node's ray (m)."""
        r0, th = self.radius_m, self.theta
        c, s = np.cos(th), np.sin(th)
        g = np.full(self.n_nodes, -1.0)
        zmax = road.window_max(xc - r0, xc + r0)
        cand = np.flatnonzero((c > 1e-9) & (h - r0 * c < zmax))
        if cand.size == 0:
            return g
        cc, ss = c[cand], s[cand]
        s_lo = np.clip((h - zmax) / cc, 0.0, r0)
        t = np.linspace(0.0, 1.0, RAY_SAMPLES)
        sg = s_lo[:, None] + (r0 - s_lo)[:, None] * t[None, :]
        f = (h - sg * cc[:, None]) - road.height(xc + sg * ss[:, None])
        below = f < 0.0
        hit = below.any(axis=1)
        if not hit.any():
            return g
        k = np.argmax(below, axis=1)
        rows = np.flatnonzero(hit)
        k = k[rows]
        a = sg[rows, np.maximum(k - 1, 0)]
        b = sg[rows, k]
        cr, sr = cc[rows], ss[rows]
        for _ in range(14):
            m = 0.5 * (a + b)
            fm = (h - m * cr) - road.height(xc + m * sr)
            neg = fm < 0.0
            b = np.where(neg, m, b)
            a = np.where(neg, a, m)
        g[cand[rows]] = r0 - 0.5 * (a + b)
        return g

    def flat_penetration(self, h: float) -> np.ndarray:
        """Penetration of a flat road at z = 0 with the hub at height h (closed form)."""
        c = np.cos(self.theta)
        g = np.full(self.n_nodes, -1.0)
        on = c > 1e-9
        g[on] = self.radius_m - h / c[on]
        return g

    # --- equilibrium
    def equilibrium(self, g: np.ndarray, state: tuple | None = None, tol_n: float = 1e-7):
        """Minimise the energy subject to u >= max(0, g); returns (u, lam, active).

        ``state`` is a previous (u, lam, active) used as the warm start.
        """
        lower = np.maximum(g, 0.0)
        n = self.n_nodes
        if not (lower > 0).any():
            zero = np.zeros(n)
            return zero, zero.copy(), np.zeros(n, dtype=bool)
        if state is None:
            u = lower.copy()
            active = lower > 0
        else:
            u = np.maximum(state[0], lower)
            active = state[2] & (lower > 0) | (state[0] < lower)
        cpen = 2.0 * self.k_ir + float(self._slopes().max())
        for _ in range(60):
            if not active.any():  # all free: the free minimum is u = 0, so start the contact from there
                u, active = np.zeros(n), lower > 0
            u[active] = lower[active]
            _, grad, diag = self.energy_grad_hess(u)
            free = ~active
            step = np.zeros(n)
            if free.any():
                step = self._newton_step(grad, diag, active)
                u = u + step
            _, grad, _ = self.energy_grad_hess(u)
            lam = np.where(active, grad, 0.0)
            new_active = lam + cpen * (lower - u) > 0.0
            converged = (np.array_equal(new_active, active) and np.abs(grad[free]).max(initial=0.0) < tol_n)
            active = new_active
            if converged:
                lam = np.where(active & (lower > 0), np.maximum(grad, 0.0), 0.0)
                return u, lam, active
        return self._fallback(lower, u)

    def _newton_step(self, grad, diag, active):
        """Newton step on the free nodes (active ones fixed): a cyclic tridiagonal system
        broken at an active node so that it is banded."""
        n = self.n_nodes
        k0 = int(np.flatnonzero(active)[0])
        order = np.roll(np.arange(n), -k0)  # an active node first: the cyclic corner vanishes
        act = active[order]
        d = np.where(act, 1.0, diag[order])
        rhs = np.where(act, 0.0, -grad[order])
        off = np.full(n - 1, -self.k_ir)
        off[act[:-1] | act[1:]] = 0.0
        ab = np.zeros((2, n))
        ab[0, 1:] = off
        ab[1] = d
        step = np.empty(n)
        step[order] = solveh_banded(ab, rhs, check_finite=False)
        return step

    def _fallback(self, lower, u0):
        res = minimize(lambda v: self.energy_grad_hess(v)[:2], u0, jac=True, method="L-BFGS-B",
                       bounds=list(zip(lower, [None] * lower.size)),
                       options=dict(maxiter=5000, ftol=1e-15, gtol=1e-9))
        u = np.maximum(res.x, lower)
        _, grad, _ = self.energy_grad_hess(u)
        active = (u <= lower + 1e-12) & (grad > 0) & (lower > 0)
        return u, np.where(active, grad, 0.0), active

    # --- forces
    def hub_force(self, lam: np.ndarray) -> tuple[float, float]:
        """(Fz, Fx) on the hub from the node contact reactions, N."""
        th = self.theta
        return float(np.dot(lam, np.cos(th))), float(-np.dot(lam, np.sin(th)))

    def contact_length(self, u: np.ndarray, lam: np.ndarray) -> float:
        """Horizontal extent of the nodes in contact plus one pitch, m."""
        on = lam > 1e-9
        if not on.any():
            return 0.0
        x = (self.radius_m - u[on]) * np.sin(self.theta[on])
        return float(x.max() - x.min() + self.pitch_m)

    def solve_flat(self, deflection_m: float, state=None):
        """Equilibrium on a flat road at a deflection: (Fz, u, lam, active)."""
        u, lam, active = self.equilibrium(self.flat_penetration(self.radius_m - deflection_m), state)
        return self.hub_force(lam)[0], u, lam, active

    def flat_law(self, deflections) -> np.ndarray:
        """Flat-road vertical force (N) at each deflection (solved, warm-started in order)."""
        out, state = [], None
        for d in deflections:
            fz, u, lam, act = self.solve_flat(float(d), state)
            state = (u, lam, act)
            out.append(fz)
        return np.array(out)

    def deflection_for(self, force_n):
        """Flat-road deflection (m) that carries a force: the ring's own tabulated law inverted."""
        d, f = self.flat_deflection_m, self.flat_force_n
        force_n = np.asarray(force_n, dtype=float)
        slope = (d[-1] - d[-2]) / (f[-1] - f[-2])
        return np.where(force_n <= f[-1], np.interp(force_n, f, d), d[-1] + (force_n - f[-1]) * slope)

    def static_deflection(self, load_n: float) -> float:
        """Flat-road deflection carrying ``load_n``, solved on the ring (the table's value refined)."""
        d = float(self.deflection_for(load_n))
        state = None
        for _ in range(30):
            fz, u, lam, act = self.solve_flat(d, state)
            state = (u, lam, act)
            if abs(fz - load_n) < 1e-7 * load_n:
                break
            k = float((self.force_for(d + 1e-5) - self.force_for(d - 1e-5)) / 2e-5)
            d += (load_n - fz) / k
        return d

    def force_for(self, deflection_m):
        """Flat-road force (N) at a deflection from the tabulated law."""
        d, f = self.flat_deflection_m, self.flat_force_n
        deflection_m = np.asarray(deflection_m, dtype=float)
        slope = (f[-1] - f[-2]) / (d[-1] - d[-2])
        return np.where(deflection_m <= d[-1], np.interp(deflection_m, d, f), f[-1] + (deflection_m - d[-1]) * slope)


# ----------------------------------------------------------------------------- calibration


def _target_law(tyre, deflection, bottoming: bool):
    force = np.asarray(tyre.force_n(deflection), dtype=float)
    if not bottoming and tyre.rim_radius_m is not None:
        force = force - tyre.bottom_stiffness_n_per_m * np.maximum(np.asarray(deflection) - tyre.bottoming_depth_m, 0)
    return force


def _law_range(tyre) -> tuple[float, float]:
    """Deflections checked against the law: 20 % of the nominal load to 150 % and to bottoming."""
    lo = tyre.deflection_m(0.2 * tyre.nominal_load_n)
    hi = tyre.deflection_m(1.5 * tyre.nominal_load_n)
    if math.isfinite(tyre.bottoming_depth_m):
        hi = max(hi, tyre.bottoming_depth_m)
    return lo, hi


def _fit_radial(ring: RingTyre, tyre, passes: int = 12) -> RingTyre:
    """Multiplicative fixed point on the radial-law knots so the flat-road force follows the law."""
    ku = ring.knots_u
    target = _target_law(tyre, ku[1:], bottoming=False)
    kf = ring.knots_f.copy()
    for _ in range(passes):
        ring = replace(ring, knots_f=kf)
        got = ring.flat_law(ku[1:])
        ratio = target / np.maximum(got, 1e-9)
        kf = kf.copy()
        kf[1:] *= ratio
        kf = np.maximum.accumulate(kf + np.arange(kf.size) * 1e-9)  # keep the law increasing
        if np.abs(ratio - 1).max() < 2e-4:
            break
    return replace(ring, knots_f=kf)


def _contact_length_at(ring: RingTyre, deflection: float) -> float:
    _, u, lam, _ = ring.solve_flat(deflection)
    return ring.contact_length(u, lam)


def _fit_inter_radial(ring: RingTyre, deflection: float, target_len: float) -> RingTyre:
    """k_ir for the contact length at the nominal deflection.

    The length moves in steps of two node pitches as k_ir grows (stiffer inter-radial springs
    shorten it), so k_ir is scanned on a log grid and put in the (log) middle of the plateau
    whose length is nearest the target: the later refits of the radial law then keep it there.
    """
    grid = ring.k_ir * np.geomspace(0.1, 10.0, 61)
    lengths = np.array([_contact_length_at(replace(ring, k_ir=k), deflection) for k in grid])
    best = np.abs(lengths - target_len).min()
    on = np.flatnonzero(np.abs(np.abs(lengths - target_len) - best) < 1e-9)
    runs = np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)
    run = max(runs, key=len)
    return replace(ring, k_ir=float(math.sqrt(grid[run[0]] * grid[run[-1]])))


def _fit_bottoming(ring: RingTyre, tyre) -> RingTyre:
    d_b = tyre.bottoming_depth_m
    n, k_b = ring.n_nodes, tyre.bottom_stiffness_n_per_m
    r_b = ring.radius_m - d_b
    coeff = 4.0 * k_b / n * math.sqrt(r_b / 2.0)  # analytic: sum of c sqrt(depth) over the bottomed arc
    eps = np.array([0.004, 0.008, 0.012, 0.016, 0.02])
    free = ring.flat_law(d_b + eps)
    for _ in range(6):
        ring = replace(ring, bottoming_depth_m=d_b, bottom_coeff=coeff)
        extra = ring.flat_law(d_b + eps) - free
        ratio = float(np.dot(k_b * eps, k_b * eps) / np.dot(extra, k_b * eps))
        coeff *= ratio
        if abs(ratio - 1) < 1e-3:
            break
    return replace(ring, bottoming_depth_m=d_b, bottom_coeff=coeff)


def _fit_max_deflection(tyre) -> float:
    if math.isfinite(tyre.bottoming_depth_m):
        return tyre.bottoming_depth_m + 0.03
    return min(tyre.deflection_m(3.0 * tyre.nominal_load_n), 0.4 * tyre.unloaded_radius_m)


_CACHE: dict = {}


def calibrate(tyre, n_nodes: int = DEFAULT_NODES) -> RingTyre:
    """Fit the ring to a ``Tyre``'s vertical law and contact length (flat road); cached per tyre.

    Fits the radial force law (knots), the inter-radial stiffness k_ir and the bottoming
    coefficient (module docstring); tabulates the ring's own flat-road law; records the
    checks (law error over 20-150 % of the nominal load and up to bottoming, contact length
    at the nominal load against ``roads.envelope.contact_length_m``) in ``info``.
    """
    key = (tyre.model_dump_json(), int(n_nodes))
    if key in _CACHE:
        return _CACHE[key]
    t0 = time.perf_counter()
    r0, fz0 = tyre.unloaded_radius_m, tyre.nominal_load_n
    d_nom = tyre.deflection_m(fz0)
    target_len = contact_length_m(r0, d_nom, tyre.contact_half_length_coeff)
    d_max = _fit_max_deflection(tyre)
    knots = np.unique(np.concatenate([[0.0], np.geomspace(1e-3, d_max, 16), [d_nom]]))
    # start: linear radial springs carrying the nominal load alone, k_ir of the same size
    n_contact = max(target_len / (2 * np.pi * r0 / n_nodes), 1.0)
    k_r = tyre.stiffness_n_per_m(d_nom) / n_contact
    ring = RingTyre(r0, int(n_nodes), k_ir=10.0 * k_r, knots_u=knots, knots_f=k_r * knots)
    for _ in range(4):
        ring = _fit_radial(ring, tyre)
        ring = _fit_inter_radial(ring, d_nom, target_len)
    ring = _fit_radial(ring, tyre)
    if math.isfinite(tyre.bottoming_depth_m):
        ring = _fit_bottoming(ring, tyre)
    d_tab = np.linspace(0.0, d_max + 0.03, int(round((d_max + 0.03) / 1e-4)) + 1)  # 0.1 mm steps
    ring = replace(ring, flat_deflection_m=d_tab, flat_force_n=ring.flat_law(d_tab))
    ring = replace(ring, info=_checks(ring, tyre, target_len) | {"calibration_time_s": time.perf_counter() - t0})
    _CACHE[key] = ring
    return ring


def _checks(ring: RingTyre, tyre, target_len: float) -> dict:
    lo, hi = _law_range(tyre)
    d = np.linspace(lo, hi, 40)
    got = ring.flat_law(d)
    want = np.asarray(tyre.force_n(d), dtype=float)
    err = got / want - 1.0
    d_nom = tyre.deflection_m(tyre.nominal_load_n)
    length = _contact_length_at(ring, d_nom)
    slopes = ring._slopes()
    out = {
        "n_nodes": ring.n_nodes,
        "pitch_m": ring.pitch_m,
        "k_ir_n_per_m": ring.k_ir,
        "k_r_n_per_m_at_zero": float(slopes[0]),
        "k_r_n_per_m_at_nominal": float(ring.radial_force(d_nom) / d_nom),
        "radial_law_knots_m": ring.knots_u.tolist(),
        "radial_law_force_n": ring.knots_f.tolist(),
        "radial_law_scale": (ring.knots_f[1:] / (slopes[0] * ring.knots_u[1:])).tolist(),
        "law_range_m": [lo, hi],
        "law_max_error": float(np.abs(err).max()),
        "nominal_deflection_m": d_nom,
        "contact_length_m": length,
        "contact_length_target_m": target_len,
        "contact_length_error": length / target_len - 1.0,
    }
    if math.isfinite(tyre.bottoming_depth_m):
        d_b = tyre.bottoming_depth_m
        e = np.array([0.005, 0.015])
        f_ring = ring.flat_law(d_b + e)
        k_ring = float((f_ring[1] - f_ring[0]) / (e[1] - e[0]))
        k_law = float((tyre.force_n(d_b + e[1]) - tyre.force_n(d_b + e[0])) / (e[1] - e[0]))
        out |= {"bottoming_depth_m": d_b, "bottom_coeff": ring.bottom_coeff,
                "stiffness_beyond_bottoming_n_per_m": k_ring, "stiffness_beyond_bottoming_law_n_per_m": k_law,
                "bottoming_stiffness_error": k_ring / k_law - 1.0}
    return out


# ----------------------------------------------------------------------------- rolling


def _solve_at(ring: RingTyre, road: Road, xc: float, h: float, state):
    u, lam, active = ring.equilibrium(ring.penetration(xc, h, road), state)
    fz, fx = ring.hub_force(lam)
    return fz, fx, (u, lam, active)


def _height_for_load(ring: RingTyre, road: Road, xc: float, load_n: float, h0: float, k0: float, state,
                     rel_tol: float = 1e-6):
    """Axle height carrying ``load_n`` at xc: safeguarded secant (bisection inside a bracket).

    Returns (h, fz, fx, state, tangent stiffness estimate)."""
    tol = rel_tol * load_n
    h_a = h0
    f_a, fx, state = _solve_at(ring, road, xc, h_a, state)
    if abs(f_a - load_n) < tol:
        return h_a, f_a, fx, state, k0
    lo, hi = -math.inf, math.inf  # heights with F > load (lo) and F < load (hi)
    if f_a > load_n:
        lo = h_a
    else:
        hi = h_a
    k = k0
    h_b = h_a + (f_a - load_n) / k
    for _ in range(60):
        if not (lo < h_b < hi):
            h_b = 0.5 * (lo + hi) if math.isfinite(lo) and math.isfinite(hi) else (
                h_a + (f_a - load_n) / k0 * 2.0)
        f_b, fx, state = _solve_at(ring, road, xc, h_b, state)
        if f_b > load_n:
            lo = max(lo, h_b)
        else:
            hi = min(hi, h_b)
        if abs(f_b - load_n) < tol or (hi - lo) < 1e-9:
            return h_b, f_b, fx, state, k
        if f_b != f_a and h_b != h_a:
            k_new = -(f_b - f_a) / (h_b - h_a)
            if k_new > 0:
                k = k_new
        h_a, f_a = h_b, f_b
        h_b = h_a + (f_a - load_n) / k
    return h_b, f_b, fx, state, k


def roll_over(ring: RingTyre, road: Road, positions, load_n: float, modes=("height", "load"),
              progress: Callable[[int, int], None] | None = None, progress_offset: int = 0,
              progress_total: int | None = None) -> dict:
    """Roll the ring quasi-statically over a road at hub positions x (m).

    Modes: ``"height"`` keeps the axle at the flat-road height of ``load_n`` (relative to the
    road level under the first position) and records Fz, Fx and the effective height
    w = h - R0 + delta_ring(Fz); ``"load"`` solves the axle height carrying ``load_n`` and
    records it, with the effective height w = h - h_flat. Returns arrays keyed by name.
    """
    xs = np.asarray(positions, dtype=float)
    total = progress_total or xs.size * len(modes)
    done = progress_offset
    d_static = ring.static_deflection(load_n)
    level = float(road.height(xs[0]))
    h_flat = level + ring.radius_m - d_static
    k0 = float((ring.force_for(d_static + 1e-4) - ring.force_for(d_static - 1e-4)) / 2e-4)
    out: dict = {"x_m": xs, "road_m": road.height(xs)}
    if "height" in modes:
        fz, fx, state = np.empty(xs.size), np.empty(xs.size), None
        for i, xc in enumerate(xs):
            fz[i], fx[i], state = _solve_at(ring, road, float(xc), h_flat, state)
            done += 1
            if progress:
                progress(done, total)
        out |= {"fz_const_height_n": fz, "fx_const_height_n": fx,
                "w_const_height_m": h_flat - ring.radius_m + ring.deflection_for(fz)}
    if "load" in modes:
        h, fz, fx, state, k = np.empty(xs.size), np.empty(xs.size), np.empty(xs.size), None, k0
        h_guess = h_flat
        for i, xc in enumerate(xs):
            h[i], fz[i], fx[i], state, k = _height_for_load(ring, road, float(xc), load_n, h_guess, k, state)
            h_guess = h[i] + (h[i] - h[i - 1] if i else 0.0)  # linear extrapolation along the travel
            done += 1
            if progress:
                progress(done, total)
        out |= {"axle_height_const_load_m": h, "fz_const_load_n": fz, "fx_const_load_n": fx,
                "w_const_load_m": h - h_flat + level}
    return out


# ----------------------------------------------------------------------------- obstacles and metrics

STEP_HEIGHTS_M = (0.010, 0.020, 0.040)
CLEAT_HEIGHTS_M = (0.010, 0.020, 0.040, 0.060)
CLEAT_BASE_M, CLEAT_TOP_M = 0.100, 0.025
STUDY_BUMP = "cleat_60mm"
CSV_COLUMNS = ("x_m", "road_m", "fz_const_height_n", "fx_const_height_n", "w_const_height_m",
               "axle_height_const_load_m", "w_const_load_m", "fx_const_load_n")


def rig_obstacles() -> dict[str, dict]:
    """The rig's obstacles by name: steps staying up and trapezoid cleats (100 mm base, 25 mm top).

    ``cleat_60mm`` is the study's bump, ``obstacle("trapezoid", height_m=0.06, base_m=0.1, top_m=0.025)``.
    """
    out = {f"step_{round(h * 1000)}mm": {"family": "step", "height_m": h, "length_m": 0.0} for h in STEP_HEIGHTS_M}
    for h in CLEAT_HEIGHTS_M:
        out[f"cleat_{round(h * 1000)}mm"] = {"family": "cleat", "height_m": h, "length_m": CLEAT_BASE_M,
                                             "base_m": CLEAT_BASE_M, "top_m": CLEAT_TOP_M}
    return out


def obstacle_road(spec: dict, x0: float, x1: float, dx: float = 5e-4) -> Road:
    """Flat road over [x0, x1] with the obstacle of ``spec`` starting at x = 0.

    ``spec``: ``family`` "step" (``height_m``; a vertical face at x = 0) or any other with a
    trapezoid of ``height_m``, ``base_m``, ``top_m`` (``roads.obstacles`` shape, corners
    sampled exactly).
    """
    x = np.arange(x0, x1 + dx / 2, dx)
    h = spec["height_m"]
    if spec["family"] == "step":
        x = np.union1d(x, [-1e-6, 0.0])
        return Road(x, np.where(x >= 0.0, h, 0.0))
    base, top = spec["base_m"], spec["top_m"]
    ramp = 0.5 * (base - top)
    x = np.union1d(x, [0.0, ramp, ramp + top, base])
    ob = obstacle("trapezoid", start_m=0.0, height_m=h, base_m=base, top_m=top)
    return Road(x, ob.profile(x))


def travel(spec: dict, radius_m: float, spacing_m: float, margin_m: float = 0.05) -> np.ndarray:
    """Hub positions from before the obstacle's reach to after it, at ``spacing_m``."""
    n = int(math.ceil((2 * (radius_m + margin_m) + spec["length_m"]) / spacing_m))
    return -(radius_m + margin_m) + spacing_m * np.arange(n + 1)


def _width_above(x, w, threshold) -> float:
    fine = np.linspace(x[0], x[-1], 20 * x.size)
    return float(np.count_nonzero(np.interp(fine, x, w) > threshold) * (fine[1] - fine[0]))


def effective_metrics(x, w, step_height_m: float | None = None) -> dict:
    """Peak (m), area (integral of w dx, m^2), width where w > 5 mm (m) of an effective height.

    For a step (``step_height_m``) also the final height and the 10-90 % rise length; its
    area depends on the travel window."""
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    i = int(np.argmax(w))
    out = {"peak_effective_height_m": float(w[i]), "peak_at_m": float(x[i]),
           "area_m2": float(np.trapezoid(w, x)), "width_above_5mm_m": _width_above(x, w, EFFECTIVE_THRESHOLD_M)}
    if step_height_m:
        up = np.maximum.accumulate(w)
        x10 = float(np.interp(0.1 * step_height_m, up, x)) if up[-1] > 0.1 * step_height_m else math.nan
        x90 = float(np.interp(0.9 * step_height_m, up, x)) if up[-1] > 0.9 * step_height_m else math.nan
        out |= {"final_effective_height_m": float(w[-1]), "rise_length_10_90_m": x90 - x10}
    return out


def _obstacle_metrics(curve: dict, spec: dict, load_n: float) -> dict:
    x = curve["x_m"]
    step = spec["height_m"] if spec["family"] == "step" else None
    fz, fx = curve["fz_const_height_n"], curve["fx_const_height_n"]
    ch = effective_metrics(x, curve["w_const_height_m"], step) | {
        "peak_fz_n": float(fz.max()), "peak_fz_rise_n": float(fz.max() - fz[0]), "static_fz_n": float(fz[0]),
        "min_fx_n": float(fx.min()), "max_fx_n": float(fx.max())}
    cl = effective_metrics(x, curve["w_const_load_m"], step) | {
        "peak_axle_rise_m": float(curve["w_const_load_m"].max()),
        "min_fx_n": float(curve["fx_const_load_n"].min()), "max_fx_n": float(curve["fx_const_load_n"].max())}
    return {"obstacle": spec, "positions": int(x.size), "constant_height": ch, "constant_load": cl}


def _physical_checks(ring: RingTyre, load_n: float, spacing_m: float = 0.01) -> dict:
    """Long wave, short cleat and long cleat at constant load (the module's physical checks)."""
    r0 = ring.radius_m

    def peak(x, z, xs):
        return float(roll_over(ring, Road(x, z), xs, load_n, modes=("load",))["w_const_load_m"].max())

    x = np.arange(-1.0, 2.0, 1e-3)
    wave = np.where((x >= 0) & (x <= 1.0), 0.010 * np.sin(np.pi * np.clip(x, 0, 1)), 0.0)
    long_wave = peak(x, wave, np.arange(-r0 - 0.05, 1.0 + r0 + 0.05, spacing_m)) / 0.010
    short = obstacle_road({"family": "cleat", "height_m": 0.02, "base_m": 0.031, "top_m": 0.029}, -1.0, 1.0)
    short_peak = peak(short.x, short.z, np.arange(-r0 - 0.05, r0 + 0.08, spacing_m / 2)) / 0.02
    long = obstacle_road({"family": "cleat", "height_m": 0.02, "base_m": 1.04, "top_m": 1.0}, -1.0, 2.0)
    long_peak = peak(long.x, long.z, np.arange(-r0 - 0.05, 1.04 + r0 + 0.05, spacing_m)) / 0.02
    return {"long_wave_1m_10mm_peak_ratio": long_wave, "long_wave_within_3pct": abs(long_wave - 1) <= 0.03,
            "short_cleat_20x30mm_peak_ratio": short_peak, "short_cleat_below_height": short_peak < 1.0,
            "long_cleat_20mm_1m_peak_ratio": long_peak, "long_cleat_within_3pct": abs(long_peak - 1) <= 0.03}


# ----------------------------------------------------------------------------- public entry points


def run_rig(tyre, out: Path | None = None, progress: Callable[[int, int], None] | None = None,
            load_n: float | None = None, obstacles: dict[str, dict] | None = None,
            n_nodes: int = DEFAULT_NODES, spacing_m: float = 0.003, plot: Callable | None = None) -> dict:
    """Roll the calibrated ring tyre over the rig's obstacles at constant height and load.

    Args:
        tyre: a ``ridesim.params.schema.Tyre``.
        out: folder for ``rig.json``, ``<obstacle>.csv`` and ``plots/*.png`` (nothing written if None).
        progress: optional ``progress(done, total)`` called after each solved position.
        load_n: the static load (default the tyre's nominal load).
        obstacles: name -> spec (default :func:`rig_obstacles`).
        n_nodes, spacing_m: ring nodes and hub-position spacing.
        plot: draws the plots when ``out`` is given: ``plot(curves, families, flat, folder)``
            returns the files written (ridesim.plots.tyre_rig.rig_plots; injected by the caller,
            so this module stays in the model layer).

    Returns the dict written to ``rig.json``: tyre, load, calibration and its checks, and the
    metrics per obstacle and mode.
    """
    from ridesim.io.atomic import write_json_atomic, write_text_atomic

    t0 = time.perf_counter()
    load_n = float(tyre.nominal_load_n if load_n is None else load_n)
    obstacles = rig_obstacles() if obstacles is None else obstacles
    ring = calibrate(tyre, n_nodes)
    r0 = ring.radius_m
    tracks = {name: travel(spec, r0, spacing_m) for name, spec in obstacles.items()}
    total = 2 * sum(xs.size for xs in tracks.values())
    done, curves, results = 0, {}, {}
    for name, spec in obstacles.items():
        xs = tracks[name]
        road = obstacle_road(spec, xs[0] - r0 - 0.02, xs[-1] + r0 + 0.02)
        curves[name] = roll_over(ring, road, xs, load_n, progress=progress, progress_offset=done,
                                 progress_total=total)
        done += 2 * xs.size
        results[name] = _obstacle_metrics(curves[name], spec, load_n)
    info = dict(ring.info)
    checks = {"law_within_2pct": info["law_max_error"] <= 0.02,
              "contact_length_within_10pct": abs(info["contact_length_error"]) <= 0.10}
    if "bottoming_stiffness_error" in info:
        checks["bottoming_stiffness_within_10pct"] = abs(info["bottoming_stiffness_error"]) <= 0.10
    checks |= _physical_checks(ring, load_n)
    result = {
        "model": "radial / inter-radial spring ring (Badalamenti & Doyle 1988), quasi-static",
        "tyre": tyre.model_dump(mode="json"),
        "load_n": load_n,
        "static_deflection_m": ring.static_deflection(load_n),
        "spacing_m": spacing_m,
        "study_bump": STUDY_BUMP if STUDY_BUMP in obstacles else None,
        "calibration": info,
        "checks": checks,
        "obstacles": results,
    }
    result["run_time_s"] = time.perf_counter() - t0
    if out is not None:
        out = Path(out)
        for name, curve in curves.items():
            write_text_atomic(out / f"{name}.csv", _csv(curve))
        if plot is not None:
            d = ring.flat_deflection_m
            flat = {"deflection_m": d, "ring_force_n": ring.flat_force_n,
                    "law_force_n": np.asarray(tyre.force_n(d), dtype=float), "load_n": load_n,
                    "law_range_m": info["law_range_m"]}
            families = {}
            for name, spec in obstacles.items():
                families.setdefault(spec["family"], []).append(name)
            result["plots"] = [p.name for p in plot(curves, families, flat, out / "plots")]
        result["run_time_s"] = time.perf_counter() - t0
        write_json_atomic(out / "rig.json", result)
    return result


def _csv(curve: dict) -> str:
    cols = np.column_stack([curve[c] for c in CSV_COLUMNS])
    lines = [",".join(CSV_COLUMNS)] + [",".join(f"{v:.9g}" for v in row) for row in cols]
    return "\n".join(lines) + "\n"


def effective_profile(tyre, x, z, load_n: float | None = None, positions=None,
                      n_nodes: int = DEFAULT_NODES) -> np.ndarray:
    """Effective road height (m) the ring feels at constant load on the profile z(x).

    ``w(x_c) = h(x_c) - (R0 - delta_static)``: the axle height carrying ``load_n`` (default
    the nominal load) minus its flat-road offset, so a flat road gives w = z. Solved at
    ``positions`` (default x) in order, warm-started; where the road under the whole ring
    (x_c +- R0) is flat, w is the road height without a solve. Costs about 1-2 ms per
    position off the flat; the caller caches it per road.
    """
    load_n = float(tyre.nominal_load_n if load_n is None else load_n)
    road = Road(x, z)
    xs = np.asarray(x if positions is None else positions, dtype=float)
    ring = calibrate(tyre, n_nodes)
    r0 = ring.radius_m
    w = road.height(xs).astype(float)
    flat = np.array([road.window_is_flat(xc - r0, xc + r0) for xc in xs], dtype=bool)
    idx = np.flatnonzero(~flat)
    if idx.size == 0:
        return w
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    for run in runs:
        w[run] = roll_over(ring, road, xs[run], load_n, modes=("load",))["w_const_load_m"]
    return w
