"""Linkage analysis of each corner from the loop-closure Jacobian (generic over suspensions).

The admissible motion of a corner, with the body held, is the null space of its loop-closure
rows (equality constraints) restricted to its own joints; scaled to unit wheel-centre rise it
gives the spring and damper installation ratios, the arm's angle per wheel travel, and the
effective unsprung masses. Each suspension module names the joints, equalities and force
elements (ridesim.model.suspensions.base).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ridesim.errors import InputError
from ridesim.model.suspensions import suspension_of
from ridesim.names import CORNER_AXLE, CORNERS, HUB, WHEEL_SPIN, corner_part
from ridesim.params import GRAVITY, Vehicle

JOINT_WIDTH = {0: 6, 1: 3, 2: 1, 3: 1}  # free, ball, slide, hinge: degrees of freedom


@dataclass
class CornerKinematics:
    """One corner's linkage at the design pose."""

    spring_ratio: float  # d(spring compression)/d(wheel centre rise)
    damper_ratio: float
    wheel_rate_n_per_m: float  # static stiffness at the wheel centre, parallel travel
    wheel_damping_n_s_per_m: float
    unsprung_mass_kg: float  # kinetic-energy equivalent at the wheel centre
    unsprung_weight_mass_kg: float  # sum m_i dz_i/dz_wheel (what the tyre carries directly)
    arm_angle_per_m: float = 0.0  # d(arm hinge angle)/d(wheel rise), signed


def corner_dofs(m: mujoco.MjModel, vehicle: Vehicle, corner: str) -> list[int]:
    """Degrees of freedom of a corner's own joints (the arm hinge first)."""
    suspension = suspension_of(vehicle, CORNER_AXLE[corner])
    dofs: list[int] = []
    for part in suspension.joints:
        j = m.joint(corner_part(corner, part))
        width = JOINT_WIDTH[int(j.type[0])]
        dofs += list(range(int(j.dofadr[0]), int(j.dofadr[0]) + width))
    return dofs


def arm_dof(m: mujoco.MjModel, vehicle: Vehicle, corner: str) -> int:
    """The degree of freedom of the hinge that carries a corner's travel stops."""
    return int(m.joint(corner_part(corner, suspension_of(vehicle, CORNER_AXLE[corner]).arm)).dofadr[0])


def loop_rows(m, d, vehicle, corner) -> list[int]:
    """The constraint rows of ``d`` (after mj_forward) that close one corner's loops."""
    suspension = suspension_of(vehicle, CORNER_AXLE[corner])
    eq_ids = {m.equality(corner_part(corner, e)).id for e in suspension.loop_equalities}
    return [i for i in range(d.nefc)
            if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and d.efc_id[i] in eq_ids]


def corner_motion(m, d, vehicle, corner) -> np.ndarray:
    """Generalised velocity of one corner per unit wheel-centre rise (body held fixed)."""
    suspension = suspension_of(vehicle, CORNER_AXLE[corner])
    dofs = corner_dofs(m, vehicle, corner)
    rows = loop_rows(m, d, vehicle, corner)
    if rows:
        jac = d.efc_J.reshape(d.nefc, m.nv)[np.ix_(rows, dofs)]
        _, s, vt = np.linalg.svd(jac)
        rank = int(np.sum(s > 1e-9 * max(s.max(), 1.0)))
        if len(dofs) - rank != 1:
            raise InputError(
                f"{CORNER_AXLE[corner]} hardpoints: the {corner} {suspension.kind} linkage has "
                f"{len(dofs) - rank} degrees of freedom instead of 1 (check its hardpoints)"
            )
        n_local = vt[-1]
    elif len(dofs) == 1:
        n_local = np.ones(1)
    else:
        raise InputError(f"{corner} {suspension.kind}: {len(dofs)} joints but no loop closure")
    full = np.zeros(m.nv)
    full[dofs] = n_local
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, m.site(corner_part(corner, HUB)).id)
    vz = float(jacp[2] @ full)
    if abs(vz) < 1e-6:
        raise InputError(f"hardpoints: the {corner} wheel cannot move vertically")
    return full / vz


PROJECTION_TOL = 1e-10  # loop-closure residual after each step along the travel, m


def close_loops(m, d, vehicle, corner: str, dofs) -> None:
    """Close one corner's loops again (Gauss-Newton on the equality residuals, its own joints
    ``dofs`` only), then ``mj_forward``."""
    for _ in range(20):
        mujoco.mj_forward(m, d)
        rows = np.array(loop_rows(m, d, vehicle, corner), dtype=int)
        if rows.size == 0 or np.max(np.abs(d.efc_pos[rows])) < PROJECTION_TOL:
            return
        jac = d.efc_J.reshape(d.nefc, m.nv)[np.ix_(rows, dofs)]
        step = np.zeros(m.nv)
        step[dofs] = -np.linalg.lstsq(jac, d.efc_pos[rows], rcond=None)[0]
        mujoco.mj_integratePos(m, d.qpos, step, 1.0)
    mujoco.mj_forward(m, d)


def walk_travel(m, vehicle, corner: str, travels_m, sign: float):
    """Walk one corner of the compiled car ``m`` from its design pose (qpos0, the body held
    there) to each wheel-centre travel of ``travels_m`` in turn (magnitudes rising from 0; ``sign``
    +1 jounce, -1 rebound): each step follows the corner's motion and closes its loops again.
    Yields (the ``MjData``, the hub's rise from the design pose as reached) at each travel; the
    data is the same object, moved on: read it before the next."""
    dofs = corner_dofs(m, vehicle, corner)
    hub_site = m.site(corner_part(corner, HUB)).id
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    z0 = float(d.site_xpos[hub_site][2])
    for travel in travels_m:
        q = corner_motion(m, d, vehicle, corner)  # per unit wheel rise
        z_before = float(d.site_xpos[hub_site][2])
        mujoco.mj_integratePos(m, d.qpos, q, z0 + sign * travel - z_before)
        close_loops(m, d, vehicle, corner, dofs)
        yield d, float(d.site_xpos[hub_site][2]) - z0


def ratios_at(m: mujoco.MjModel, vehicle: Vehicle, qpos: np.ndarray, corner: str) -> dict[str, float]:
    """Installation ratios and effective masses of one corner at a pose."""
    suspension = suspension_of(vehicle, CORNER_AXLE[corner])
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    q = corner_motion(m, d, vehicle, corner)
    if "tendon" in (suspension.spring.kind, suspension.damper.kind):
        # tendon velocities for qvel = q are the tendon Jacobian times q
        d.qvel[:] = q
        mujoco.mj_forward(m, d)
    spring_ratio = -suspension.spring.rate(m, d, q, corner)
    damper_ratio = -suspension.damper.rate(m, d, q, corner)
    gain = float(q[arm_dof(m, vehicle, corner)])
    mass_matrix = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mass_matrix)
    # gravity-effective unsprung mass: sum over corner bodies of m_i * dz_com_i/dz_wheel
    weight_mass = 0.0
    jacp = np.zeros((3, m.nv))
    for b in range(m.nbody):
        if m.body(b).name.startswith(corner + "_"):
            mujoco.mj_jacBodyCom(m, d, jacp, None, b)
            weight_mass += float(m.body_mass[b] * (jacp[2] @ q))
    # kinetic-energy mass with the wheel free to spin: minimise over the spin rate, so the
    # wheel's polar inertia does not count when its carrier rotates (it freewheels)
    spin = int(m.joint(corner_part(corner, WHEEL_SPIN)).dofadr[0])
    q_free = q.copy()
    q_free[spin] = -(mass_matrix[spin] @ q) / mass_matrix[spin, spin]
    return {"q": q, "spring_ratio": spring_ratio, "damper_ratio": damper_ratio, "gain": gain,
            "weight_mass": weight_mass, "kinetic_mass": float(q_free @ mass_matrix @ q_free)}


def corner_kinematics(
    m: mujoco.MjModel, vehicle: Vehicle, spring_force_n: dict[str, float] | None = None
) -> dict[str, CornerKinematics]:
    """Installation ratios, wheel rates and effective unsprung masses at the model's qpos0.

    The wheel rate is the static stiffness at the wheel centre (body held):
    k_spring * r^2 + F_spring * dr/dz + g * d(m_w)/dz, the derivative of the push that holds
    the wheel, F_spring r + g m_w (r the spring ratio, m_w the gravity-effective unsprung
    mass). The second term (the preload acting through a ratio that changes with travel) is
    +12 % on the baseline MacPherson strut and -5 % on the double wishbone; both terms are
    omitted when the preload is not yet known.
    """
    out = {}
    h = 0.002  # wheel travel step for the derivatives, m
    for corner in CORNERS:
        ax = vehicle.axle(CORNER_AXLE[corner])
        r0 = ratios_at(m, vehicle, m.qpos0, corner)
        rate = ax.spring_rate_n_per_m * r0["spring_ratio"] ** 2
        if spring_force_n is not None:
            ends = []
            for sign in (1.0, -1.0):
                qpos = m.qpos0.copy()
                mujoco.mj_integratePos(m, qpos, sign * h * r0["q"], 1.0)
                ends.append(ratios_at(m, vehicle, qpos, corner))
            dr = (ends[0]["spring_ratio"] - ends[1]["spring_ratio"]) / (2 * h)
            dmw = (ends[0]["weight_mass"] - ends[1]["weight_mass"]) / (2 * h)
            rate += spring_force_n[corner] * dr + GRAVITY * dmw
        out[corner] = CornerKinematics(
            spring_ratio=r0["spring_ratio"],
            damper_ratio=r0["damper_ratio"],
            wheel_rate_n_per_m=rate,
            wheel_damping_n_s_per_m=ax.damper_n_s_per_m * r0["damper_ratio"] ** 2,
            unsprung_mass_kg=r0["kinetic_mass"],
            unsprung_weight_mass_kg=r0["weight_mass"],
            arm_angle_per_m=r0["gain"],
        )
    return out
