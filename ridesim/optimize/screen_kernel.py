"""The linear screen's compiled kernel (numba): from each design's continuous A, B to the
statistics its objectives need, in one pass over time, with no (designs x time) array.

Per group of ``LANES`` designs (the innermost loops run over the group's designs, so that the
compiler steps them side by side in SIMD registers; one thread, the GIL released, so a caller may
run batches on threads of its own):

- the exact zero-order-hold step of each block of states, exp of the augmented matrix
  [[A, B], [0, 0]] dt by scaling and squaring of its Taylor series (degree ``TAYLOR_DEGREE``
  after scaling the 1-norm below ``TAYLOR_NORM``: truncation below 1e-18), no eigenbasis, so no
  ill-conditioned design and no fallback;
- the direct recursion of the states xi[k+1] = Ad xi[k] + Bd u_mid[k] from the static start;
- per sample: the body's accelerations (heave, roll, pitch: C xi + D u), each through the Wk
  filter's second-order sections (transposed direct form II, as scipy.signal.sosfilt, from rest
  at the simulated history's first sample), the four points' weighted accelerations from them
  and the running sum of their squares where the DeltaRms windows reach; from the first
  recorded sample on, the dynamic tyre loads (their sum of squares and longest run at or below
  the lift-off level) and the deflections (sum and sum of squares);
- at the end, each DeltaRms window's running RMS, its maximum over the bump minus its first value.

The numpy paths of ridesim.optimize.screen (the modal recursion, and the direct one) are the
reference: tests compare to 1e-9.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# fused multiply-adds only (no reassociation, nans and infinities kept): the loops over the lanes
# vectorise as they are
FASTMATH = {"contract"}
LANES = 64  # designs of a group: the inner loops' length (LLVM vectorises from 64 on, measured)
TAYLOR_DEGREE = 15  # of the exponential's series after scaling
TAYLOR_NORM = 0.5  # the scaled augmented matrix's 1-norm at most this: 0.5^16 / 16! < 1e-18


@njit(cache=True, fastmath=FASTMATH)
def _top_product(x, t, out, m):
    """out = x[:, :m] t + [0, x[:, m:]] for each lane: the top rows of the product of two
    augmented matrices [[X, Y], [0, I]] [[T_a, T_b], [0, I]] (x, t, out: m x (m + q) x LANES)."""
    cols = t.shape[1]
    for i in range(m):
        for j in range(cols):
            for w in range(LANES):
                out[i, j, w] = x[i, j, w] if j >= m else 0.0
        for r in range(m):
            for j in range(cols):
                for w in range(LANES):
                    out[i, j, w] += x[i, r, w] * t[r, j, w]


@njit(cache=True, fastmath=FASTMATH)
def _zoh_group(a, b, g0, nd, x_lo, x_hi, u_lo, u_hi, dt, ad, bd):
    """Ad, Bd of one block (states x_lo:x_hi, inputs u_lo:u_hi) of designs g0..g0+LANES-1
    (lanes past nd: copies of the last design) into ad (nx, nx, LANES), bd (nx, nu, LANES).

    The top rows [Ad Bd] of exp([[A, B], [0, 0]] dt): the bottom rows of every power and of
    every product below are [0 I] or [0 0], so only the top rows are formed."""
    m = x_hi - x_lo
    cols = m + u_hi - u_lo
    aug = np.empty((m, cols, LANES))  # [A B] dt / 2^s, per lane
    scale_steps = np.zeros(LANES, dtype=np.int64)
    for w in range(LANES):
        p = g0 + min(w, nd - 1)
        norm = 0.0  # 1-norm of the augmented matrix
        for j in range(cols):
            col = 0.0
            for i in range(m):
                col += abs(a[p, x_lo + i, x_lo + j] if j < m else b[p, x_lo + i, u_lo + j - m])
            norm = max(norm, col * dt)
        s = 0
        f = dt
        while norm > TAYLOR_NORM and s < 64:  # not for inf or nan, which go on as nan
            norm *= 0.5
            f *= 0.5  # exact
            s += 1
        scale_steps[w] = s
        for i in range(m):
            for j in range(cols):
                aug[i, j, w] = (a[p, x_lo + i, x_lo + j] if j < m else b[p, x_lo + i, u_lo + j - m]) * f
    # Horner: Q_k = I + aug Q_{k+1} / k from Q = I (top rows: T = [Q_a Q_b])
    top = np.zeros((m, cols, LANES))
    nxt = np.empty((m, cols, LANES))
    for i in range(m):
        for w in range(LANES):
            top[i, i, w] = 1.0
    for k in range(TAYLOR_DEGREE, 0, -1):
        _top_product(aug, top, nxt, m)
        inv = 1.0 / k
        for i in range(m):
            for j in range(cols):
                for w in range(LANES):
                    top[i, j, w] = nxt[i, j, w] * inv + (1.0 if i == j else 0.0)
    # squaring, each lane as often as it was scaled: [Ad Bd]^2 = [Ad Ad, Ad Bd + Bd]
    most = 0
    for w in range(LANES):
        most = max(most, scale_steps[w])
    for step in range(most):
        _top_product(top, top, nxt, m)
        for i in range(m):
            for j in range(cols):
                for w in range(LANES):
                    if step < scale_steps[w]:
                        top[i, j, w] = nxt[i, j, w]
    for i in range(m):
        for j in range(cols):
            for w in range(LANES):
                if j < m:
                    ad[x_lo + i, x_lo + j, w] = top[i, j, w]
                else:
                    bd[x_lo + i, u_lo + j - m, w] = top[i, j, w]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def screen_statistics(a, b, xi0, kt, c_acc, d_acc, blocks, dt, ut, ut_mid, road, ct, maps, point_rows, sos, i0,
                      first, end, windows, i_hit, i_end, lift_off):
    """The objectives' statistics of P designs (see the module's docstring).

    Args:
        a, b: (P, nx, nx), (P, nx, nu) each design's continuous A, B (recursion coordinates).
        xi0: (P, nx) the static start.
        kt: (P, 4) tyre stiffness per corner (N/m).
        c_acc, d_acc: (P, 3, nx), (P, 3, nu) the body's accelerations (heave, roll, pitch) from
            the state and the inputs.
        blocks: (nb, 4) int64 rows (x_lo, x_hi, u_lo, u_hi) of the blocks that never couple.
        dt: the step (s).
        ut, ut_mid: (n, nu) inputs at the samples and held over each step (recursion coordinates).
        road: (n, 8) the four road heights (m), then their rates (m/s), by corner.
        ct: (4,) tyre damping (N s/m).
        maps: (12, nx) wheel travel, wheel rate and suspension deflection of each corner from xi.
        point_rows: (4, 3) each point's acceleration from the body's.
        sos: (ns, 6) the Wk filter's second-order sections (a0 = 1).
        i0: the first recorded sample; first, end: the recorded samples (from i0) where the
            weighted accelerations are summed.
        windows: (nw,) int64 window lengths (samples); i_hit, i_end: the bump's first and last
            window starts (from ``first``) as ``screen._deltas``.
        lift_off: (4,) the dynamic load at or below which a tyre is off the road (N).

    Returns:
        deltas (P, nw, 4), dyn_ss (P, 4), defl_ss (P, 4), defl_sum (P, 4), longest (P, 4) int64:
        each window's DeltaRms per point, the sums of squares of the dynamic tyre loads and the
        deflections over the recorded samples, the deflections' sum, and the longest lift-off
        run (samples).
    """
    p_all, nx = a.shape[0], a.shape[1]
    nu = b.shape[2]
    n = ut.shape[0]
    ns = sos.shape[0]
    nw = windows.shape[0]
    span = end - first
    deltas = np.empty((p_all, nw, 4))
    dyn_ss = np.empty((p_all, 4))
    defl_ss = np.empty((p_all, 4))
    defl_sum = np.empty((p_all, 4))
    longest = np.empty((p_all, 4), dtype=np.int64)
    # the columns of the acceleration rows that any design uses (the blocks' own states)
    acc_x = np.zeros((3, nx), dtype=np.bool_)
    acc_u = np.zeros((3, nu), dtype=np.bool_)
    for p in range(p_all):
        for r in range(3):
            for j in range(nx):
                acc_x[r, j] |= c_acc[p, r, j] != 0.0
            for j in range(nu):
                acc_u[r, j] |= d_acc[p, r, j] != 0.0
    ad = np.zeros((nx, nx, LANES))
    bd = np.zeros((nx, nu, LANES))
    x = np.empty((nx, LANES))
    xn = np.empty((nx, LANES))
    ca = np.empty((3, nx, LANES))
    da = np.empty((3, nu, LANES))
    ktl = np.empty((4, LANES))
    zi = np.empty((3, ns, 2, LANES))  # the Wk filter's state per body acceleration and section
    acc = np.empty((3, LANES))
    aw = np.empty(LANES)
    cum = np.empty((4, span + 1, LANES))  # running sum of a_w^2 from sample i0 + first
    ss_dyn = np.empty((4, LANES))
    ss_defl = np.empty((4, LANES))
    sum_defl = np.empty((4, LANES))
    run = np.empty((4, LANES), dtype=np.int64)
    best = np.empty((4, LANES), dtype=np.int64)
    v0 = np.empty(LANES)
    v1 = np.empty(LANES)
    v2 = np.empty(LANES)
    top = np.empty(LANES)
    low = np.empty(LANES)
    for g0 in range(0, p_all, LANES):
        nd = min(LANES, p_all - g0)
        for blk in range(blocks.shape[0]):
            _zoh_group(a, b, g0, nd, blocks[blk, 0], blocks[blk, 1], blocks[blk, 2], blocks[blk, 3], dt, ad, bd)
        for w in range(LANES):
            p = g0 + min(w, nd - 1)
            for j in range(nx):
                x[j, w] = xi0[p, j]
            for r in range(4):
                ktl[r, w] = kt[p, r]
            for r in range(3):
                for j in range(nx):
                    ca[r, j, w] = c_acc[p, r, j]
                for j in range(nu):
                    da[r, j, w] = d_acc[p, r, j]
        zi[:] = 0.0
        cum[:, 0] = 0.0
        ss_dyn[:] = 0.0
        ss_defl[:] = 0.0
        sum_defl[:] = 0.0
        run[:] = 0
        best[:] = 0
        for k in range(n):
            # the body's accelerations and their Wk filter (transposed direct form II)
            for r in range(3):
                for w in range(LANES):
                    acc[r, w] = 0.0
                for j in range(nx):
                    if acc_x[r, j]:
                        for w in range(LANES):
                            acc[r, w] += ca[r, j, w] * x[j, w]
                for j in range(nu):
                    if acc_u[r, j]:
                        uj = ut[k, j]
                        for w in range(LANES):
                            acc[r, w] += da[r, j, w] * uj
                for s in range(ns):
                    b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
                    for w in range(LANES):
                        xc = acc[r, w]
                        y = b0 * xc + zi[r, s, 0, w]
                        zi[r, s, 0, w] = b1 * xc - a1 * y + zi[r, s, 1, w]
                        zi[r, s, 1, w] = b2 * xc - a2 * y
                        acc[r, w] = y
            t = k - i0 - first
            if 0 <= t < span:  # the points' weighted accelerations where the windows reach
                for pt in range(4):
                    r0, r1, r2 = point_rows[pt, 0], point_rows[pt, 1], point_rows[pt, 2]
                    for w in range(LANES):
                        aw[w] = r0 * acc[0, w] + r1 * acc[1, w] + r2 * acc[2, w]
                        cum[pt, t + 1, w] = cum[pt, t, w] + aw[w] * aw[w]
            if k >= i0:
                for c in range(4):
                    for w in range(LANES):
                        v0[w] = 0.0
                        v1[w] = 0.0
                        v2[w] = 0.0
                    for j in range(nx):
                        m0, m1, m2 = maps[c, j], maps[4 + c, j], maps[8 + c, j]
                        if m0 != 0.0:
                            for w in range(LANES):
                                v0[w] += m0 * x[j, w]
                        if m1 != 0.0:
                            for w in range(LANES):
                                v1[w] += m1 * x[j, w]
                        if m2 != 0.0:
                            for w in range(LANES):
                                v2[w] += m2 * x[j, w]
                    h, hr, cc, lo = road[k, c], road[k, 4 + c], ct[c], lift_off[c]
                    for w in range(LANES):
                        dyn = ktl[c, w] * (h - v0[w]) + cc * (hr - v1[w])
                        ss_dyn[c, w] += dyn * dyn
                        ss_defl[c, w] += v2[w] * v2[w]
                        sum_defl[c, w] += v2[w]
                        run[c, w] = (run[c, w] + 1) * (dyn <= lo)  # the lift-off's run, no branch
                        best[c, w] = max(best[c, w], run[c, w])
            if k < n - 1:  # the step to the next sample
                for blk in range(blocks.shape[0]):
                    x_lo, x_hi, u_lo, u_hi = blocks[blk, 0], blocks[blk, 1], blocks[blk, 2], blocks[blk, 3]
                    for i in range(x_lo, x_hi):
                        for w in range(LANES):
                            xn[i, w] = 0.0
                        for j in range(u_lo, u_hi):
                            uj = ut_mid[k, j]
                            for w in range(LANES):
                                xn[i, w] += bd[i, j, w] * uj
                        for j in range(x_lo, x_hi):
                            for w in range(LANES):
                                xn[i, w] += ad[i, j, w] * x[j, w]
                x, xn = xn, x
        # each window's running RMS: its largest mean square over the bump (the root and the
        # division are monotonic, so taken once), less its first; not finite where a_w is not
        for r in range(4):
            for iw in range(nw):
                nwin = windows[iw]
                i_before = i_hit - nwin
                for w in range(LANES):
                    top[w] = cum[r, i_before + nwin, w] - cum[r, i_before, w]
                    low[w] = top[w]
                for i in range(i_before + 1, i_end + 1):
                    for w in range(LANES):
                        top[w] = max(top[w], cum[r, i + nwin, w] - cum[r, i, w])
                for w in range(nd):
                    if np.isfinite(cum[r, span, w]):
                        deltas[g0 + w, iw, r] = (np.sqrt(max(top[w], 0.0) / nwin)
                                                 - np.sqrt(max(low[w], 0.0) / nwin))
                    else:
                        deltas[g0 + w, iw, r] = np.nan
        for w in range(nd):
            p = g0 + w
            for r in range(4):
                dyn_ss[p, r] = ss_dyn[r, w]
                defl_ss[p, r] = ss_defl[r, w]
                defl_sum[p, r] = sum_defl[r, w]
                longest[p, r] = best[r, w]
    return deltas, dyn_ss, defl_ss, defl_sum, longest
