"""The study's 7-DOF linear full-car model (docs/notes.md#seven-dof), fed by the multibody car's
effective parameters, as an analysis tool and a fast screen.

q = [z, phi, theta, z_fl, z_fr, z_rl, z_rr] (heave up, roll +left side up, pitch +nose
down, wheel centres up). Body corner displacement z_si = z + y_i phi - x_i theta with x, y
from the CoG (x forward, y left). Suspension (wheel-rate) forces act on the deflection
d_i = z_ui - z_si (+ jounce); the twist beam is an anti-roll spring on d_rl - d_rr; tyres
are spring-dampers to the road input q_i. M q'' + C q' + K q = K_t q_road + C_t q_road'.

Effective values come from the MuJoCo car (ridesim.model.build): wheel rates including the
preload's geometric stiffness, wheel damping c r^2, kinetic-energy-equivalent unsprung
masses, the beam's equivalent anti-roll rate. Random-road responses use ISO 8608 spectra
with the wheelbase delay and the isotropic left/right coherence (docs/notes.md#iso-8608).

For a left/right-symmetric car the model splits exactly into a symmetric part (heave,
pitch, in-phase wheels) driven by (qL + qR)/2 and an antisymmetric part (roll, anti-phase
wheels) driven by (qL - qR)/2; the two inputs are uncorrelated with PSDs G (1 +- rho)/2.
``batch_rms`` uses that to screen thousands of designs per second.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ridesim import comfort
from ridesim.lti import run_batch, zoh
from ridesim.names import AXLE_CORNERS, CORNERS, DESIGN_VARIABLES, POINTS, STUDY_VARIABLES, point_az, susp_defl
from roads.iso8608 import coherence, time_psd

_AXLE_SLICE = {"front": slice(0, 2), "rear": slice(2, 4)}
OUTPUTS = ([point_az(p) for p in POINTS] + [f"{c}_tire_dyn_n" for c in CORNERS]
           + [susp_defl(c) for c in CORNERS])


@dataclass(frozen=True)
class LinearCar:
    """Parameters of the 7-DOF model (SI). Per-corner arrays in fl, fr, rl, rr order."""

    ms: float
    ixx: float
    iyy: float
    mu: np.ndarray
    m_extra: np.ndarray  # corner link mass moving with the body corner (sprung side)
    m_couple: np.ndarray  # mass coupling between body corner and wheel
    k_spring: np.ndarray  # spring-rate part of the wheel rate, k r^2 (scales with the spring)
    k_geom: np.ndarray  # preload and gravity part of the wheel rate (does not)
    cs: np.ndarray  # wheel damping c r^2
    kt: np.ndarray
    ct: np.ndarray
    k_arb: tuple[float, float]  # front, rear anti-roll rate between the wheel centres (N/m)
    x: np.ndarray  # corner x from the CoG
    y: np.ndarray
    points: dict  # name -> (x, y) from the CoG
    wheelbase_m: float
    static_load_n: np.ndarray

    @property
    def ks(self) -> np.ndarray:
        return self.k_spring + self.k_geom

    @classmethod
    def from_car(cls, car) -> LinearCar:
        """Effective parameters of a built multibody car (ridesim.build.BuiltCar).

        Link masses move with both the body and the wheel. With the corner parts' velocity
        v = z_s' (1 - q) + z_w' q (q: their motion per unit wheel travel relative to the
        body), their kinetic energy gives per corner a wheel mass m_k = q'Mq, a mass on the
        body corner m_tot - 2 m_w + m_k and a coupling m_w - m_k, where m_w = sum m_i dz_i/dz
        (exact, and the total mass is conserved).
        """
        from ridesim.model.elements import spring_tangent_n_per_m

        v = car.vehicle
        kin = [car.kinematics[c] for c in CORNERS]
        a, b = v.body.cog_to_front_axle_m, v.body.cog_to_rear_axle_m
        ixx, iyy, _ = v.body.inertia_kg_m2
        corner_parts = {c: sum(float(car.model.body_mass[i]) for i in range(car.model.nbody)
                               if car.model.body(i).name.startswith(c + "_")) for c in CORNERS}
        m_k = np.array([k.unsprung_mass_kg for k in kin])
        m_w = np.array([k.unsprung_weight_mass_kg for k in kin])
        m_tot = np.array([corner_parts[c] for c in CORNERS])
        xs = np.array([a, a, -b, -b])
        ys = np.array([v.front.track_m / 2, -v.front.track_m / 2, v.rear.track_m / 2, -v.rear.track_m / 2])
        axle_of = {c: a for a, cs in AXLE_CORNERS.items() for c in cs}
        # the spring's tangent at the static pose (a progressive spring's slope there; a top mount
        # in series): ridesim.model.elements, as the build's wheel rate
        k_spring = np.array([spring_tangent_n_per_m(v.axle(axle_of[c]), car.preload.spring_force_n[c])
                             * k.spring_ratio**2 for c, k in zip(CORNERS, kin)])
        arb = {a: car.info["axles"][a]["antiroll_rate_n_per_m"] for a in AXLE_CORNERS}
        points = {p: (getattr(v.points, p)[0] + a, getattr(v.points, p)[1]) for p in POINTS}
        return cls(
            ms=v.body.sprung_mass_kg, ixx=ixx, iyy=iyy, mu=m_k,
            m_extra=m_tot - 2 * m_w + m_k, m_couple=m_w - m_k,
            k_spring=k_spring,
            k_geom=np.array([k.wheel_rate_n_per_m for k in kin]) - k_spring,
            cs=np.array([k.wheel_damping_n_s_per_m for k in kin]),
            # the tyre's tangent stiffness at its static deflection (the MF law is progressive)
            kt=np.array([v.tyre.stiffness_n_per_m(v.static_tyre_deflection_m(axle_of[c])) for c in CORNERS]),
            ct=np.full(4, v.tyre.vertical_damping_n_s_per_m),
            k_arb=(arb["front"], arb["rear"]),
            x=xs, y=ys,
            points=points, wheelbase_m=a + b,
            static_load_n=np.array([car.static_loads_n[c] for c in CORNERS]),
        )

    def scaled(self, factors: dict[str, float]) -> LinearCar:
        """Design factors (ridesim.names.DESIGN_VARIABLES, the optimiser's variables) applied to
        the model's effective values: spring rates, damping, tyre stiffness, anti-roll rate."""
        ks, cs, kt, k_arb = self.k_spring.copy(), self.cs.copy(), self.kt.copy(), list(self.k_arb)
        for name, f in factors.items():
            var = DESIGN_VARIABLES[name]
            sel = _AXLE_SLICE.get(var.axle)
            if var.element == "spring":
                ks[sel] *= f
            elif var.element == "damper":
                cs[sel] *= f
            elif var.element == "tyre_stiffness":
                kt *= f
            elif var.element == "antiroll":
                k_arb[0 if var.axle == "front" else 1] *= f
            else:
                raise ValueError(f"design variable {name}: the linear model has no {var.element}")
        return replace(self, k_spring=ks, cs=cs, kt=kt, k_arb=(k_arb[0], k_arb[1]))


def _deflection_map(p: LinearCar) -> np.ndarray:
    """T (4 x 7): suspension deflections d = T q (+ jounce)."""
    t = np.zeros((4, 7))
    t[:, 0] = -1.0
    t[:, 1] = -p.y
    t[:, 2] = p.x
    t[:, 3:] = np.eye(4)
    return t


def _suspension_stiffness(p: LinearCar, ks: np.ndarray) -> np.ndarray:
    k = np.diag(ks).astype(float)
    for axle, (i, j) in enumerate(((0, 1), (2, 3))):
        k_arb = p.k_arb[axle]
        k[np.ix_([i, j], [i, j])] += k_arb * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return k


def matrices(p: LinearCar):
    """M, C, K (7 x 7) and the road-input matrices K_t, C_t (7 x 4)."""
    t = _deflection_map(p)
    m = np.diag([p.ms, p.ixx, p.iyy, *p.mu])
    for i in range(4):
        corner = np.zeros(7)
        corner[:3] = [1.0, p.y[i], -p.x[i]]  # body corner displacement row
        wheel = np.zeros(7)
        wheel[3 + i] = 1.0
        m += p.m_extra[i] * np.outer(corner, corner)
        m += p.m_couple[i] * (np.outer(corner, wheel) + np.outer(wheel, corner))
    k = t.T @ _suspension_stiffness(p, p.ks) @ t
    c = t.T @ np.diag(p.cs) @ t
    k[3:, 3:] += np.diag(p.kt)
    c[3:, 3:] += np.diag(p.ct)
    kt = np.zeros((7, 4))
    ct = np.zeros((7, 4))
    kt[3:, :] = np.diag(p.kt)
    ct[3:, :] = np.diag(p.ct)
    return m, c, k, kt, ct


def output_matrices(p: LinearCar):
    """Outputs y = D q + E q_road + F q' + G q_road' for displacement-type outputs, and the
    point rows (accelerations are these rows times q'')."""
    n_out = len(OUTPUTS)
    d = np.zeros((n_out, 7))
    e = np.zeros((n_out, 4))
    f = np.zeros((n_out, 7))
    g = np.zeros((n_out, 4))
    for i, pt in enumerate(POINTS):
        xp, yp = p.points[pt]
        d[i, :3] = [1.0, yp, -xp]  # displacement of the point (acceleration after x -w^2)
    for j in range(4):
        row = 4 + j  # tyre dynamic load k_t (q - z_u) + c_t (q' - z_u')
        d[row, 3 + j] = -p.kt[j]
        e[row, j] = p.kt[j]
        f[row, 3 + j] = -p.ct[j]
        g[row, j] = p.ct[j]
    d[8:12] = _deflection_map(p)
    return d, e, f, g


def mode_shapes(p: LinearCar) -> list[tuple[str, float, float, np.ndarray]]:
    """(name, undamped natural frequency Hz, damping ratio, shape), ascending in frequency.

    Each mode is one eigenvector of the damped system; it is named by the coordinate that
    dominates its kinetic energy, and its shape is its displacement part rotated so that the
    largest entry is real and positive (real part, normalised to 1).
    """
    m, c, k, _, _ = matrices(p)
    a = np.block([[np.zeros((7, 7)), np.eye(7)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    lam, vec = np.linalg.eig(a)
    out = []
    for i in np.flatnonzero(lam.imag > 1e-9):
        s = lam[i]
        v = vec[7:, i]  # velocities
        energy = np.abs(v) ** 2 * np.diag(m)
        score = {"heave": energy[0], "roll": energy[1], "pitch": energy[2],
                 "front_axle": energy[3] + energy[4], "rear_axle": energy[5] + energy[6]}
        name = max(score, key=score.get)
        if name.endswith("_axle"):
            i0 = 3 if name == "front_axle" else 5
            same = np.real(v[i0] * np.conj(v[i0 + 1])) > 0
            name = f"{name}_{'hop' if same else 'tramp'}"
        x = vec[:7, i]
        x = x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))
        shape = np.real(x) / np.max(np.abs(x))
        out.append((name, float(abs(s) / (2 * np.pi)), float(-s.real / abs(s)), shape))
    return sorted(out, key=lambda mo: mo[1])


def modes(p: LinearCar) -> list[tuple[str, float, float]]:
    """(name, undamped natural frequency Hz, damping ratio), ascending."""
    return [(name, f, zeta) for name, f, zeta, _ in mode_shapes(p)]


def frf(p: LinearCar, f_hz: np.ndarray) -> np.ndarray:
    """Output FRFs (F x outputs x 4 wheel inputs): accelerations for points (m/s^2 per m),
    N/m for tyre dynamic loads, m/m for deflections."""
    m, c, k, kt, ct = matrices(p)
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    dyn = -(w[:, None, None] ** 2) * m + 1j * w[:, None, None] * c + k
    rhs = kt + 1j * w[:, None, None] * ct
    q = np.linalg.solve(dyn, rhs)  # (F, 7, 4)
    d, e, f, g = output_matrices(p)
    jw = 1j * w[:, None, None]
    y = (d + jw * f) @ q + (e + jw * g)
    y[:, :4] *= -(w[:, None, None] ** 2)  # point accelerations
    return y


def frequency_grid(n: int = 400, f_lo: float = 0.1, f_hi: float = 80.0) -> np.ndarray:
    """Log-spaced frequencies for the PSD route, Hz."""
    return np.geomspace(f_lo, f_hi, n)


def random_road_rms(p: LinearCar, iso_class: str, speed_kmh: float, f_hz: np.ndarray | None = None,
                    track_m: float | None = None) -> dict[str, float]:
    """RMS of every output on an ISO 8608 road: full 7-DOF FRFs, wheelbase delay, coherence.

    Points also get ``{point}_az_wk``, the ISO 2631-1 Wk-weighted RMS.
    """
    f = frequency_grid() if f_hz is None else f_hz
    v = speed_kmh / 3.6
    h = frf(p, f)
    tau = p.wheelbase_m / v
    delay = np.exp(-2j * np.pi * f * tau)
    # inputs q = P u with u = (left, right) front tracks; the rear sees them delayed
    pmat = np.zeros((f.size, 4, 2), dtype=complex)
    pmat[:, 0, 0] = pmat[:, 1, 1] = 1.0
    pmat[:, 2, 0] = pmat[:, 3, 1] = delay
    rho = coherence(f / v, track_m if track_m is not None else float(p.y[0] - p.y[1]))
    g = time_psd(f, iso_class, v)
    su = g[:, None, None] * np.stack([np.stack([np.ones_like(rho), rho], -1),
                                      np.stack([rho, np.ones_like(rho)], -1)], -2)
    hp = h @ pmat  # (F, out, 2)
    psd = np.real(np.einsum("fij,fjk,fik->fi", hp, su, np.conj(hp)))
    out = {}
    wk2 = comfort.weighting_gain(f, "Wk") ** 2
    for i, name in enumerate(OUTPUTS):
        out[name] = float(np.sqrt(np.trapezoid(psd[:, i], f)))
        if i < 4:
            out[name + "_wk"] = float(np.sqrt(np.trapezoid(psd[:, i] * wk2, f)))
    for j, c in enumerate(CORNERS):
        out[f"{c}_rel_dyn_load"] = out[f"{c}_tire_dyn_n"] / p.static_load_n[j]
    return out


def solve_dissipative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve many small systems a x = b (a: ... x n x n, b: ... x n) by elimination, vectorised
    over the leading axes.

    No pivoting is needed: a = K - w^2 M + j w C with C positive definite has a positive
    definite imaginary part, and so does every Schur complement, so no pivot vanishes.
    One LAPACK call per 4 x 4 matrix costs more than the arithmetic; this does n steps of
    array operations instead.
    """
    a = a.copy()
    b = b.copy()
    n = a.shape[-1]
    for k in range(n - 1):
        factor = a[..., k + 1 :, k] / a[..., k, k][..., None]
        a[..., k + 1 :, k:] -= factor[..., None] * a[..., k, None, k:]
        b[..., k + 1 :] -= factor * b[..., k, None]
    x = np.empty_like(b)
    for k in range(n - 1, -1, -1):
        x[..., k] = (b[..., k] - np.sum(a[..., k, k + 1 :] * x[..., k + 1 :], axis=-1)) / a[..., k, k]
    return x


def batch_rms(p: LinearCar, factors: np.ndarray, iso_class: str, speed_kmh: float,
              f_hz: np.ndarray | None = None, chunk: int = 1000) -> dict[str, np.ndarray]:
    """RMS outputs for many designs at once; see ``_batch_rms`` (processed in chunks)."""
    factors = np.atleast_2d(np.asarray(factors, dtype=float))
    parts = [_batch_rms(p, factors[i : i + chunk], iso_class, speed_kmh, f_hz)
             for i in range(0, factors.shape[0], chunk)]
    return {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}


def _batch_rms(p: LinearCar, factors: np.ndarray, iso_class: str, speed_kmh: float,
               f_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """RMS outputs for many designs at once (factors: P x 4 in STUDY_VARIABLES order).

    Uses the exact symmetric/antisymmetric split of a left/right-symmetric car.
    Returns arrays of length P: ``{point}_az_wk``, ``front/rear_rel_dyn_load``,
    ``front/rear_susp_defl_m`` (left corners; equal to the right ones by symmetry).
    """
    if not (np.allclose(p.y[0], -p.y[1]) and np.allclose(p.y[2], -p.y[3])
            and np.allclose(p.mu[0], p.mu[1]) and np.allclose(p.mu[2], p.mu[3])):
        raise ValueError("batch_rms needs a left/right-symmetric car")
    factors = np.atleast_2d(np.asarray(factors, dtype=float))
    # 56 log-spaced lines: within 0.5 % of a 2000-line integral for factors 0.5-2
    f = np.geomspace(0.3, 40.0, 56) if f_hz is None else f_hz
    v = speed_kmh / 3.6
    w = 2 * np.pi * f
    npts, nf = factors.shape[0], f.size
    fac = dict(zip(STUDY_VARIABLES, factors.T))
    ks_f = p.k_spring[0] * fac["front_spring"] + p.k_geom[0]
    ks_r = p.k_spring[2] * fac["rear_spring"] + p.k_geom[2]
    cs_f = p.cs[0] * fac["front_damper"]
    cs_r = p.cs[2] * fac["rear_damper"]
    a, b = p.x[0], -p.x[2]
    tf, tr = p.y[0], p.y[2]  # half tracks
    mf, mr = p.mu[0], p.mu[2]
    ef, er = p.m_extra[0], p.m_extra[2]  # link mass on the body corners
    cf, cr = p.m_couple[0], p.m_couple[2]
    ktf, ktr, ctf, ctr = p.kt[0], p.kt[2], p.ct[0], p.ct[2]
    jw = 1j * w[None, :]
    wsq = (w**2)[None, :]
    zf = (ks_f[:, None] + jw * cs_f[:, None])  # suspension impedance per corner
    zr = (ks_r[:, None] + jw * cs_r[:, None])
    ztf, ztr = ktf + jw * ctf, ktr + jw * ctr
    delay = np.exp(-1j * w * p.wheelbase_m / v)[None, :]
    shape = (npts, nf)

    # symmetric: x = [z, theta, u_f, u_r] (u = in-phase wheel travel); per side, so body terms x2
    s = np.zeros(shape + (4, 4), dtype=np.complex64)  # single precision: a screen, 1e-6 relative
    zf_c, zr_c = -zf - wsq * cf, -zr - wsq * cr  # body corner - wheel coupling
    s[..., 0, 0] = -wsq * (p.ms + 2 * (ef + er)) + 2 * (zf + zr)
    s[..., 0, 1] = s[..., 1, 0] = 2 * (-a * (zf - wsq * ef) + b * (zr - wsq * er))
    s[..., 1, 1] = -wsq * p.iyy + 2 * (a * a * (zf - wsq * ef) + b * b * (zr - wsq * er))
    s[..., 0, 2] = s[..., 2, 0] = 2 * zf_c
    s[..., 0, 3] = s[..., 3, 0] = 2 * zr_c
    s[..., 1, 2] = s[..., 2, 1] = -2 * a * zf_c
    s[..., 1, 3] = s[..., 3, 1] = 2 * b * zr_c
    s[..., 2, 2] = 2 * (-wsq * mf + zf + ztf)
    s[..., 3, 3] = 2 * (-wsq * mr + zr + ztr)
    rhs_s = np.zeros(shape + (4,), dtype=np.complex64)
    rhs_s[..., 2] = 2 * ztf
    rhs_s[..., 3] = 2 * ztr * delay
    xs = solve_dissipative(s, rhs_s)  # per unit symmetric input

    # antisymmetric: x = [phi, u_f, u_r] (left wheel +u, right -u); anti-roll rates act on 2u - 2 t phi
    kf_arb, kr_arb = p.k_arb
    zfa = zf + 2 * kf_arb
    zra = zr + 2 * kr_arb
    an = np.zeros(shape + (3, 3), dtype=np.complex64)
    an[..., 0, 0] = -wsq * p.ixx + 2 * (tf * tf * (zfa - wsq * ef) + tr * tr * (zra - wsq * er))
    an[..., 0, 1] = an[..., 1, 0] = 2 * tf * (-zfa - wsq * cf)
    an[..., 0, 2] = an[..., 2, 0] = 2 * tr * (-zra - wsq * cr)
    an[..., 1, 1] = 2 * (-wsq * mf + zfa + ztf)
    an[..., 2, 2] = 2 * (-wsq * mr + zra + ztr)
    rhs_a = np.zeros(shape + (3,), dtype=np.complex64)
    rhs_a[..., 1] = 2 * ztf
    rhs_a[..., 2] = 2 * ztr * delay
    xa = solve_dissipative(an, rhs_a)

    g = time_psd(f, iso_class, v)
    rho = coherence(f / v, 2 * tf)
    gs, ga = g * (1 + rho) / 2, g * (1 - rho) / 2  # PSDs of (qL + qR)/2 and (qL - qR)/2
    wk2 = comfort.weighting_gain(f, "Wk") ** 2
    out = {}

    def integrate(hs, ha, weight=1.0):
        return np.sqrt(np.trapezoid((np.abs(hs) ** 2 * gs + np.abs(ha) ** 2 * ga) * weight, f, axis=-1))

    for pt in POINTS:
        xp, yp = p.points[pt]
        hs = -wsq * (xs[..., 0] - xp * xs[..., 1])
        ha = -wsq * (yp * xa[..., 0])
        out[f"{pt}_az_wk"] = integrate(hs, ha, wk2)
    # left corners: symmetric and antisymmetric parts add (right: they subtract; same RMS)
    for axle, idx, zt, (xc, yc), load in (("front", (2, 1), ztf, (a, tf), p.static_load_n[0]),
                                          ("rear", (3, 2), ztr, (-b, tr), p.static_load_n[2])):
        ins = 1.0 if axle == "front" else delay
        us, ua = xs[..., idx[0]], xa[..., idx[1]]
        out[f"{axle}_rel_dyn_load"] = integrate(zt * (ins - us), zt * (ins - ua)) / load
        body_s = xs[..., 0] - xc * xs[..., 1]
        body_a = yc * xa[..., 0]
        out[f"{axle}_susp_defl_m"] = integrate(us - body_s, ua - body_a)
    return out


def first_order(minv: np.ndarray, c: np.ndarray, k: np.ndarray, kt: np.ndarray, ct: np.ndarray):
    """x = [q, q'], u = [q_road (4), q_road' (4)]: A and B of x' = A x + B u for
    M q'' + C q' + K q = K_t q_road + C_t q_road' (``minv`` = M^-1)."""
    a = np.block([[np.zeros((7, 7)), np.eye(7)], [-minv @ k, -minv @ c]])
    b = np.block([[np.zeros((7, 8))], [minv @ kt, minv @ ct]])
    return a, b


def state_space(p: LinearCar):
    """x = [q, q'], u = [q_road (4), q_road' (4)]: x' = A x + B u."""
    m, c, k, kt, ct = matrices(p)
    return first_order(np.linalg.inv(m), c, k, kt, ct)


def time_response(p: LinearCar, dt: float, road: np.ndarray, road_rate: np.ndarray) -> dict[str, np.ndarray]:
    """Outputs for road inputs sampled at dt (4 x n heights and rates), zero initial state: the
    exact discretisation for inputs held over each step (zero-order hold) run by the linear
    core (ridesim.lti), as the screen runs it."""
    a, b = state_space(p)
    ad, bd = zoh(a[None], b[None], dt)  # (states, states, 1), (states, inputs, 1)
    u = np.vstack([road, road_rate]).T  # (n, 8)
    hist = np.zeros((u.shape[0], a.shape[0], 1))
    run_batch([(slice(None), ad)], (u[:-1] @ bd[..., 0].T)[..., None], hist)
    x = hist[..., 0]
    qdd = x @ a[7:].T + u @ b[7:].T  # accelerations
    d, e, f, g = output_matrices(p)
    y = x[:, :7] @ d.T + road.T @ e.T + x[:, 7:] @ f.T + road_rate.T @ g.T
    y[:, :4] = qdd[:, :7] @ d[:4].T
    return {name: y[:, i] for i, name in enumerate(OUTPUTS)}


def report(car, iso_class: str, speed_kmh: float) -> tuple[LinearCar, dict]:
    """The 7-DOF model of a built car and what ``ridesim linear`` reports: natural frequencies,
    mode names, damping ratios, random-road RMS of every output and the effective parameters."""
    p = LinearCar.from_car(car)
    named = modes(p)
    result = {
        "vehicle": car.vehicle.name, "speed_kmh": speed_kmh, "iso_class": iso_class,
        "natural_frequencies_hz": [m[1] for m in named],
        "mode_names": [m[0] for m in named],
        "damping_ratios": [m[2] for m in named],
        "rms": random_road_rms(p, iso_class, speed_kmh),
        "parameters": {"sprung_mass_kg": p.ms, "ixx_kg_m2": p.ixx, "iyy_kg_m2": p.iyy,
                       "unsprung_mass_kg": p.mu.tolist(), "wheel_rate_n_per_m": p.ks.tolist(),
                       "wheel_damping_n_s_per_m": p.cs.tolist(), "antiroll_rate_n_per_m": list(p.k_arb),
                       "link_mass_on_body_kg": p.m_extra.tolist(), "mass_coupling_kg": p.m_couple.tolist()},
    }
    validity = elements_validity(car.vehicle)
    if validity:
        result["validity"] = validity
    return p, result


def elements_validity(vehicle) -> dict:
    """Where the linear model (each element's tangent at rest, ridesim.model.elements) stops being
    the car: per axle with force-element tables, the damper velocity of its first knee (along the
    damper) and the wheel travels where the stops engage. Empty for a car without tables."""
    out = {}
    for axle in AXLE_CORNERS:
        a = vehicle.axle(axle)
        entry = {}
        if a.table_damper is not None:
            knees = []
            for branch in (a.table_damper.bump, a.table_damper.rebound):
                pts = np.asarray(branch, dtype=float)
                s = np.diff(pts[:, 1]) / np.diff(pts[:, 0])
                knees += [float(pts[i + 1, 0]) for i in range(len(s) - 1)
                          if abs(s[i + 1] - s[i]) > 1e-9 * max(abs(s).max(), 1.0)]
            if knees:
                entry["damper_first_knee_m_s"] = min(knees)
        if a.jounce_bumper is not None:
            entry["jounce_bumper_gap_m"] = a.jounce_bumper.gap_m
        if a.rebound_stop is not None:
            entry["rebound_stop_gap_m"] = a.rebound_stop.gap_m
        if a.spring is not None:
            entry["spring_table"] = "tangent at the static compression"
        if entry:
            out[axle] = entry | {"note": "the linear model uses each element's tangent at rest: it is this car "
                                         "while the dampers stay below their first knee and the wheels "
                                         "inside the stops' free gaps"}
    return out


def write_linear_file(out, result: dict):
    """Write ``out/linear.json`` (the ``report`` result); returns its path."""
    from pathlib import Path

    from ridesim.io.atomic import write_json_atomic

    path = Path(out) / "linear.json"
    write_json_atomic(path, result)
    return path
