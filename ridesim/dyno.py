"""The virtual dyno: each axle's damper, spring, stops and compliances stroked in MuJoCo, with the
elements exactly as the car has them, and compared with their input curves.

The car is built (ridesim.model.build) and each element of its left corner is read back from the
compiled model: the element's own passive stiffness or damping and every force-clamped affine
actuator on it (ridesim.model.elements). They are put on the coordinate of a one-joint dyno
model (a slide for a damper or spring: the element's length; for the stops the wheel-travel
tendon's length, so the stroke is the wheel travel), which is then driven as a
servo-hydraulic dyno drives a part, by prescribed motion: each sample sets the stroke's
position and velocity and MuJoCo evaluates the forces (``mj_forward``); the dyno's force is
the generalised force the elements put on the stroke.

- The damper: sinusoids of a fixed stroke (``STROKE_M``, 50 mm peak to peak) at rising
  frequency, one per standard dyno peak velocity (``DYNO_VELOCITIES_M_S``, 0.05-1.5 m/s) and per
  velocity of the damper's table; the force at peak bump and rebound velocity gives the
  force-velocity points, each cycle its force-displacement loop.
- The spring, the stops and the compliances: quasi-static strokes (no velocity) over their
  range, force against deflection.
Each is compared with its input: at the table's points (a linear element at the dyno's points),
relative error ``|F_dyno - F_input| / F_input`` within ``TOLERANCE``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from ridesim.model.build import build_car
from ridesim.model.elements import JOUNCE, REBOUND, TRAVEL
from ridesim.model.kinematics import walk_travel
from ridesim.model.suspensions import suspension_of
from ridesim.names import AXLE_CORNERS, corner_part
from ridesim.params import Vehicle

DYNO_VELOCITIES_M_S = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5)
STROKE_M = 0.025  # sinusoid amplitude (a 50 mm stroke, peak to peak)
SAMPLES_PER_CYCLE = 400  # includes both peak velocities exactly (samples 0 and 200)
TOLERANCE = 0.01  # 1 % at the input's points
STROKE_STEP_M = 0.0005  # quasi-static strokes: 0.5 mm steps
COMPLIANCE_STROKE_M = 0.005  # top mount and recession: +-5 mm
PATH_STEP_M = 0.002  # the stops' walk along the car's own path: 2 mm steps


def _actuators_on(m: mujoco.MjModel, trntype, target_id: int, prefix: str = "") -> list[dict]:
    """The car's actuators on one joint or tendon (optionally only those named ``prefix``...)."""
    out = []
    for i in range(m.nu):
        if int(m.actuator_trntype[i]) == int(trntype) and int(m.actuator_trnid[i, 0]) == target_id \
                and m.actuator(i).name.startswith(prefix):
            out.append({"name": m.actuator(i).name, "gear": float(m.actuator_gear[i, 0]),
                        "bias": [float(b) for b in m.actuator_biasprm[i, :3]],
                        "range": [float(r) for r in m.actuator_forcerange[i]],
                        "gain": float(m.actuator_gainprm[i, 0])})
    return out


def _element_xml(kind: str, joint_type: str, passive: dict, actuators: list[dict]) -> str:
    """A one-joint dyno carrying a car element: the passive parts on the joint (``kind`` joint) or
    on a fixed tendon of coefficient 1 over it (``kind`` tendon: its length is the coordinate)."""
    attrs = " ".join(f'{k}="{v!r}"' for k, v in passive.items())
    joint = f'<joint name="stroke" type="{joint_type}" axis="0 0 1" {attrs if kind == "joint" else ""}/>'
    tendon = ""
    target = 'joint="stroke"'
    if kind == "tendon":
        tendon = f'<tendon><fixed name="element" {attrs}><joint joint="stroke" coef="1"/></fixed></tendon>'
        target = 'tendon="element"'
    acts = "".join(
        f'<general name="{a["name"]}" {target} gear="{a["gear"]!r}" gainprm="{a["gain"]!r}" biastype="affine" '
        f'biasprm="{" ".join(repr(b) for b in a["bias"])}" forcelimited="true" '
        f'forcerange="{" ".join(repr(r) for r in a["range"])}"/>' for a in actuators)
    return (f'<mujoco model="dyno"><option timestep="0.001" integrator="implicitfast" gravity="0 0 0"/>'
            f'<worldbody><body name="stroker">{joint}<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
            f'</body></worldbody>{tendon}<actuator>{acts}</actuator></mujoco>')


class Dyno:
    """A compiled one-joint dyno: ``force(q, qdot)`` is the elements' generalised force on it."""

    def __init__(self, xml: str):
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)

    def force(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Generalised force of the elements (passive + actuators) at each (q, qdot), in MuJoCo."""
        m, d = self.model, self.data
        out = np.empty(len(q))
        for i, (x, v) in enumerate(zip(q, qdot)):
            d.qpos[0], d.qvel[0] = x, v
            mujoco.mj_forward(m, d)
            out[i] = d.qfrc_passive[0] + d.qfrc_actuator[0]
        return out


def _compare(x, table, dyno) -> dict:
    """Points of the input against the dyno, relative errors (points where the input is 0 are shown,
    not rated)."""
    table, dyno = np.asarray(table, float), np.asarray(dyno, float)
    rated = np.abs(table) > 0
    err = np.where(rated, np.abs(dyno - table) / np.where(rated, np.abs(table), 1.0), 0.0)
    worst = float(err.max(initial=0.0))
    return {"x": [float(v) for v in x], "input_n": table.tolist(), "dyno_n": dyno.tolist(),
            "error": err.tolist(), "max_error": worst, "within_tolerance": worst <= TOLERANCE}


def _element_terms(m: mujoco.MjModel, element, corner: str, prefix: str):
    """A joint or tendon element of one corner: (is_joint, its id, its clamped actuator terms)."""
    name = element.name(corner)
    if element.kind == "joint":
        j = m.joint(name)
        return True, j.id, _actuators_on(m, mujoco.mjtTrn.mjTRN_JOINT, j.id, corner_part(corner, prefix))
    t = m.tendon(name)
    return False, t.id, _actuators_on(m, mujoco.mjtTrn.mjTRN_TENDON, t.id, corner_part(corner, prefix))


def _damper(car, axle: str, corner: str) -> tuple[dict, dict]:
    """Sinusoidal strokes of the damper: force-velocity points and loops."""
    m, params = car.model, car.vehicle.axle(axle)
    element = suspension_of(car.vehicle, axle).damper
    joint, i, acts = _element_terms(m, element, corner, "damper_")
    passive = {"damping": float(m.dof_damping[m.jnt_dofadr[i]] if joint else m.tendon_damping[i])}
    dyno = Dyno(_element_xml(element.kind, "slide", passive, acts))
    table = params.table_damper
    table_v = sorted({p[0] for b in (table.bump, table.rebound) for p in b if p[0] > 0}) if table else []
    velocities = sorted(set(DYNO_VELOCITIES_M_S) | set(table_v))
    phase = np.arange(SAMPLES_PER_CYCLE) * 2 * np.pi / SAMPLES_PER_CYCLE
    half = SAMPLES_PER_CYCLE // 2
    peaks, loops = {"bump": {}, "rebound": {}}, []
    for v in velocities:
        omega = v / STROKE_M
        s = STROKE_M * np.sin(phase)  # compression (bump) displacement
        sdot = STROKE_M * omega * np.cos(phase)
        # the element's length falls in bump; its force (+ pushing it longer) resists bump when +
        damper_force = dyno.force(-s, -sdot)
        peaks["bump"][v] = float(damper_force[0])
        peaks["rebound"][v] = float(-damper_force[half])
        loops.append({"peak_velocity_m_s": v, "time_s": phase / omega, "displacement_m": s, "velocity_m_s": sdot,
                      "force_n": damper_force})
    branches = {}
    for branch in ("bump", "rebound"):
        points = [p[0] for p in getattr(table, branch) if p[0] > 0] if table else list(DYNO_VELOCITIES_M_S)
        # the input: the table, or the linear coefficient at the dyno's points
        reference = [float(table.force_n(v if branch == "bump" else -v, 0.0)) * (1 if branch == "bump" else -1)
                     if table else params.damper_n_s_per_m * v for v in points]
        branches[branch] = _compare(points, reference, [peaks[branch][v] for v in points])
    result = {"kind": "table" if table else "linear", "stroke_m": STROKE_M, "velocities_m_s": velocities,
              "bump": branches["bump"], "rebound": branches["rebound"],
              "curve": {b: [[v, peaks[b][v]] for v in velocities] for b in ("bump", "rebound")},
              "passive_damping_n_s_per_m": passive["damping"], "terms": len(acts),
              "within_tolerance": all(b["within_tolerance"] for b in branches.values())}
    return result, {"loops": loops}


def _spring(car, axle: str, corner: str) -> tuple[dict, dict]:
    """Quasi-static stroke of the spring from its free length."""
    m, params = car.model, car.vehicle.axle(axle)
    element = suspension_of(car.vehicle, axle).spring
    joint, i, acts = _element_terms(m, element, corner, "spring_")
    if joint:
        free = float(m.qpos_spring[m.jnt_qposadr[i]])
        passive = {"stiffness": float(m.jnt_stiffness[i]), "springref": free}
    else:
        free = float(m.tendon_lengthspring[i][0])
        passive = {"stiffness": float(m.tendon_stiffness[i]), "springlength": free}
    dyno = Dyno(_element_xml(element.kind, "slide", passive, acts))
    static = car.preload.spring_force_n[corner]
    curve = params.spring
    static_x = curve.compression_m(static) if curve else static / params.spring_rate_n_per_m
    top = max(static_x + params.limit_travel_m, curve.points[-1][0] if curve else 0.0) * 1.1
    x = np.arange(0.0, top + STROKE_STEP_M / 2, STROKE_STEP_M)
    force = dyno.force(free - x, np.zeros_like(x))
    points = [p[0] for p in curve.points if p[0] > 0] if curve else [0.25 * static_x, 0.5 * static_x, static_x,
                                                                      static_x + 0.5 * params.limit_travel_m]
    reference = curve.force_n(points) if curve else params.spring_rate_n_per_m * np.asarray(points)
    at = dyno.force(free - np.asarray(points), np.zeros(len(points)))
    result = {"kind": "table" if curve else "linear", "free_length_m": free, "static_force_n": static,
              "static_compression_m": static_x, **_compare(points, reference, at), "terms": len(acts)}
    return result, {"deflection_m": x, "force_n": force}


def _stops(car, axle: str, corner: str) -> tuple[dict, dict]:
    """Quasi-static stroke of the jounce bumper and the rebound stop at the wheel: the stroke is
    the wheel-travel tendon's length, which falls by the wheel's travel from its design length."""
    m, params = car.model, car.vehicle.axle(axle)
    out, strokes = {}, {}
    stops = {which: getattr(params, which) for which in (JOUNCE, REBOUND) if getattr(params, which) is not None}
    if not stops:
        return out, strokes  # no stop, so no wheel-travel tendon
    tendon = m.tendon(corner_part(corner, TRAVEL))
    design_length = float(m.tendon_length0[tendon.id])
    for which, stop in stops.items():
        acts = _actuators_on(m, mujoco.mjtTrn.mjTRN_TENDON, tendon.id, corner_part(corner, which))
        dyno = Dyno(_element_xml("tendon", "slide", {}, acts))
        sign = 1.0 if which == JOUNCE else -1.0  # direction of travel towards the stop
        travel = np.arange(0.0, stop.reach_m * 1.15 + STROKE_STEP_M / 2, STROKE_STEP_M)
        points = [stop.gap_m + p[0] for p in stop.points if p[0] > 0]
        at = _stop_force(dyno, design_length, sign, points)
        path, path_stroke = _stop_on_path(car, corner, which, stop)
        out[which] = {"gap_m": stop.gap_m, "travel_tendon_m": design_length, "terms": len(acts),
                      **_compare(points, stop.force_n(points), at), "path": path}
        strokes[which] = {"travel_m": travel, "force_n": _stop_force(dyno, design_length, sign, travel),
                          "path": path_stroke}
    return out, strokes


def _stop_on_path(car, corner: str, which: str, stop) -> tuple[dict, dict]:
    """A stop in the car itself, as a kinematics and compliance rig strokes it: the corner walked
    along its linkage's own path (the body held at the design pose) in ``PATH_STEP_M`` steps and
    to each of the table's points, the stop terms' force against the table at the hub's real
    travel (its rise from the design pose)."""
    m, vehicle = car.model, car.vehicle
    sign = 1.0 if which == JOUNCE else -1.0
    ids = [i for i in range(m.nu) if m.actuator(i).name.startswith(corner_part(corner, which))]
    points = [stop.gap_m + p[0] for p in stop.points if p[0] > 0]
    grid = np.arange(PATH_STEP_M, stop.reach_m * 1.15 + PATH_STEP_M / 2, PATH_STEP_M)
    targets = sorted(set(np.round(grid, 9)) | set(np.round(points, 9)))
    travel, force = [], []
    for d, rise in walk_travel(m, vehicle, corner, targets, sign):
        travel.append(sign * rise)
        force.append(-sign * float(sum(d.actuator_force[i] for i in ids)))
    travel, force = np.asarray(travel), np.asarray(force)
    at = [int(np.argmin(np.abs(travel - x))) for x in points]
    return _compare(travel[at], stop.force_n(travel[at]), force[at]), {"travel_m": travel, "force_n": force}


def _stop_force(dyno: Dyno, design_length: float, sign: float, travel) -> np.ndarray:
    """A stop's force (>= 0) at a wheel travel towards it (``sign`` +1 jounce, -1 rebound): the
    tendon is ``design_length`` less the travel, and the force on the wheel along z is minus the
    generalised force on the tendon's length."""
    travel = np.asarray(travel, float)
    return sign * dyno.force(design_length - sign * travel, np.zeros(len(travel)))


def _compliances(car, axle: str, corner: str) -> dict:
    """Quasi-static +-5 mm strokes of the top mount and the wheel recession (linear)."""
    m, params, out = car.model, car.vehicle.axle(axle), {}
    for key, part in (("top_mount", "top_mount_slide"), ("recession", "recession")):
        element = getattr(params, key, None)
        if element is None:
            continue
        j = m.joint(corner_part(corner, part))
        ref = float(m.qpos_spring[j.qposadr[0]])
        dyno = Dyno(_element_xml("joint", "slide", {"stiffness": float(m.jnt_stiffness[j.id]), "springref": ref}, []))
        x = np.array([-COMPLIANCE_STROKE_M, -0.5 * COMPLIANCE_STROKE_M, 0.5 * COMPLIANCE_STROKE_M, COMPLIANCE_STROKE_M])
        at = -dyno.force(ref + x, np.zeros_like(x))
        out[key] = {"stiffness_n_per_m": element.stiffness_n_per_m, "damping_n_s_per_m": element.damping_n_s_per_m,
                    **_compare(x, element.stiffness_n_per_m * x, at)}
    return out


def run_dyno(vehicle: Vehicle, out: Path | None = None, plot: Callable | None = None,
             progress: Callable[[int, int], None] | None = None) -> dict:
    """Stroke every axle's elements on the dyno and compare them with their inputs.

    Args:
        vehicle: validated parameters.
        out: folder for ``dyno.json``, the CSV tables and ``plots/`` (nothing written if None).
        plot: draws the plots when ``out`` is given: ``plot(result, curves, folder)`` returns the
            files written (ridesim.plots.dyno.dyno_plots; injected, so this module draws nothing).
        progress: optional ``progress(done, total)`` after each axle.

    Returns the dict written to ``dyno.json``: per axle its damper, spring, stops and
    compliances with their points, errors and whether each is within ``TOLERANCE``.
    """
    t0 = time.perf_counter()
    if progress is not None:
        progress(0, len(AXLE_CORNERS))
    car = build_car(vehicle)
    axles, curves = {}, {}
    for k, (axle, corners) in enumerate(AXLE_CORNERS.items()):
        corner = corners[0]
        damper, loops = _damper(car, axle, corner)
        spring, spring_stroke = _spring(car, axle, corner)
        stops, stop_strokes = _stops(car, axle, corner)
        axles[axle] = {"corner": corner, "suspension": suspension_of(vehicle, axle).kind, "damper": damper,
                       "spring": spring, "stops": stops, "compliances": _compliances(car, axle, corner)}
        curves[axle] = {"loops": loops["loops"], "spring": spring_stroke, "stops": stop_strokes}
        if progress is not None:
            progress(k + 1, len(AXLE_CORNERS))
    checks = []
    for a in axles.values():
        checks += [a["damper"]["within_tolerance"], a["spring"]["within_tolerance"]]
        checks += [s["within_tolerance"] and s["path"]["within_tolerance"] for s in a["stops"].values()]
        checks += [c["within_tolerance"] for c in a["compliances"].values()]
    result = {"vehicle": vehicle.name, "tolerance": TOLERANCE, "stroke_m": STROKE_M,
              "dyno_velocities_m_s": list(DYNO_VELOCITIES_M_S), "axles": axles, "all_within_tolerance": all(checks),
              "method": "the car's compiled elements on a one-joint MuJoCo dyno, prescribed motion, mj_forward"}
    if out is not None:
        _write(Path(out), result, curves, plot)
    result["run_time_s"] = time.perf_counter() - t0
    if out is not None:
        from ridesim.io.atomic import write_json_atomic

        write_json_atomic(Path(out) / "dyno.json", result)
    return result


def _csv(header: tuple[str, ...], rows) -> str:
    lines = [",".join(header)] + [",".join(f"{v:.9g}" if isinstance(v, float) else str(v) for v in r) for r in rows]
    return "\n".join(lines) + "\n"


def _write(out: Path, result: dict, curves: dict, plot: Callable | None) -> None:
    """The CSV tables (points, loops, strokes) and the plots."""
    from ridesim.io.atomic import write_text_atomic

    for axle, a in result["axles"].items():
        rows = []
        for branch in ("bump", "rebound"):
            b = a["damper"][branch]
            rows += [(branch, *vals) for vals in zip(b["x"], b["input_n"], b["dyno_n"], b["error"])]
        write_text_atomic(out / f"{axle}_damper.csv",
                          _csv(("branch", "velocity_m_s", "input_n", "dyno_n", "rel_error"), rows))
        rows = [(float(loop["peak_velocity_m_s"]), *map(float, vals)) for loop in curves[axle]["loops"]
                for vals in zip(loop["time_s"], loop["displacement_m"], loop["velocity_m_s"], loop["force_n"])]
        write_text_atomic(out / f"{axle}_damper_loops.csv",
                          _csv(("peak_velocity_m_s", "time_s", "displacement_m", "velocity_m_s", "force_n"), rows))
        rows = []
        paths = [(f"{which}_path", stop["path"]) for which, stop in a["stops"].items()]
        for name, element in [("spring", a["spring"]), *a["stops"].items(), *paths, *a["compliances"].items()]:
            rows += [(name, *vals) for vals in zip(element["x"], element["input_n"], element["dyno_n"],
                                                   element["error"])]
        write_text_atomic(out / f"{axle}_force_deflection.csv",
                          _csv(("element", "deflection_m", "input_n", "dyno_n", "rel_error"), rows))
    if plot is not None:
        result["plots"] = [p.name for p in plot(result, curves, out / "plots")]
