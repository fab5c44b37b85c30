"""Discrete linear time-invariant dynamics: the one core that the 7-DOF model's time response
(ridesim.linear), the linear screen (ridesim.optimize.screen) and the steady start
(ridesim.sim.steady) run on.

- ``zoh``: exact zero-order-hold discretisation of many continuous systems at once;
- ``run_batch``: the recursion x[k+1] = A x[k] + f[k] of many systems at once (the designs on
  the last axis), in blocks of states that do not couple;
- ``modal_recursion``: the same in modal coordinates, one complex scalar recursion per mode,
  for all the modes of all the designs at once;
- ``DiscreteSystem`` and ``respond``: one system with outputs, driven in its modal coordinates
  (one scalar filter per mode, scipy.signal.lfilter), with the direct recursion as the fallback.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy import signal

MAX_MODAL_CONDITION = 1e8  # eigenvector matrices worse than this use the direct recursion
FAST_MODE_STEPS = 20.0  # modes that decay faster than this many steps (loop closures) are "fast"
FAST_MODE_MEMORY = 40.0  # a fast mode is exact over this many of its time constants at the end
SMALL_PRODUCT = 65536  # multiply-adds per product: below OpenBLAS's threading threshold


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of many systems (a: P x n x n, b: P x n x m):
    Ad = exp(A dt), Bd = int_0^dt exp(A s) ds B, returned with the designs on the last axis.

    Through each A's eigen-decomposition (the damped car's modes are distinct, so A = V L V^-1):
    Ad = V exp(L dt) V^-1, Bd = V diag((exp(l dt) - 1) / l) V^-1 B. A design whose eigenvector
    matrix is ill-conditioned falls back to scipy.linalg.expm of the augmented matrix.
    """
    lam, vec = np.linalg.eig(a)
    vinv = np.linalg.inv(vec)
    z = lam * dt
    e = np.exp(z)
    phi1 = np.where(np.abs(z) > 1e-8, (e - 1.0) / np.where(z == 0, 1.0, z), 1.0 + z / 2) * dt
    ad = np.real(np.einsum("pij,pj,pjk->pik", vec, e, vinv, optimize=True))
    bd = np.real(np.einsum("pij,pj,pjk,pkl->pil", vec, phi1, vinv, b, optimize=True))
    cond = np.abs(vec).sum(axis=1).max(axis=-1) * np.abs(vinv).sum(axis=1).max(axis=-1)  # 1-norm condition
    bad = np.flatnonzero(~(cond < 1e8) | ~np.isfinite(ad).all(axis=(1, 2)))
    for i in bad:
        n_x, n_u = b.shape[1], b.shape[2]
        aug = np.zeros((n_x + n_u, n_x + n_u))
        aug[:n_x, :n_x], aug[:n_x, n_x:] = a[i] * dt, b[i] * dt
        full = scipy.linalg.expm(aug)
        ad[i], bd[i] = full[:n_x, :n_x], full[:n_x, n_x:]
    return np.ascontiguousarray(ad.transpose(1, 2, 0)), np.ascontiguousarray(bd.transpose(1, 2, 0))


def run_batch(blocks: list[tuple[slice, np.ndarray]], forcing: np.ndarray, hist: np.ndarray) -> np.ndarray:
    """x[k+1] = A x[k] + f[k] for every design at once, in place in ``hist`` (n x states x P,
    ``hist[0]`` the initial states): ``blocks`` are (state slice, its A: states x states x P),
    the states of different blocks never coupled; ``forcing`` (n - 1 x states x P). The
    einsum writes into ``hist`` (out=: no temporaries)."""
    for k in range(hist.shape[0] - 1):
        for sx, ad in blocks:
            np.einsum("ijp,jp->ip", ad, hist[k, sx], out=hist[k + 1, sx])
        hist[k + 1] += forcing[k]
    return hist


def modal_recursion(hist: np.ndarray, e: np.ndarray) -> np.ndarray:
    """eta[k+1] = e eta[k] + w[k] for many scalar modes at once, in place in ``hist`` (n x ...,
    ``hist[0]`` the initial values, ``hist[k + 1]`` holding w[k] on entry): one multiply and
    one add per time step over every mode of every design (``e`` broadcast against
    ``hist[k]``), the elementwise loops compiled in numpy. Measured on this machine for 1,012
    steps of 7,168 modes: 14 ms; LAPACK's bidiagonal solve (zgtsv) of the same recursion laid
    end to end: 0.43 s."""
    tmp = np.empty_like(hist[0])
    for k in range(1, hist.shape[0]):
        np.multiply(hist[k - 1], e, out=tmp)
        np.add(hist[k], tmp, out=hist[k])
    return hist


@dataclass(frozen=True)
class DiscreteSystem:
    """x[i+1] = a x[i] + b u[i] + drift, outputs y[i] = s0 + c x[i] + d u[i]."""

    a: np.ndarray
    b: np.ndarray
    drift: np.ndarray
    c: np.ndarray
    d: np.ndarray
    s0: np.ndarray

    @functools.cached_property
    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues and eigenvectors of ``a`` (computed once)."""
        return np.linalg.eig(self.a)

    @property
    def spectral_radius(self) -> float:
        """The largest |eigenvalue| of ``a``: below 1 for a stable step."""
        return float(np.max(np.abs(self.modes[0])))

    @property
    def slowest_decay_steps(self) -> float:
        """The decay time of the slowest mode, in steps."""
        return float(-1.0 / np.log(min(self.spectral_radius, 1.0 - 1e-12)))


def _direct_history(lin: DiscreteSystem, u: np.ndarray, x0: np.ndarray):
    """The plain recursion (a Python loop): the state after the last input and the outputs."""
    x = x0.copy()
    out = np.empty((lin.c.shape[0], u.shape[1]))
    for i in range(u.shape[1]):
        out[:, i] = lin.c @ x + lin.d @ u[:, i]
        x = lin.a @ x + lin.b @ u[:, i] + lin.drift
    return x, out


def respond(lin: DiscreteSystem, u: np.ndarray, x0: np.ndarray | None = None, direct: bool = False,
            outputs_from: int = 0):
    """Drive the system with inputs u (inputs x n) from x0 (default: at rest on the first input).

    Returns the state after the last input and the outputs (outputs x (n - outputs_from), s0
    included) at the input times from ``outputs_from`` on. The recursion runs in the modal
    coordinates of ``a`` (one scalar filter per real mode or complex-conjugate pair,
    scipy.signal.lfilter) with elementwise array operations: no matrix products over the
    history, which a multithreaded BLAS on a busy machine makes 10-30 times slower. The modes
    that decay within FAST_MODE_STEPS steps (the loop closures' relaxation) are exact over
    their memory at the end of the history and quasi-static, to first order in the input's
    rate, in the outputs before it (1e-3 of the outputs' RMS on the study's road, 1e-5 of the
    Wk filters' state). ``direct`` (or an ill-conditioned eigenbasis) runs the plain recursion.
    """
    k = lin.a.shape[0]
    if x0 is None:
        x0 = np.linalg.solve(np.eye(k) - lin.a, lin.b @ u[:, 0] + lin.drift)
    lam, vec = lin.modes
    if direct or np.linalg.cond(vec) > MAX_MODAL_CONDITION:
        x, out = _direct_history(lin, u, x0)
        return x, out[:, outputs_from:] + lin.s0[:, None]
    vinv = np.linalg.inv(vec)
    keep = lam.imag >= 0.0  # one of each conjugate pair (doubled below) and the real modes
    lam, vec, vinv = lam[keep], vec[:, keep], vinv[keep]
    weight = np.where(lam.imag > 0.0, 2.0, 1.0)
    g = vinv @ np.column_stack([lin.b, lin.drift])  # (modes, 9): inputs, then the constant drift
    eta0 = vinv @ x0
    c = (lin.c @ vec) * weight  # (4, modes)
    n = u.shape[1]
    i0 = int(outputs_from)
    u9 = np.vstack([u, np.ones(n)])
    full = np.zeros((lin.c.shape[0], n))  # outputs; only columns i0.. are computed and returned
    out = full[:, i0:]
    out += lin.s0[:, None]
    for j in range(8):
        out += lin.d[:, j, None] * u[j, i0:]
    steps = -1.0 / np.log(np.maximum(np.abs(lam), 1e-300))  # decay time of each mode, in steps
    fast = steps < FAST_MODE_STEPS
    eta_end = np.empty(lam.size, dtype=complex)
    # slow modes (the car's body and wheel modes): exact over the whole history
    slow = np.flatnonzero(~fast)
    w = _small_matmul(g[slow].real, u9) + 1j * _small_matmul(g[slow].imag, u9)  # modal inputs
    eta = np.empty((slow.size, n), dtype=complex)  # eta[1 .. n] of each slow mode
    for r, m in enumerate(slow):
        eta[r] = signal.lfilter([1.0], [1.0, -lam[m]], w[r], zi=[lam[m] * eta0[m]])[0]
    eta_end[slow] = eta[:, -1]
    if i0 == 0:
        full[:, 0] += np.real(c[:, slow] @ eta0[slow])
    a = max(i0, 1)  # column a holds eta[a] = eta[:, a - 1]
    cs = c[:, slow]
    full[:, a:] += _small_matmul(cs.real, eta[:, a - 1 : -1].real) - _small_matmul(cs.imag, eta[:, a - 1 : -1].imag)
    if fast.any():
        # fast modes (the loop closures' relaxation, a few steps): exact over their memory at the
        # end of the history, quasi-static before it: eta[i] = sum_k mu^k w[i-1-k]
        # = w[i-1] / (1 - mu) - mu / (1 - mu)^2 (w[i-1] - w[i-2]) + O(w'')
        k = int(min(n, np.ceil(FAST_MODE_MEMORY * steps[fast].max()) + 1))
        lf = lam[fast][:, None]
        qs = np.real(c[:, fast] @ (g[fast] / (1.0 - lf)))  # (4, 9)
        qs1 = np.real(c[:, fast] @ (g[fast] * lf / (1.0 - lf) ** 2))
        lo = max(i0, 1)  # quasi-static outputs at columns lo .. n - k - 1 (column i: eta[i])
        if lo < n - k:
            prev = u9[:, lo - 1 : n - k - 1]  # w[i - 1]
            before = u9[:, lo - 2 : n - k - 2] if lo >= 2 else np.hstack([u9[:, :1], u9[:, : n - k - 2]])
            du = prev - before  # w[i - 1] - w[i - 2] (0 at the first column)
            for j in range(9):
                full[:, lo : n - k] += qs[:, j, None] * prev[j] - qs1[:, j, None] * du[j]
        if n == k and i0 == 0:
            full[:, 0] += np.real(c[:, fast] @ eta0[fast])
        for m in np.flatnonzero(fast):
            w = g[m] @ u9[:, n - k :]
            start = eta0[m] if n == k else (g[m] @ u9[:, n - k - 1]) / (1.0 - lam[m])
            after = signal.lfilter([1.0], [1.0, -lam[m]], w, zi=[lam[m] * start])[0]
            eta_end[m] = after[-1]
            if n > k and n - k >= i0:
                full[:, n - k] += np.real(c[:, m] * start)
            a = max(i0, n - k + 1)  # column a holds eta[a], after[a - (n - k) - 1]
            full[:, a:] += np.real(c[:, m, None] * after[None, a - (n - k) - 1 : -1])
    return np.real(vec @ (weight * eta_end)), out


SMALL_PRODUCT = 65536  # multiply-adds per product: below OpenBLAS's threading threshold


def _small_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b (real, a small: modes x inputs) in column blocks small enough that BLAS runs them
    on one thread: on a busy machine a multithreaded product over the history is 10-30 times
    slower than this."""
    cols = max(1, SMALL_PRODUCT // max(1, a.shape[0] * a.shape[1]))
    out = np.empty((a.shape[0], b.shape[1]))
    for i in range(0, b.shape[1], cols):
        out[:, i : i + cols] = a @ b[:, i : i + cols]
    return out
