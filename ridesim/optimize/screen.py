"""The linear screen: the study's objectives f1..f12 of many designs at once from the 7-DOF
linear model (ridesim.linear), driven by the same enveloped bump inputs as the multibody run.

What is the same as a multibody evaluation (ridesim.optimize.problem.evaluate_designs): the
vehicle's effective parameters (``LinearCar.from_car`` of the built baseline car, the design
factors through ``LinearCar.scaled``), the effective road under each tyre (ridesim.tyre.enveloping
``enveloped_inputs`` with the spec's tyre model's profile, relative to the level start the
coupling uses), the run plan (``plan_run``: lead, recorded window, bump timing), the ISO 2631-1
Wk filter run over the whole simulated record, and the post-processing (the study's DeltaRms
windows, the axle statistics and the travel constraints of ridesim.comfort, here written over
a batch of designs; ``tests/test_screen.py`` checks them against ``comfort.point_metrics``,
``axle_metrics`` and ``objectives`` to 1e-9).

What differs: the model is linear (no lift-off, no bump stops, design-point kinematics); it
starts from its static state on the road ``SCREEN_HISTORY_S`` before the run's first step
(forgotten to < 0.5 % in every objective by the recorded window); and it runs on its own time
step ``SCREEN_DT_S`` (4 ms; the Wk filter's lowest allowed rate is 250 Hz): exact
zero-order-hold discretisation per design, the road heights and rates held at each step's
midpoint, split into the symmetric and antisymmetric halves of a left/right-symmetric car.

By default (``recursion="compiled"``) each design runs in one compiled pass over time
(ridesim.optimize.screen_kernel, numba): its exact step by scaling and squaring, the direct
recursion of its states, its outputs and the running sums that its objectives need, so no
record is kept and no eigenbasis is needed (no fallback). The numpy paths keep the records
(``responses``, ``signals``) and are the kernel's reference (to 1e-9, tests): ``"modal"``
runs in each design's modal coordinates: one complex scalar recursion per mode, all the modes
of all the designs of a chunk stepped together (ridesim.lti.modal_recursion), with the modal
inputs and the outputs as matrix products; the Wk filter is folded into the modes in partial
fractions (no filter pass over the histories), and the weighted accelerations are formed only
where the DeltaRms windows reach. The direct recursion of the states (ridesim.lti.zoh and
run_batch, ``recursion="direct"``) is the modal path's reference (the two agree to 1e-13
relative in every objective, tests) and its fallback for a design whose eigenvector matrix is
ill-conditioned. Timing of 10^5 designs, compiled against modal: ``python
scripts/bench_screen.py --throughput``. Against the same model at the multibody's 1 ms step the
objectives differ by less than 0.5 % (``scripts/linear_vs_multibody.py``, tests).

A linear design "fails" like a multibody run when its tyre force (static load plus the linear
dynamic load) stays at or below zero longer than the spec's ``max_airborne_s``: the linear
wheel is pulled back by a tyre that cannot pull, so this is only an indicator.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymoo.core.problem import Problem
from scipy import signal

from ridesim import comfort
from ridesim.errors import InputError
from ridesim.linear import LinearCar, first_order, matrices
from ridesim.lti import MAX_MODAL_CONDITION, modal_recursion, run_batch, zoh
from ridesim.names import (
    AXLE_CORNERS,
    CONSTRAINT_NAMES,
    CORNERS,
    OBJECTIVE_NAMES,
    OBJECTIVES,
    POINTS,
    point_az_wk,
    susp_defl,
    tire_fz,
)
from ridesim.optimize.indicator import REFERENCE
from ridesim.optimize.problem import PENALTY, OptimisationSpec
from ridesim.sim.plan import plan_run
from ridesim.tyre import tyre_model
from ridesim.tyre.enveloping import enveloped_inputs

SCREEN_DT_S = 0.004  # linear model's time step (250 Hz, the Wk filter's lowest rate)
# driven from the static state on the road this long before the run's first step: the start is
# forgotten as in a multibody run's steady start (ridesim.sim.steady) or its static start's lead
SCREEN_HISTORY_S = 0.5
# a design with a mode this close to a pole of the discrete Wk filter (whose partial fractions
# divide by the gap) goes to the direct recursion: at the gap, 1e-16 / 1e-6 of the outputs' rounding
WK_POLE_GAP = 1e-6
CHUNK = 512  # designs per vectorised recursion (its state history: n x 14 x CHUNK floats, ~80 MB)
COMPILED_CHUNK = 8192  # designs per call of the compiled kernel (their A and B: 2.5 kB each)
# "compiled": the statistics per design in one compiled pass (ridesim.optimize.screen_kernel);
# "modal" and "direct": the numpy recursions that keep the records (the reference, and signals())
RECURSIONS = ("compiled", "modal", "direct")
# variables the screen cannot take: a tyre stiffness changes the static deflection, hence the
# enveloped road under the tyre and the run plan, design by design
UNSUPPORTED = ("tyre_stiffness",)


@dataclass
class ScreenResult:
    """Linear objectives of a batch of designs (arrays over designs, first axis)."""

    objectives: np.ndarray  # (P, 12) in ridesim.names.OBJECTIVE_NAMES order
    constraints: np.ndarray  # (P, 2) in CONSTRAINT_NAMES order, feasible when <= 0
    airborne_s: np.ndarray  # (P, 4) longest time with no tyre force, per corner (CORNERS order)
    ok: np.ndarray  # (P,) False where a tyre is off the road longer than max_airborne_s


class LinearScreen:
    """The linear model of a OptimisationSpec, prepared once (car, inputs, plan) for any number of
    designs; ``evaluate(xs)`` returns their objectives and constraints."""

    def __init__(self, spec: OptimisationSpec, dt_s: float = SCREEN_DT_S, history_s: float = SCREEN_HISTORY_S,
                 car=None, recursion: str = "compiled"):
        from ridesim.model.build import build_car

        bad = [v for v in spec.variables if v in UNSUPPORTED]
        if bad:
            raise InputError(f"--screen linear: variable {bad[0]} is not supported by the linear screen (it changes "
                             "the tyre's static deflection and so the enveloped road; allowed: every other variable)")
        # the linear model feels the tyre model's effective road (a ring's belt mode lies far above
        # the model's band, so its structure does not matter here)
        profile = tyre_model(spec.config.tyre_model).enveloping
        if not profile.road_following:
            raise InputError(f"--screen linear: tyre model {spec.config.tyre_model!r} has no effective road profile "
                             "for the linear model (allowed: any road-following enveloping)")
        if recursion not in RECURSIONS:
            raise ValueError(f"recursion {recursion!r}: allowed {', '.join(map(repr, RECURSIONS))}")
        self.spec, self.dt, self.recursion = spec, float(dt_s), recursion
        cfg, vehicle = spec.config, spec.vehicle
        road = spec.road.build()
        car = car if car is not None else build_car(vehicle, timestep_s=cfg.timestep_s)
        self.lin = LinearCar.from_car(car)
        plan = plan_run(vehicle, road, cfg)
        self.timing = comfort.BumpTiming(plan["t_bump_first_s"], plan["t_bump_last_s"])
        n_hist = int(round(history_s / self.dt))
        n = n_hist + int(np.floor(plan["t_end_s"] / self.dt + 1e-9)) + 1
        self.t = (np.arange(n) - n_hist) * self.dt  # from history_s before the run's first step
        self.i0 = n_hist + int(round(cfg.lead / self.dt))  # first recorded sample
        self.fs = 1.0 / self.dt
        start = plan["front_axle_start_m"]
        # the coupling starts the car level on the mean of the four road heights at t = 0
        at0 = enveloped_inputs(vehicle, road, cfg.speed_mps, np.zeros(1), start, profile)
        offset = float(np.mean([at0[c][0][0] for c in CORNERS]))

        if profile.iterated:  # the road the baseline's own run converged to (ridesim.tyre.ringmap)
            from ridesim.sim.iterated import road_profiles

            wc, (heights, slopes) = vehicle.wheel_centres(), road_profiles(vehicle, road, cfg)

            def enveloped(times):
                return {c: (np.interp(start + wc[c][0] + cfg.speed_mps * times, road.x_m, heights[c]),
                            cfg.speed_mps * np.interp(start + wc[c][0] + cfg.speed_mps * times, road.x_m, slopes[c]))
                        for c in CORNERS}
        else:
            def enveloped(times):
                return enveloped_inputs(vehicle, road, cfg.speed_mps, times, start, profile)

        def inputs(times):
            got = enveloped(times)
            return np.vstack([got[c][0] - offset for c in CORNERS] + [got[c][1] for c in CORNERS]).T

        self.u = inputs(self.t)  # (n, 8) heights and rates at the samples
        self.u_mid = inputs(self.t + self.dt / 2)  # held over each step
        self.static = np.asarray(self.lin.static_load_n, dtype=float)
        self.limit = {a: vehicle.axle(a).limit_travel_m for a in AXLE_CORNERS}
        self._basis()
        self._buffers: dict[str, np.ndarray] = {}

    def _basis(self) -> None:
        """A and B of the state-space model as a base plus one increment per design factor (the
        model's matrices are linear in every scaled element), in the coordinates the recursion
        runs in: for a left/right-symmetric car the symmetric (heave, pitch, in-phase wheels)
        and antisymmetric (roll, anti-phase wheels) states, which the model never couples
        (checked), so two recursions of 8 and 6 states replace one of 14."""
        base = self.lin
        m, c, k, kt, ct = matrices(base)
        minv = np.linalg.inv(m)

        def ab(c_, k_, kt_, ct_):
            return first_order(minv, c_, k_, kt_, ct_)

        a0, b0 = ab(c, k, kt, ct)
        da, db = [], []
        for name in self.spec.variables:
            a1, b1 = ab(*matrices(base.scaled({name: 2.0}))[1:])  # factor 2: one more unit
            da.append(a1 - a0)
            db.append(b1 - b0)
        da, db = np.array(da).reshape(-1, 14, 14), np.array(db).reshape(-1, 14, 8)
        tr, ur, blocks = _symmetric_split()
        at, bt = tr.T @ a0 @ tr, tr.T @ b0 @ ur
        dat, dbt = tr.T @ da @ tr, tr.T @ db @ ur
        scale_a, scale_b = np.abs(at).max(), np.abs(bt).max()
        coupled = False
        for (sx, _), (ox, ou) in ((blocks[0], blocks[1]), (blocks[1], blocks[0])):
            for mat, dmat, scale, cols in ((at, dat, scale_a, ox), (bt, dbt, scale_b, ou)):
                off = np.abs(mat[sx, cols]).max()
                if dmat.size:
                    off = max(off, np.abs(dmat[:, sx, cols]).max())
                coupled |= off > 1e-9 * scale
                mat[sx, cols] = 0.0  # exactly decoupled (rounding of the change of coordinates)
                dmat[:, sx, cols] = 0.0
        if coupled:  # an asymmetric car: one recursion of all 14 states
            tr, ur, blocks = np.eye(14), np.eye(8), [(slice(0, 14), slice(0, 8))]
            at, bt, dat, dbt = a0, b0, da, db
        self.tr, self.ur, self.blocks = tr, ur, blocks
        self.a0, self.b0, self.da, self.db = at, bt, dat, dbt
        self.kt0, self.ct0 = base.kt, base.ct
        self.dkt = np.array([base.scaled({n: 2.0}).kt - base.kt for n in self.spec.variables]).reshape(-1, 4)
        self.ut, self.ut_mid = self.u @ ur, self.u_mid @ ur  # inputs in the recursion's coordinates
        self.ut_mid_c = self.ut_mid.astype(complex)  # the modal inputs' product is complex
        self.wk_sos = comfort.weighting_sos(self.fs, "Wk")
        self._wk_fractions()
        self.point_rows = np.array([[1.0, base.points[pt][1], -base.points[pt][0]] for pt in POINTS])  # (4, 3)
        # the tyre loads' direct part from the inputs (4, n), where no variable changes the tyre
        self.direct = None
        if not self.dkt.any():
            self.direct = self.kt0[:, None] * self.u[:, :4].T + self.ct0[:, None] * self.u[:, 4:].T
        # body accelerations (heave, roll, pitch) are rows 7..9 of A x + B u in x = [q, q']; in the
        # recursion's coordinates xi (x = tr xi) that is (tr A~)[7:10] xi + (tr B~ ur^T)[7:10] u
        self.acc_rows = tr[7:10]
        # deflections d = T q (+ jounce)
        tmap = np.zeros((4, 7))
        tmap[:, 0], tmap[:, 1], tmap[:, 2] = -1.0, -base.y, base.x
        tmap[:, 3:] = np.eye(4)
        self.maps = {"defl": tmap @ tr[:7], "wheel": tr[3:7], "wheel_rate": tr[10:14]}

    def _wk_fractions(self) -> None:
        """The Wk filter H(z) = D + sum_j r_j / (1 - p_j z^-1) (its poles from each second-order
        section, the residues from the sections' product: no polynomial of degree 8) and the
        signals that every design's weighted accelerations share (``_modal_records``): H of each
        input, and per pole (one of each conjugate pair) its filter F_p of each modal input's
        road signal and p^t (the start), as real columns over the whole record."""
        sos = self.wk_sos
        poles = np.concatenate([np.roots(sec[3:]) for sec in sos]).astype(complex)  # two per section
        if not sos[:, 5].all() or np.unique(np.round(poles, 12)).size < poles.size:
            raise ValueError("the Wk filter's partial fractions need distinct poles in second-order sections")
        res = np.empty_like(poles)
        for j, pj in enumerate(poles):  # r_j = ((1 - p_j / z) H(z)) at z = p_j
            q, sec = 1.0 / pj, sos[j // 2]
            res[j] = (np.polyval(sec[2::-1], q) / (1.0 - poles[j ^ 1] * q)
                      * _sos_at(np.delete(sos, j // 2, axis=0), q))
        # one pole of each conjugate pair (its partner's terms are the conjugates) and the real ones
        kept = np.flatnonzero(poles.imag >= 0)
        partner = np.array([np.argmin(np.abs(poles - np.conj(poles[j]))) if poles[j].imag > 0 else -1 for j in kept])
        self.wk_poles, self.wk_res, self.wk_kept, self.wk_partner = poles, res, kept, partner
        n = self.t.size
        shifted = np.vstack([np.zeros((1, 8)), self.ut_mid[:-1]])  # x[0] = 0, x[s] = u_mid[s - 1]
        fp = np.empty((n, self.wk_kept.size, 9), dtype=complex)  # F_p of each input, then p^t
        for i, j in enumerate(self.wk_kept):
            fp[:, i, :8] = signal.lfilter([1.0], [1.0, -poles[j]], shifted, axis=0)
            fp[:, i, 8] = poles[j] ** np.arange(n)
        hu = signal.sosfilt(sos, self.ut, axis=0)  # H of each input (the accelerations' direct part)
        self.wk_regressors = np.hstack([hu, fp.real.reshape(n, -1), fp.imag.reshape(n, -1)])

    def evaluate(self, xs) -> ScreenResult:
        """Linear objectives, constraints and lift-off of designs ``xs`` (P x n_var factors)."""
        xs = np.atleast_2d(np.asarray(xs, dtype=float))
        size = COMPILED_CHUNK if self.recursion == "compiled" else CHUNK
        parts = [self._chunk(xs[i : i + size]) for i in range(0, xs.shape[0], size)]
        if not parts:
            empty = np.empty((0, len(OBJECTIVE_NAMES)))
            return ScreenResult(empty, np.empty((0, 2)), np.empty((0, 4)), np.empty(0, dtype=bool))
        return ScreenResult(*(np.concatenate(arrays) for arrays in zip(*parts)))

    def responses(self, xs: np.ndarray) -> dict[str, np.ndarray]:
        """The recorded signals of designs ``xs`` (time first, designs last): ``a_w`` (n, 4
        points, P) Wk-weighted point accelerations, ``dyn`` (n, 4 corners, P) dynamic tyre loads
        (N), ``defl`` (n, 4, P) suspension deflections (m, + jounce)."""
        return {k: np.ascontiguousarray(v.transpose(2, 1, 0)) for k, v in self._records(xs).items()}

    def _designs(self, xs: np.ndarray):
        """Per design: A, B (recursion coordinates), the tyre stiffness and the static start."""
        d = xs - 1.0  # factor increments
        a = self.a0[None] + np.einsum("pv,vij->pij", d, self.da)
        b = self.b0[None] + np.einsum("pv,vij->pij", d, self.db)
        kt = self.kt0[None] + d @ self.dkt  # (P, 4)
        # the static state on the first input: K q = K_t r, i.e. (M^-1 K) q = (M^-1 K_t) r, in x
        ax, bx = self.tr @ a @ self.tr.T, self.tr @ b @ self.ur.T
        q0 = np.linalg.solve(-ax[:, 7:, :7], (bx[:, 7:, :4] @ self.u[0, :4])[..., None])[..., 0]
        xi0 = np.concatenate([q0, np.zeros_like(q0)], axis=1) @ self.tr  # (P, 14)
        return a, b, kt, xi0

    def _records(self, xs: np.ndarray, window: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
        """The recorded signals of designs ``xs``, designs first: ``a_w``, ``dyn``, ``defl``
        (P, 4, n recorded; views of work arrays that the next call overwrites; ``a_w`` only over
        the recorded samples ``window`` (first, end) where given), in modal
        coordinates (``_modal_records``; also with ``recursion="compiled"``, which keeps no
        records), designs whose eigenbasis is ill-conditioned through the direct recursion
        (``_stepwise_records``; all of them with ``recursion="direct"``)."""
        xs = np.atleast_2d(np.asarray(xs, dtype=float))
        window = window or (0, self.t.size - self.i0)
        if self.recursion == "direct":
            return self._stepwise_records(xs, window)
        out, bad = self._modal_records(xs, window)
        if bad.any():
            for name, arr in self._stepwise_records(xs[bad], window).items():
                out[name][bad] = arr
        return out

    def _modal_records(self, xs: np.ndarray, window: tuple[int, int] | None = None
                       ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The recursion of every design in its modal coordinates, batched over the designs.

        Per design and block of states (``_basis``): A = V L V^-1, so the exact zero-order-hold
        step is eta[k+1] = exp(L dt) eta[k] + diag(phi1) V^-1 B u[k] (phi1 = (exp(l dt) - 1) / l),
        one complex scalar recursion per mode (one of each conjugate pair, doubled in the
        outputs): a single elementwise multiply-add per time step over all the designs' modes
        (``modal_recursion``), in place in buffers kept between calls. The modal inputs and the
        outputs (tyre loads, deflections: Re(C V eta) + D u) are one matrix product per chunk or
        per design (BLAS). The Wk-weighted accelerations come from the same modes: the filter's
        gain at each mode's eigenvalue plus signals that every design shares (``_wk_fractions``),
        over the recorded samples ``window`` only: no filter pass (scipy's sosfilt over every
        design's four accelerations was a quarter of the screen's time).
        Returns the records and a mask of the designs whose eigenvector matrix is too
        ill-conditioned for this, or that have a mode within WK_POLE_GAP of a pole of the Wk
        filter (left to the direct recursion; their records are zeros here).
        """
        p = xs.shape[0]
        a, b, kt, xi0 = self._designs(xs)
        n, i0 = self.t.size, self.i0
        n_out = 4 + 4 + 4  # point accelerations, dynamic tyre loads, deflections
        c = np.zeros((p, n_out, 14))  # outputs from the state xi
        c[:, :4] = np.einsum("ij,pjk->pik", self.point_rows @ self.acc_rows, a)
        c[:, 4:8] = -kt[:, :, None] * self.maps["wheel"][None] - self.ct0[None, :, None] * self.maps["wheel_rate"][None]
        c[:, 8:12] = self.maps["defl"][None]
        bad = np.zeros(p, dtype=bool)
        modes = []  # per block: discrete eigenvalues, weights, eigenvectors, V^-1, modal input matrix
        for sx, su in self.blocks:
            lam, vec = np.linalg.eig(a[:, sx, sx])
            with np.errstate(all="ignore"):
                vinv = np.linalg.inv(vec)
            cond = np.abs(vec).sum(axis=1).max(axis=-1) * np.abs(vinv).sum(axis=1).max(axis=-1)
            bad |= ~(cond < MAX_MODAL_CONDITION) | ~np.isfinite(lam).all(axis=1)
            # one mode of each conjugate pair (imag > 0) and the real modes first, then the rest
            order = np.argsort(lam.imag < 0, axis=1, kind="stable")[:, : int((lam.imag >= 0).sum(axis=1).max())]
            lam = np.take_along_axis(lam, order, axis=1)
            z = lam * self.dt
            e = np.exp(z)
            phi1 = np.where(np.abs(z) > 1e-8, (e - 1.0) / np.where(z == 0, 1.0, z), 1.0 + z / 2) * self.dt
            weight = np.where(lam.imag > 0, 2.0, np.where(lam.imag == 0, 1.0, 0.0))  # 0: padding
            vinv = np.take_along_axis(vinv, order[:, :, None], axis=1)
            vec = np.take_along_axis(vec, order[:, None, :], axis=2)
            modes.append((sx, su, e, weight, vec, vinv, phi1[..., None] * (vinv @ b[:, sx, su])))
        k = sum(m[2].shape[1] for m in modes)  # modes of both blocks, side by side
        hist = self._buffer_of("modal", (n, p, k), complex)  # eta at every sample
        g = np.zeros((8, p, k), dtype=complex)  # modal inputs from the recursion's inputs
        cm = np.empty((p, n_out, k), dtype=complex)  # outputs from eta (weights: conjugates)
        e_all = np.empty((p, k), dtype=complex)
        w_all = np.empty((p, k))
        j = 0
        for sx, su, e, weight, vec, vinv, gb in modes:
            sl = slice(j, j + e.shape[1])
            j = sl.stop
            e_all[:, sl], w_all[:, sl] = e, weight
            g[su, :, sl] = gb.transpose(2, 0, 1)
            hist[0, :, sl] = np.einsum("pij,pj->pi", vinv, xi0[:, sx])
            cm[:, :, sl] = (c[:, :, sx] @ vec) * weight[:, None, :]
        np.matmul(self.ut_mid_c[:-1], g.reshape(8, p * k), out=hist[1:].reshape(n - 1, p * k))
        modal_recursion(hist, e_all)
        # the Wk-weighted accelerations without a filter pass: H(z) = D + sum_j r_j / (1 - p_j / z)
        # on eta = F_l v (v: eta[0], then the modal inputs) gives, exactly, H eta = H(l) eta
        # - sum_j r_j p_j / (l - p_j) F_pj v, and F_pj v = eta[0] p_j^t + g F_pj(road) is a
        # combination of signals that every design shares (``_wk_fractions``)
        with np.errstate(all="ignore"):
            beta = self.wk_res * self.wk_poles / (e_all[..., None] - self.wk_poles)  # (P, modes, poles)
        gap = np.abs(e_all[..., None] - self.wk_poles).min(axis=2)
        bad |= ((gap < WK_POLE_GAP) & (w_all > 0)).any(axis=1)
        beta[w_all == 0] = 0.0  # padding modes
        beta[bad] = 0.0
        c4 = cm[:, :4]
        g9 = np.concatenate([g.transpose(1, 2, 0), hist[0][..., None]], axis=2)  # (P, modes, 8 inputs + start)
        gam = -np.einsum("pom,pmj,pmi->poji", c4, beta, g9, optimize=True)  # (P, 4, poles, 9)
        kept, partner = self.wk_kept, self.wk_partner
        gk = gam[:, :, kept] + np.where(partner[:, None] >= 0, np.conj(gam[:, :, partner]), 0.0)
        dacc = np.einsum("ij,pjk->pik", self.point_rows @ self.acc_rows, b)  # the direct part, through H
        coef = np.concatenate([dacc, gk.real.reshape(p, 4, -1), -gk.imag.reshape(p, 4, -1)], axis=2)
        lo, hi = window or (0, n - i0)
        hv = hist.view(float)
        cw = c4 * _sos_at(self.wk_sos, 1.0 / np.where(w_all > 0, e_all, 1.0))[:, None, :]  # H(l) per mode
        cf = np.empty((p, 4, 2 * k))
        cf[:, :, 0::2], cf[:, :, 1::2] = cw.real, -cw.imag
        a_w = self._buffer_of("a_w", (p, 4, hi - lo), float)
        np.matmul(cf, hv[i0 + lo : i0 + hi].transpose(1, 2, 0), out=a_w)
        a_w += (coef.reshape(4 * p, -1) @ self.wk_regressors[i0 + lo : i0 + hi].T).reshape(p, 4, hi - lo)
        # tyre loads and deflections (P, 8, n recorded): Re(cm eta) = [cm.re, -cm.im] [eta.re; eta.im]
        cf = np.empty((p, 8, 2 * k))
        cf[:, :, 0::2], cf[:, :, 1::2] = cm[:, 4:].real, -cm[:, 4:].imag
        y = self._buffer_of("outputs", (p, 8, n - i0), float)
        np.matmul(cf, hv[i0:].transpose(1, 2, 0), out=y)
        # the inputs' direct part: tyre loads k_t road + c_t road rate
        if self.direct is not None:  # the same for every design (no variable changes the tyre)
            y[:, :4] += self.direct[:, i0:]
        else:
            y[:, :4] += kt[:, :, None] * self.u[i0:, :4].T + self.ct0[:, None] * self.u[i0:, 4:].T
        return {"a_w": a_w, "dyn": y[:, :4], "defl": y[:, 4:]}, bad

    def _buffer_of(self, name: str, shape: tuple, dtype) -> np.ndarray:
        """A work array kept between calls (touching new memory costs as much as the recursion)."""
        size = int(np.prod(shape))
        buf = self._buffers.get(name)
        if buf is None or buf.size < size or buf.dtype != dtype:
            buf = self._buffers[name] = np.empty(size, dtype=dtype)
        return buf[:size].reshape(shape)

    def _stepwise_records(self, xs: np.ndarray, window: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
        """The same records by the direct recursion of the states (ridesim.lti.run_batch, one
        matrix step per time step over the designs): the reference of ``_modal_records``
        (tests) and its fallback for designs with an ill-conditioned eigenbasis."""
        p = xs.shape[0]
        a, b, kt, xi0 = self._designs(xs)
        n, n_x = self.t.size, 14
        hist = np.empty((n, n_x, p))  # the state at every sample
        hist[0] = xi0.T
        steps = []
        forcing = np.empty((n - 1, n_x, p))
        for sx, su in self.blocks:
            ad, bd = zoh(a[:, sx, sx], b[:, sx, su], self.dt)
            forcing[:, sx] = np.einsum("ijp,kj->kip", bd, self.ut_mid[:-1, su], optimize=True)
            steps.append((sx, ad))
        run_batch(steps, forcing, hist)  # the recursion, vectorised over the designs
        del forcing
        i0 = self.i0
        # body accelerations (heave, roll, pitch), Wk-weighted over the whole record
        ca, cb = np.einsum("ij,pjk->pik", self.acc_rows, a), np.einsum("ij,pjk->pik", self.acc_rows, b)
        acc = np.einsum("kj,pij->kip", self.ut, cb, optimize=True)
        for sx, _ in self.blocks:
            rows = np.flatnonzero(np.abs(ca[:, :, sx]).max(axis=(0, 2)) > 0)  # the block's own rows
            acc[:, rows] += np.einsum("kjp,pij->kip", hist[:, sx], ca[:, rows, sx])
        acc_w = signal.sosfilt(self.wk_sos, acc, axis=0)[i0:]
        a_w = np.einsum("ij,kjp->kip", self.point_rows, acc_w)
        rec = hist[i0:]
        out = {name: _sparse_map(m, rec) for name, m in self.maps.items()}
        road, road_rate = self.u[i0:, :4, None], self.u[i0:, 4:, None]
        dyn = kt.T[None] * (road - out["wheel"]) + self.ct0[None, :, None] * (road_rate - out["wheel_rate"])
        lo, hi = window or (0, rec.shape[0])
        return {"a_w": a_w[lo:hi].transpose(2, 1, 0), "dyn": dyn.transpose(2, 1, 0),
                "defl": out["defl"].transpose(2, 1, 0)}

    def signals(self, x) -> dict[str, np.ndarray]:
        """One design's recorded signals by their signals.parquet names (ridesim.names):
        ``{point}_az_wk``, ``{corner}_tire_fz_n`` (static plus dynamic, not clipped at zero),
        ``{corner}_susp_defl_m``, and ``time_s`` on the run's time axis."""
        r = self.responses(np.atleast_2d(x))
        out = {"time_s": self.t[self.i0 :]}
        out.update({point_az_wk(pt): r["a_w"][:, i, 0] for i, pt in enumerate(POINTS)})
        out.update({tire_fz(c): self.static[i] + r["dyn"][:, i, 0] for i, c in enumerate(CORNERS)})
        out.update({susp_defl(c): r["defl"][:, i, 0] for i, c in enumerate(CORNERS)})
        return out

    def _chunk(self, xs: np.ndarray):
        t0 = float(self.t[self.i0])
        windows = comfort.study_windows_s(self.lin.wheelbase_m, self.spec.config.speed_kmh)
        # a_w only where the DeltaRms windows reach (about a third of the record)
        first, end = _delta_span(self.t.size - self.i0, self.fs, windows, self.timing, t0)
        if self.recursion == "compiled":
            return self._objectives(*self._compiled_statistics(xs, windows, t0, first, end))
        r = self._records(xs, (first, end))  # (P, 4, n) each
        local, glob = _deltas(r["a_w"], self.fs, windows, self.timing, t0, first)  # (P, 4 points) each
        dyn, defl = r["dyn"], r["defl"]
        n = dyn.shape[2]
        dyn_ms = np.einsum("pck,pck->cp", dyn, dyn) / n  # (4, P)
        defl_ms = np.einsum("pck,pck->cp", defl, defl) / n
        defl_mean = defl.sum(axis=2).T / n
        lifted = _longest_run(dyn <= (1e-6 - self.static)[:, None])  # (P, 4) samples
        return self._objectives(local, glob, dyn_ms, defl_ms, defl_mean, lifted)

    def _compiled_statistics(self, xs: np.ndarray, windows, t0: float, first: int, end: int):
        """``_chunk``'s statistics from the compiled kernel (ridesim.optimize.screen_kernel): the
        same quantities, with no record kept."""
        from ridesim.optimize.screen_kernel import screen_statistics

        a, b, kt, xi0 = self._designs(xs)
        c_acc, d_acc = np.einsum("ij,pjk->pik", self.acc_rows, a), np.einsum("ij,pjk->pik", self.acc_rows, b)
        blocks = np.array([[sx.start, sx.stop, su.start, su.stop] for sx, su in self.blocks], dtype=np.int64)
        maps = np.ascontiguousarray(np.vstack([self.maps["wheel"], self.maps["wheel_rate"], self.maps["defl"]]))
        sos = self.wk_sos / self.wk_sos[:, 3:4]
        i_hit = int(round((self.timing.front_first_s - t0) * self.fs)) - first
        i_end = int(round((self.timing.rear_last_s - t0) * self.fs)) - first
        n_win = np.array([max(int(round(w * self.fs)), 1) for w in windows], dtype=np.int64)
        if (i_hit - n_win).min() < 0 or i_end + n_win.max() > end - first:
            raise ValueError("the record does not hold the bump's windows")
        deltas, dyn_ss, defl_ss, defl_sum, lifted = screen_statistics(
            a, b, xi0, kt, c_acc, d_acc, blocks, self.dt, self.ut, self.ut_mid, np.ascontiguousarray(self.u),
            np.asarray(self.ct0, dtype=float),
            maps, self.point_rows, sos, self.i0, first, end, n_win, i_hit, i_end, 1e-6 - self.static)
        n = self.t.size - self.i0
        return deltas[:, 0], deltas[:, 1], dyn_ss.T / n, defl_ss.T / n, defl_sum.T / n, lifted

    def _objectives(self, local, glob, dyn_ms, defl_ms, defl_mean, lifted):
        """Objectives, constraints, lift-off and ok of a chunk from its statistics: the DeltaRms
        of each point's two windows (P, 4), the mean squares of the dynamic tyre loads and the
        deflections and the deflections' mean (4 corners, P), the longest lift-off (P, 4 samples)."""
        points = {pt: {"delta_rms_local": local[:, i], "delta_rms_global": glob[:, i]} for i, pt in enumerate(POINTS)}
        dyn_rms = np.sqrt(dyn_ms)
        defl_rms = np.sqrt(defl_ms)
        # std from the mean square and the mean (one pass, not np.std's three): the deflection's
        # mean is below its std here, so the difference loses no digits that matter (1e-14)
        defl_std = np.sqrt(np.maximum(defl_ms - defl_mean**2, 0.0))
        axles = {}
        for axle, corners in AXLE_CORNERS.items():
            idx = [CORNERS.index(c) for c in corners]
            axles[axle] = {"rel_dyn_load_rms": np.mean(dyn_rms[idx] / self.static[idx, None], axis=0),
                           "susp_defl_rms_m": np.mean(defl_rms[idx], axis=0),
                           "susp_defl_std_m": np.mean(defl_std[idx], axis=0)}
        airborne = lifted / self.fs  # (P, 4)
        blocks = {"point": points, "axle": axles}
        objectives = np.stack([blocks[o.kind][o.source][o.metric] for o in OBJECTIVES], axis=1)
        constraints = np.stack([axles[a]["susp_defl_std_m"] - self.limit[a] / 3.0 for a in ("front", "rear")],
                               axis=1)
        ok = (airborne <= self.spec.config.max_airborne_s).all(axis=1) & np.isfinite(objectives).all(axis=1)
        return objectives, constraints, airborne, ok

    def problem_arrays(self, xs) -> tuple[np.ndarray, np.ndarray]:
        """F (the spec's objectives, the penalty where the linear design fails) and G, as the
        multibody problem's ``objective_matrix`` builds them."""
        r = self.evaluate(xs)
        cols = [OBJECTIVE_NAMES.index(o) for o in self.spec.objectives]
        f = np.where(r.ok[:, None], r.objectives[:, cols], PENALTY)
        g = np.where(r.ok[:, None], r.constraints, 1.0)
        return f, g


def _sos_at(sos: np.ndarray, q):
    """The filter of second-order sections ``sos`` at z^-1 = q (any shape, complex)."""
    out = np.ones_like(q, dtype=complex)
    for b0, b1, b2, _, a1, a2 in sos:
        out = out * (b0 + q * (b1 + q * b2)) / (1.0 + q * (a1 + q * a2))
    return out


def _symmetric_split():
    """The orthonormal change of coordinates x = tr xi, u = ur v of a left/right-symmetric car:
    xi = [z, theta, s_f, s_r (their rates) | phi, a_f, a_r (their rates)] with s = (left +
    right) / sqrt 2, a = (left - right) / sqrt 2 of each axle's wheels, v = [symmetric front and
    rear road, their rates | antisymmetric ones]; and the two blocks (state and input slices)."""
    h = 1.0 / np.sqrt(2.0)
    s7 = np.zeros((7, 4))
    s7[0, 0], s7[2, 1], s7[3:5, 2], s7[5:7, 3] = 1.0, 1.0, h, h
    a7 = np.zeros((7, 3))
    a7[1, 0], a7[3, 1], a7[4, 1], a7[5, 2], a7[6, 2] = 1.0, h, -h, h, -h
    tr = np.zeros((14, 14))
    tr[:7, 0:4], tr[7:, 4:8], tr[:7, 8:11], tr[7:, 11:14] = s7, s7, a7, a7
    r_s = np.array([[h, 0], [h, 0], [0, h], [0, h]])
    r_a = np.array([[h, 0], [-h, 0], [0, h], [0, -h]])
    ur = np.zeros((8, 8))
    ur[:4, 0:2], ur[4:, 2:4], ur[:4, 4:6], ur[4:, 6:8] = r_s, r_s, r_a, r_a
    return tr, ur, [(slice(0, 8), slice(0, 4)), (slice(8, 14), slice(4, 8))]


def _sparse_map(m: np.ndarray, hist: np.ndarray) -> np.ndarray:
    """m @ state at every sample (hist: n x states x P), summing only m's nonzero entries (the
    coordinate changes have at most two per row)."""
    out = np.zeros((hist.shape[0], m.shape[0], hist.shape[2]))
    for i, j in zip(*np.nonzero(m)):
        out[:, i] += m[i, j] * hist[:, j]
    return out


def _delta_span(n: int, fs_hz: float, windows_s, timing, t0_s: float) -> tuple[int, int]:
    """The samples (first, end) of a record of ``n`` that ``_deltas`` reads, clipped to it."""
    i_hit = int(round((timing.front_first_s - t0_s) * fs_hz))
    i_end = int(round((timing.rear_last_s - t0_s) * fs_hz))
    widest = max(max(int(round(w * fs_hz)), 1) for w in windows_s)
    return min(max(i_hit - widest, 0), n), min(max(i_end + widest, 0), n)


def _deltas(a_w: np.ndarray, fs_hz: float, windows_s, timing, t0_s: float, first: int = 0) -> list[np.ndarray]:
    """comfort.delta_rms's ``delta`` for each window, along the last axis (time) of ``a_w``
    (designs, points, time; its sample 0 the record's sample ``first``): the running RMS over a
    window starting at each sample (study eq 24), its maximum from the window that ends when the
    front tyre first feels the bump to the one that starts when the rear tyre leaves it, minus
    its value at the first of them."""
    c = np.empty(a_w.shape[:-1] + (a_w.shape[-1] + 1,))
    c[..., 0] = 0.0
    np.cumsum(a_w * a_w, axis=-1, out=c[..., 1:])
    i_hit = int(round((timing.front_first_s - t0_s) * fs_hz)) - first
    i_end = int(round((timing.rear_last_s - t0_s) * fs_hz)) - first
    out = []
    for window_s in windows_s:
        n = max(int(round(window_s * fs_hz)), 1)
        i_before = i_hit - n
        if i_before < 0 or i_end + n > a_w.shape[-1]:
            raise ValueError("the record does not hold the bump's windows")
        r = np.sqrt(np.maximum(c[..., i_before + n : i_end + 1 + n] - c[..., i_before : i_end + 1], 0.0) / n)
        out.append(np.max(r, axis=-1) - r[..., 0])
    return out


def _longest_run(flags: np.ndarray) -> np.ndarray:
    """Longest run of True along the last axis, in samples, per row (the other axes): from the
    indices of the True samples (few: a tyre off the road), not a pass per sample."""
    n = flags.shape[-1]
    out = np.zeros(flags.size // max(n, 1), dtype=np.int64)
    at = np.flatnonzero(flags)  # row-major: row * n + sample
    if at.size:
        row = at // n
        # a run ends where the next True sample is not the next sample of the same row
        ends = np.flatnonzero((np.diff(at) != 1) | (np.diff(row) != 0))
        starts = np.concatenate([[0], ends + 1])
        ends = np.concatenate([ends, [at.size - 1]])
        np.maximum.at(out, row[starts], ends - starts + 1)
    return out.reshape(flags.shape[:-1])


SCREEN_POP_MIN = 100  # the screen's population: the run's, at least this
SCREEN_GENS = 50  # the screen's generations (the study's scale, on the linear model)
SCREEN_BOX = REFERENCE  # the screen searches designs within this factor of the (linear) baseline


class LinearProblem(Problem):
    """The study's problem on the linear model (vectorised pymoo problem): the spec's
    objectives and the travel constraints, the penalty where a linear tyre is off the road
    longer than the spec allows; with ``box``, one more constraint per objective: no worse than
    ``box`` x the linear model's own baseline (objective / linear baseline - box <= 0)."""

    def __init__(self, screen: LinearScreen, box: float | None = None):
        spec = screen.spec
        n = len(spec.variables)
        base = screen.problem_arrays(np.ones((1, n)))[0][0]
        self.box = box if box is not None and np.all((base > 0) & (base < PENALTY)) else None
        self.base = base
        super().__init__(n_var=n, n_obj=len(spec.objectives),
                         n_ieq_constr=len(CONSTRAINT_NAMES) + (len(spec.objectives) if self.box else 0),
                         xl=np.full(n, spec.lower), xu=np.full(n, spec.upper),
                         exclude_from_serialization=["screen"])  # a deep copy never copies the prepared screen
        self.screen = screen

    def _evaluate(self, x, out, *args, **kwargs):
        f, g = self.screen.problem_arrays(x)
        out["F"] = f
        out["G"] = np.hstack([g, f / self.base - self.box]) if self.box else g


def screen_seeds(spec: OptimisationSpec, pop: int, seed: int, gens: int = SCREEN_GENS,
                 progress: Callable[[int, int, int, int], None] | None = None,
                 screen: LinearScreen | None = None) -> tuple[np.ndarray, dict]:
    """NSGA-II on the linear model: the ``pop`` designs that seed the multibody optimisation,
    and a record of the screen (designs evaluated, seconds, the model's settings).

    The screen runs a population of max(pop, SCREEN_POP_MIN) for ``gens`` generations from
    ``seed`` (deterministic: the same seed gives the same seeds, bit for bit) where the linear
    model predicts a design no worse than ``SCREEN_BOX`` x its own baseline in every objective
    (constraints; the region of the study's compromise and of the front indicator, and the
    ratio to its own baseline takes out most of the linear model's bias on the bump), and
    keeps the final population, cut to ``pop`` by NSGA-II's own survival (feasibility, rank,
    crowding distance) where it is larger. ``progress(done, total, gen, gens)`` follows the
    linear evaluations.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2, RankAndCrowding

    t0 = time.perf_counter()
    screen = screen or LinearScreen(spec)
    problem = LinearProblem(screen, box=SCREEN_BOX)
    size = max(pop, SCREEN_POP_MIN)
    algorithm = NSGA2(pop_size=size)
    algorithm.setup(problem, termination=("n_gen", gens), seed=seed, verbose=False)
    total = size * gens
    while algorithm.has_next():
        algorithm.next()
        if progress:
            progress(int(algorithm.evaluator.n_eval), total, int(algorithm.n_gen - 1), gens)
    final = algorithm.pop
    if len(final) > pop:
        final = RankAndCrowding().do(problem, final, n_survive=pop, random_state=np.random.default_rng(seed))
    xs = np.array(final.get("X"), dtype=float)
    feasible = np.all(final.get("G") <= 0, axis=1) & np.all(final.get("F") < PENALTY, axis=1)  # box included
    record = {"model": "linear 7-DOF (ridesim.optimize.screen)", "algorithm": "nsga2", "population": size,
              "generations": gens, "box": problem.box, "designs": int(algorithm.evaluator.n_eval),
              "seeds": int(xs.shape[0]),
              "feasible_seeds": int(feasible.sum()), "dt_s": screen.dt, "history_s": SCREEN_HISTORY_S,
              "seconds": time.perf_counter() - t0}
    return xs, record


SEEDS_FORMAT = "ridesim-screen-seeds-1"


def save_seeds(path, xs: np.ndarray, record: dict) -> None:
    """Write the screen's seeds (``screen.npz``: format, X, the record as JSON text), atomically."""
    import json

    from ridesim.io.atomic import write_npz_atomic

    write_npz_atomic(path, {"format": np.array(SEEDS_FORMAT), "X": np.asarray(xs, dtype=float),
                            "record": np.array(json.dumps(record, sort_keys=True))})


def load_seeds(path, pop: int, n_var: int, lower: float, upper: float) -> tuple[np.ndarray, dict]:
    """The seeds of a screened run (``--resume``), checked: format, shape, finite, in bounds."""
    import json

    from ridesim.io.readers import read_npz

    got = read_npz(path, "ridesim screen seeds", ("format", "X", "record"))
    xs = got["X"]
    if str(got["format"]) != SEEDS_FORMAT:
        raise InputError(f"{path}: not ridesim screen seeds (format {str(got['format'])!r}, expected {SEEDS_FORMAT!r})")
    if xs.ndim != 2 or xs.shape[1] != n_var or not (1 <= xs.shape[0] <= pop):
        raise InputError(f"{path}: the seeds do not fit the run ({xs.shape}, population {pop}, {n_var} variables)")
    if not (np.isfinite(xs).all() and (xs >= lower).all() and (xs <= upper).all()):
        raise InputError(f"{path}: the seeds hold values outside the bounds [{lower}, {upper}]")
    try:
        record = json.loads(str(got["record"]))
    except json.JSONDecodeError:
        raise InputError(f"{path}: the screen record is not JSON (corrupted)") from None
    return xs, record
