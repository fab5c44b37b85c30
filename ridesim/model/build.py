"""Build a simulation-ready car: render, compile, derive preloads and ratios, find equilibrium.

Steps (each checked by tests):
1. render with an analytic first guess and compile;
2. linkage ratios at the design pose from the constraint Jacobian (the admissible motion of
   each corner is the null space of its loop-closure rows): spring/damper installation
   ratios, effective wheel rates and damping, effective unsprung masses;
3. spring preloads from virtual work so that the design pose carries the static tyre loads;
4. settle on a flat road, correct the preloads by the remaining spring-length error, render
   again; the result sits at design ride height.
"""

from __future__ import annotations

import copy
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from ridesim.errors import InputError, RunFailed
from ridesim.model.elements import damper_tangent_n_s_per_m, rigid_limits, spring_tangent_n_per_m
from ridesim.model.kinematics import CornerKinematics, arm_dof, corner_kinematics
from ridesim.model.mjcf import Preload, render
from ridesim.model.reduced import TRAVEL_MARGIN_M, CornerLaws, fit_corner, sample_linkage
from ridesim.model.report import static_tyre_loads, vehicle_report
from ridesim.model.suspensions import suspension_of
from ridesim.model.suspensions.base import hardpoints_in_world, wheel_context
from ridesim.names import AXLE_CORNERS, BODY_JOINTS, CORNER_AXLE, CORNERS, DRIVE, WHEEL_REL, corner_part
from ridesim.params import GRAVITY, Vehicle
from ridesim.params.schema import ELEMENT_KEYS
from ridesim.tyre.structures import STRUCTURES, TENDON


@dataclass
class BuiltCar:
    """A compiled car at design ride height, with what the post-processing needs."""

    vehicle: Vehicle
    source: str | Callable[[], str]  # its MJCF, or what renders it (a car whose numbers were written)
    model: mujoco.MjModel
    timestep_s: float
    tyres: str  # the tyre structure (ridesim.tyre.structures): tendon, ring or disc
    kinematics: dict[str, CornerKinematics]
    preload: Preload
    qpos_eq: np.ndarray  # static equilibrium on a flat road
    static_loads_n: dict[str, float] = field(default_factory=dict)  # tyre loads at qpos_eq
    wheel_rel_z0: dict[str, float] = field(default_factory=dict)  # hub height in the body frame at qpos_eq
    info: dict = field(default_factory=dict)
    build_time_s: float = 0.0
    render_args: dict = field(default_factory=dict)  # start_x, contact, road_contact: to render its scene again
    # the tendon-tyre model and its data at qpos_eq that gave the static loads and the report
    statics: tuple[mujoco.MjModel, mujoco.MjData] | None = field(default=None, repr=False)

    @property
    def xml(self) -> str:
        """The model's MJCF text (rendered on first use where the numbers were written into a
        compiled model: ``car_for_numbers``)."""
        if callable(self.source):
            self.source = self.source()
        return self.source


def compile_xml(xml: str) -> mujoco.MjModel:
    """Compile MJCF text; a model MuJoCo refuses is bad input (the vehicle's numbers)."""
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:  # mujoco reports XML and model errors as ValueError
        raise InputError(f"model does not compile: {exc}") from None


def _analytic_preload(vehicle: Vehicle, kin: dict[str, CornerKinematics] | None, laws: dict) -> Preload:
    forces, ratios, gains = {}, {}, {}
    for corner in CORNERS:
        axle = CORNER_AXLE[corner]
        load = vehicle.static_corner_load_n(axle)
        if kin is None:
            ratio, m_w = 1.0, vehicle.unsprung.corner_mass_kg(axle)
        else:
            ratio, m_w = kin[corner].spring_ratio, kin[corner].unsprung_weight_mass_kg
            gains[corner] = kin[corner].arm_angle_per_m
        # virtual work along the corner's motion: F_spring * ratio = F_tyre - g * sum m_i dz_i
        forces[corner] = (load - GRAVITY * m_w) / ratio
        ratios[corner] = ratio
    return Preload(forces, ratios, gains, laws=laws)


def flat_road_ctrl(m: mujoco.MjModel, vehicle: Vehicle, speed_mps: float = 0.0,
                   tyres: str = TENDON.name) -> np.ndarray:
    """Controls of a road-following car standing (or driving) on a flat road at z = 0."""
    ctrl = np.zeros(m.nu)
    for corner in CORNERS:
        for a in STRUCTURES[tyres].actuators(vehicle, corner, CORNER_AXLE[corner]):
            ctrl[m.actuator(a.name).id] = a.ctrl_flat
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, DRIVE) >= 0:
        ctrl[m.actuator(DRIVE).id] = speed_mps
    return ctrl


SETTLE_BODY_DAMPING_PER_KG_RAD = 4.0  # N s/m per kg of car and rad/s: about critical for its 1-2 Hz body modes
SETTLE_ARM_DAMPING = 200.0  # N m s/rad (or N s/m) on each suspension arm while settling


def settle(m: mujoco.MjModel, vehicle: Vehicle, seconds: float = 3.0) -> mujoco.MjData:
    """Static equilibrium on a flat road: step with extra body and wheel damping, no speed."""
    d = mujoco.MjData(m)
    saved = m.dof_damping.copy()
    total_mass = vehicle.body.sprung_mass_kg + vehicle.unsprung.total_mass_kg
    for key in ("z", "pitch", "roll"):
        dof = int(m.joint(BODY_JOINTS[key]).dofadr[0])
        m.dof_damping[dof] += SETTLE_BODY_DAMPING_PER_KG_RAD * total_mass * 2 * np.pi
    for corner in CORNERS:
        m.dof_damping[arm_dof(m, vehicle, corner)] += SETTLE_ARM_DAMPING
    try:
        d.ctrl[:] = flat_road_ctrl(m, vehicle)
        for _ in range(int(seconds / m.opt.timestep)):
            mujoco.mj_step(m, d)
    finally:
        m.dof_damping[:] = saved
    if not np.isfinite(d.qpos).all() or any(w.number for w in d.warning):
        raise RunFailed(
            f"static equilibrium diverged at timestep {m.opt.timestep} s (the step is too large "
            "for this design's stiffest mode)"
        )
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return d


def _corrected_preload(m, d, vehicle: Vehicle, preload: Preload) -> Preload:
    """Shift each spring's preload by its length error at equilibrium (exact for linear springs)."""
    forces = dict(preload.spring_force_n)
    d0 = mujoco.MjData(m)
    mujoco.mj_forward(m, d0)
    for corner in CORNERS:
        k = vehicle.axle(CORNER_AXLE[corner]).spring_rate_n_per_m
        spring = suspension_of(vehicle, CORNER_AXLE[corner]).spring
        design = spring.design_length(m, corner)
        design = spring.length(m, d0, corner) if design is None else design
        extra_compression = design - spring.length(m, d, corner)
        forces[corner] += k * extra_compression
    return Preload(forces, preload.spring_ratio, preload.arm_angle_per_m, laws=preload.laws)  # design positions


CANONICAL_SPRING_N_PER_M = 2.0e4  # springs and dampers used for the geometry stage
CANONICAL_DAMPER_N_S_PER_M = 1.0e3


@dataclass(frozen=True)
class Geometry:
    """What does not depend on the spring rates and damper values of a vehicle."""

    kinematics: dict[str, CornerKinematics]  # with the canonical spring rates
    preload: Preload  # static spring forces, ratios, equilibrium spring positions
    qpos_eq: np.ndarray


def _canonical(vehicle: Vehicle) -> Vehicle:
    """The vehicle with fixed spring rates and damper values and none of the force elements of
    ridesim.params.elements (its geometry stage's key): tables and stops do not move the static
    pose (a spring table's preload is solved on its curve from the same static force), and the
    compliances are set to sit at 0 in it."""
    values = {"spring_rate_n_per_m": CANONICAL_SPRING_N_PER_M, "damper_n_s_per_m": CANONICAL_DAMPER_N_S_PER_M}

    def axle(a):
        return a.model_copy(update=values | {k: None for k in ELEMENT_KEYS if k in type(a).model_fields})

    return vehicle.model_copy(update={"front": axle(vehicle.front), "rear": axle(vehicle.rear)})


@functools.lru_cache(maxsize=16)
def _geometry_stage(canonical_json: str, timestep_s: float) -> Geometry:
    """Kinematics, static spring forces and the equilibrium pose (about 0.13 s; cached).

    Spring rates do not change them: the static spring forces follow from the loads and the
    linkage, and a spring whose reference is set to q_eq + F/k holds the same pose for any k.
    """
    vehicle = Vehicle.model_validate_json(canonical_json)
    kw = dict(timestep_s=timestep_s)
    laws = _reduced_laws(vehicle, timestep_s) if vehicle.suspension_model == "reduced" else {}
    m0 = compile_xml(render(vehicle, _analytic_preload(vehicle, None, laws), **kw))
    preload = _analytic_preload(vehicle, corner_kinematics(m0, vehicle), laws)
    m1 = compile_xml(render(vehicle, preload, **kw))
    preload = _corrected_preload(m1, settle(m1, vehicle), vehicle, preload)
    m2 = compile_xml(render(vehicle, preload, **kw))
    kin = corner_kinematics(m2, vehicle, preload.spring_force_n)
    d_eq = settle(m2, vehicle)
    forces, len_eq = {}, {}
    for c in CORNERS:
        spring = suspension_of(vehicle, CORNER_AXLE[c]).spring
        len_eq[c] = spring.length(m2, d_eq, c)
        forces[c] = spring.spring_force(m2, d_eq, c)
    preload = Preload(forces, preload.spring_ratio, preload.arm_angle_per_m, len_eq, laws)
    return Geometry(kin, preload, d_eq.qpos.copy())


def _reduced_laws(vehicle: Vehicle, timestep_s: float) -> dict[str, CornerLaws]:
    """The reduced corners' laws, fitted to the vehicle's own linkage (its geometry stage's
    model at the design pose), sampled over the travel to the rigid limits and a margin."""
    linkage = vehicle.model_copy(update={"suspension_model": "linkage"})
    m = _geometry_model(linkage, timestep_s)
    wc = linkage.wheel_centres()
    laws = {}
    for corner in CORNERS:
        axle = CORNER_AXLE[corner]
        reduced = suspension_of(vehicle, axle)
        if reduced.model != "reduced":
            continue
        params = vehicle.axle(axle)
        jounce, rebound = rigid_limits(params)
        samples = sample_linkage(m, linkage, corner, jounce + TRAVEL_MARGIN_M, rebound + TRAVEL_MARGIN_M)
        points = hardpoints_in_world(params.hardpoints, wc[corner], corner)
        wheel = wheel_context(vehicle, params.wheel_mass_share * vehicle.unsprung.corner_mass_kg(axle))
        laws[corner] = fit_corner(samples, tuple(points[p] for p in reduced.linkage.spring_mounts),
                                  tuple(points[p] for p in reduced.linkage.damper_mounts), wheel["wheel_mass"],
                                  wheel["wheel_inertia"][0], (rebound, jounce))
    return laws


def build_car(
    vehicle: Vehicle,
    *,
    timestep_s: float = 0.001,
    tyres: str = TENDON.name,
    start_x: float = 0.0,
    contact: dict | None = None,
    road_contact: dict | None = None,
) -> BuiltCar:
    """Render and compile the car in static equilibrium at design ride height.

    ``tyres`` (the tyre structure's name), ``contact`` and ``road_contact`` are passed to
    ridesim.model.mjcf.render (the tyre couplings choose them). The static loads and the vehicle
    report always come from the car with tendon tyres (every structure carries the same static
    load). The geometry stage is shared by every vehicle that differs only in its springs and
    dampers (a design sweep or an optimisation), so such a build costs a render and a
    compile (a few ms) and gives exactly the same model as a build from scratch.
    """
    t0 = time.perf_counter()
    geo = _geometry_stage(_canonical(vehicle).model_dump_json(), float(timestep_s))
    kin = _design_kinematics(vehicle, geo)
    kw = dict(timestep_s=timestep_s, start_x=start_x)
    follow = dict(tyres=TENDON.name, contact=None, road_contact=None)  # the car that gives the static loads
    xml_follow = render(vehicle, geo.preload, **follow, **kw)
    m_follow = compile_xml(xml_follow)
    d_eq = mujoco.MjData(m_follow)
    d_eq.qpos[:] = geo.qpos_eq if m_follow.nq == geo.qpos_eq.size else _map_qpos(_geometry_model(vehicle, timestep_s),
                                                                                    geo.qpos_eq, m_follow)
    d_eq.ctrl[:] = flat_road_ctrl(m_follow, vehicle)
    mujoco.mj_forward(m_follow, d_eq)
    qpos_eq = d_eq.qpos.copy()
    asked = dict(tyres=tyres, contact=contact, road_contact=road_contact)
    xml, model = xml_follow, m_follow
    if asked != follow:  # another structure or a road in the model: its own model, the same pose
        xml = render(vehicle, geo.preload, **asked, **kw)
        model = compile_xml(xml)
        qpos_eq = _map_qpos(m_follow, qpos_eq, model)
    car = BuiltCar(vehicle, xml, model, timestep_s, tyres, kin, geo.preload, qpos_eq,
                   render_args=dict(start_x=start_x, contact=contact, road_contact=road_contact),
                   statics=(m_follow, d_eq))
    car.static_loads_n = static_tyre_loads(m_follow, d_eq)
    car.wheel_rel_z0 = {c: float(d_eq.sensordata[m_follow.sensor(corner_part(c, WHEEL_REL)).adr[0] + 2])
                        for c in CORNERS}
    car.info = vehicle_report(vehicle, car.kinematics, car.preload, m_follow, d_eq)
    if geo.preload.laws:  # the reduced corners: how far each is from its linkage over the travel
        car.info["reduced_path_error"] = {c: laws.path_error for c, laws in geo.preload.laws.items()}
    car.build_time_s = time.perf_counter() - t0
    return car


@functools.lru_cache(maxsize=4)
def _geometry_model_cached(canonical_json: str, timestep_s: float) -> mujoco.MjModel:
    vehicle = Vehicle.model_validate_json(canonical_json)
    return compile_xml(render(vehicle, _geometry_stage(canonical_json, timestep_s).preload, timestep_s=timestep_s))


def _geometry_model(vehicle: Vehicle, timestep_s: float) -> mujoco.MjModel:
    """The geometry stage's model (no compliances): the joints its equilibrium pose is given in."""
    return _geometry_model_cached(_canonical(vehicle).model_dump_json(), float(timestep_s))


def _design_kinematics(vehicle: Vehicle, geo: Geometry) -> dict[str, CornerKinematics]:
    """The geometry stage's kinematics with the vehicle's own springs and dampers (their tangents
    at the static pose)."""
    kin = {}
    for c in CORNERS:
        axle = vehicle.axle(CORNER_AXLE[c])
        base = geo.kinematics[c]
        # the force elements' tangents at the static pose (ridesim.model.elements): the linear values
        # of a car without tables
        k_r2 = spring_tangent_n_per_m(axle, geo.preload.spring_force_n[c]) * base.spring_ratio**2
        geometric = base.wheel_rate_n_per_m - CANONICAL_SPRING_N_PER_M * base.spring_ratio**2
        kin[c] = replace(base, wheel_rate_n_per_m=k_r2 + geometric,
                         wheel_damping_n_s_per_m=damper_tangent_n_s_per_m(axle) * base.damper_ratio**2)
    return kin


# vehicle entries that a compiled car takes as numbers only (Suspension.write_numbers): a car
# that differs from another in these alone is that car with its arrays rewritten
NUMBER_ENTRIES = {"front": ("spring_rate_n_per_m", "damper_n_s_per_m", "twist_beam_torsion_n_m_per_rad"),
                  "rear": ("spring_rate_n_per_m", "damper_n_s_per_m", "twist_beam_torsion_n_m_per_rad")}


def _without_numbers(vehicle: Vehicle) -> dict:
    raw = vehicle.model_dump(mode="json")
    for section, keys in NUMBER_ENTRIES.items():
        for key in keys:
            raw[section].pop(key, None)
    return raw


def numbers_only(base: Vehicle, vehicle: Vehicle) -> bool:
    """Whether ``vehicle`` differs from ``base`` in NUMBER_ENTRIES alone (springs, dampers, the
    twist beam's torsion): then ``car_for_numbers`` gives its car from base's. A car with force
    element tables (ridesim.model.elements) is always built: its tables' terms follow its numbers."""
    if any(getattr(v.axle(a), key, None) is not None for v in (base, vehicle) for a in ("front", "rear")
           for key in ELEMENT_KEYS):
        return False
    return _without_numbers(base) == _without_numbers(vehicle)


def car_for_numbers(base: BuiltCar, vehicle: Vehicle) -> BuiltCar:
    """The car of ``vehicle`` from ``base`` (built by ``build_car``) without rendering or
    compiling: a copy of base's compiled model with the vehicle's springs (rate and the reference
    that holds the static spring force), dampers and twist-beam torsion written into its arrays
    (each suspension's ``write_numbers``), the kinematics' wheel rates and damping, and the
    vehicle report from them. The static pose, the spring forces, the static tyre loads and the
    hub heights are base's: the geometry stage (``_geometry_stage``) does not depend on the
    springs and dampers, and the beam carries no torsion at the symmetric static pose. Equal to
    ``build_car(vehicle, ...)``: every array of the model the same, bit for bit, for springs
    and dampers (tests); a changed beam differs only by the rounding of the settled pose that
    build_car computes again for it. The MJCF text is rendered on first use (``BuiltCar.xml``).

    Raises ValueError where the vehicles differ in more than those numbers (``numbers_only``).
    """
    if not numbers_only(base.vehicle, vehicle):
        raise ValueError("car_for_numbers: the vehicles differ in more than springs, dampers and the twist beam")
    t0 = time.perf_counter()
    m = copy.copy(base.model)
    for axle, corners in AXLE_CORNERS.items():
        suspension_of(vehicle, axle).write_numbers(m, vehicle, axle, corners, base.preload)
    m_follow, d_follow = base.statics
    if m_follow is base.model:  # tendon tyres: the model gives the statics itself
        m_follow = m
    else:
        m_follow = copy.copy(m_follow)
        for axle, corners in AXLE_CORNERS.items():
            suspension_of(vehicle, axle).write_numbers(m_follow, vehicle, axle, corners, base.preload)
    d_eq = mujoco.MjData(m_follow)
    d_eq.qpos[:], d_eq.ctrl[:] = d_follow.qpos, d_follow.ctrl
    mujoco.mj_forward(m_follow, d_eq)
    # base's geometry stage (cached): its kinematics with the vehicle's springs and dampers
    geo = _geometry_stage(_canonical(base.vehicle).model_dump_json(), float(base.timestep_s))
    kin = _design_kinematics(vehicle, geo)
    render_args = dict(base.render_args)
    source = functools.partial(_render_built, vehicle, base.preload, base.timestep_s, base.tyres, render_args)
    car = BuiltCar(vehicle, source, m, base.timestep_s, base.tyres, kin, base.preload, base.qpos_eq.copy(),
                   static_loads_n=dict(base.static_loads_n), wheel_rel_z0=dict(base.wheel_rel_z0),
                   render_args=render_args, statics=(m_follow, d_eq))
    car.info = vehicle_report(vehicle, kin, base.preload, m_follow, d_eq)
    if "reduced_path_error" in base.info:
        car.info["reduced_path_error"] = base.info["reduced_path_error"]
    car.build_time_s = time.perf_counter() - t0
    return car


def _render_built(vehicle: Vehicle, preload: Preload, timestep_s: float, tyres: str, render_args: dict) -> str:
    """The MJCF text ``build_car`` renders for a car (its own tyres, contact and road)."""
    return render(vehicle, preload, timestep_s=timestep_s, tyres=tyres, **render_args)


def _map_qpos(src: mujoco.MjModel, qpos: np.ndarray, dst: mujoco.MjModel) -> np.ndarray:
    """A pose of one model in another that has the same joints and more (belts at 0)."""
    out = dst.qpos0.copy()
    for j in range(src.njnt):
        name = src.joint(j).name
        a, b = int(src.jnt_qposadr[j]), int(dst.joint(name).qposadr[0])
        width = {0: 7, 1: 4, 2: 1, 3: 1}[int(src.jnt_type[j])]
        out[b : b + width] = qpos[a : a + width]
    return out
