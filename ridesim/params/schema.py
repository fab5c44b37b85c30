"""Vehicle parameters: the validated, frozen schema of a vehicle and its geometry.

Every number of a vehicle lives in one TOML file under ``vehicle_mjcf/presets``
(ridesim.params.load reads it); this module defines what the numbers are and checks them.
Each axle names its suspension type in its ``suspension`` key (like the ``Template`` key of a
Chrono vehicle JSON): ``macpherson`` or ``double_wishbone`` at the front, ``twist_beam`` at
the rear. Frames: ISO 8855 vehicle frame, x forward,
y left, z up. Hardpoints are given for the left side relative to the design wheel centre and
mirrored for the right side. Measuring points are given in the vehicle frame with its origin
at the front axle centre on the ground (x < 0 behind the front axle).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_serializer, model_validator

from ridesim.names import AXLE_CORNERS, corner_side
from ridesim.params.elements import DamperCurve, Recession, SpringCurve, Stop, TopMount

GRAVITY = 9.81

Vec3 = tuple[
    Annotated[float, Field(ge=-5.0, le=5.0)],
    Annotated[float, Field(ge=-5.0, le=5.0)],
    Annotated[float, Field(ge=-5.0, le=5.0)],
]

class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _dist(a, b) -> float:
    return math.dist(a, b)


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def _check_arm(prefix: str, hardpoints, label: str) -> None:
    """An A-arm: a hinge axis {prefix}_front-{prefix}_rear and an outer ball joint off that axis."""
    front, rear, outer = (getattr(hardpoints, f"{prefix}_{k}") for k in ("front", "rear", "outer"))
    _require(_dist(front, rear) >= 0.05, f"{prefix}_front and {prefix}_rear must be >= 0.05 m apart (the {label}'s "
             "hinge axis)")
    _require(_distance_to_axis(outer, front, rear) >= 0.1, f"{prefix}_outer must lie >= 0.1 m from the {label}'s "
             "hinge axis")


def _check_spring_damper(hardpoints) -> None:
    h = hardpoints
    _require(_dist(h.spring_lower, h.spring_upper) >= 0.1, "spring_upper must be >= 0.1 m from spring_lower")
    _require(_dist(h.damper_lower, h.damper_upper) >= 0.15, "damper_upper must be >= 0.15 m from damper_lower")


def _check_tie_rod(hardpoints) -> None:
    _require(_dist(hardpoints.tie_rod_outer, hardpoints.tie_rod_inner) >= 0.1,
             "tie rod (tie_rod_outer to tie_rod_inner) must be >= 0.1 m long")


def _distance_to_axis(point, a, b) -> float:
    """Distance of a point from the line through a and b."""
    ax = [q - p for p, q in zip(a, b)]
    n = math.sqrt(sum(c * c for c in ax))
    ax = [c / n for c in ax]
    rel = [o - f for o, f in zip(point, a)]
    along = sum(u * r for u, r in zip(ax, rel))
    return math.sqrt(max(sum(r * r for r in rel) - along * along, 0.0))


class Body(_Model):
    """Sprung mass (study Table 1) and its inertia."""

    sprung_mass_kg: float = Field(gt=50.0, le=20000.0)
    cog_to_front_axle_m: float = Field(gt=0.1, le=4.0)
    cog_to_rear_axle_m: float = Field(gt=0.1, le=4.0)
    cog_height_m: float = Field(gt=0.1, le=2.0)
    pitch_dynamic_index: float = Field(ge=0.5, le=1.5)
    roll_to_pitch_inertia_ratio: float = Field(ge=0.1, le=1.0)
    yaw_to_pitch_inertia_ratio: float = Field(ge=0.5, le=2.0)

    @property
    def wheelbase_m(self) -> float:
        return self.cog_to_front_axle_m + self.cog_to_rear_axle_m

    @property
    def inertia_kg_m2(self) -> tuple[float, float, float]:
        """(Ixx, Iyy, Izz) at the CoG: Iyy = DI * m * a * b (docs/notes.md#study-vehicle)."""
        iyy = self.pitch_dynamic_index * self.sprung_mass_kg
        iyy *= self.cog_to_front_axle_m * self.cog_to_rear_axle_m
        return (
            self.roll_to_pitch_inertia_ratio * iyy,
            iyy,
            self.yaw_to_pitch_inertia_ratio * iyy,
        )


class Unsprung(_Model):
    """Unsprung mass of the whole vehicle and its split over the axles."""

    total_mass_kg: float = Field(gt=4.0, le=4000.0)
    front_axle_share: float = Field(gt=0.05, lt=0.95)

    def corner_mass_kg(self, axle: str) -> float:
        """Unsprung mass of one corner of an axle, kg."""
        share = self.front_axle_share if axle == "front" else 1.0 - self.front_axle_share
        return 0.5 * self.total_mass_kg * share


class Tyre(_Model):
    """Vertical tyre properties (not given by the study; docs/notes.md#study-vehicle typical values and the
    public TNO car205_60R15 MF-Swift 6.2 property file, docs/notes.md#tyre-data).

    Vertical law (MF-Tyre): F = Fz0 (q1 x + q2 x^2), x = deflection / R0, with
    q1 = sqrt((Cz R0 / Fz0)^2 - 4 q2) so that the stiffness at the nominal load Fz0 is Cz;
    q2 = 0 is a linear spring of rate Cz. Bottoming: beyond the depth R0 - rim radius -
    bottom offset the rim meets the road through the tyre, with ``bottom_stiffness``.
    """

    vertical_stiffness_n_per_m: float = Field(ge=2.0e4, le=2.0e6)  # Cz at the nominal load
    vertical_damping_n_s_per_m: float = Field(ge=0.0, le=1.0e4)
    unloaded_radius_m: float = Field(ge=0.15, le=0.6)
    width_m: float = Field(ge=0.08, le=0.5)
    contact_half_length_coeff: float = Field(ge=0.3, le=2.0)
    tandem_base_ratio: float = Field(ge=0.0, le=1.0)
    cam_semi_length_ratio: float = Field(ge=0.2, le=2.0)  # a_e / R0
    cam_semi_height_ratio: float = Field(ge=0.05, le=2.0)  # b_e / R0
    cam_exponent: float = Field(ge=1.0, le=10.0)  # c_e
    # defaults: the linear, bottoming-free tyre of the first version (old vehicle files load)
    nominal_load_n: float = Field(default=4000.0, ge=500.0, le=50000.0)  # Fz0 (FNOMIN)
    quadratic_stiffness_coeff: float = Field(default=0.0, ge=0.0, le=100.0)  # q_Fz2 (Q_FZ2)
    rim_radius_m: float | None = Field(default=None, ge=0.0, le=0.55)  # RIM_RADIUS; None or 0: no bottoming
    bottom_offset_m: float = Field(default=0.01, ge=0.0, le=0.1)  # BOTTOM_OFFST
    bottom_stiffness_n_per_m: float = Field(default=2.0e6, ge=1.0e4, le=1.0e8)  # BOTTOM_STIFF
    belt_mass_kg: float = Field(default=7.7, gt=0.0, le=50.0)  # BELT_MASS (ring model)
    belt_frequency_hz: float = Field(default=76.6, ge=20.0, le=300.0)  # FREQ_LONG: belt on the rim
    belt_damping_ratio: float = Field(default=0.05, ge=0.0, le=1.0)  # DAMP_LONG
    # ELLIPS_MAX_STEP: the highest step TNO fitted the cam to (the published tyre's 25 mm, [assumed]
    # where a file does not give it); above it the cam is an extrapolation, and a run says so
    cam_max_step_m: float = Field(default=0.025, gt=0.0, le=0.5)
    file: str | None = None  # the .tir property file the values came from (recorded, not read here)
    file_sha256: str | None = None

    @model_validator(mode="after")
    def _law_possible(self):
        q1_sq = (self.vertical_stiffness_n_per_m * self.unloaded_radius_m / self.nominal_load_n) ** 2
        if q1_sq <= 4.0 * self.quadratic_stiffness_coeff:
            raise ValueError(f"quadratic_stiffness_coeff = {self.quadratic_stiffness_coeff}: must be below "
                             f"(Cz R0 / Fz0)^2 / 4 = {q1_sq / 4:.3g} (else the law has no positive linear term)")
        if self.has_rim and self.bottoming_depth_m < 0.01:
            raise ValueError("rim_radius_m + bottom_offset_m must stay >= 0.01 m below unloaded_radius_m")
        return self

    @property
    def has_rim(self) -> bool:
        """Whether the tyre bottoms on a rim (a rim radius is given and not 0)."""
        return bool(self.rim_radius_m)

    @property
    def linear_coeff(self) -> float:
        """q_Fz1 of the MF vertical law (keeps the stiffness Cz at the nominal load)."""
        q1_sq = (self.vertical_stiffness_n_per_m * self.unloaded_radius_m / self.nominal_load_n) ** 2
        return math.sqrt(q1_sq - 4.0 * self.quadratic_stiffness_coeff)

    @property
    def bottoming_depth_m(self) -> float:
        """Deflection where the rim starts to bottom (inf without a rim radius)."""
        if not self.has_rim:
            return math.inf
        return self.unloaded_radius_m - self.rim_radius_m - self.bottom_offset_m

    def force_n(self, deflection_m):
        """Static vertical force of the tyre (N) at a deflection (m); 0 when not in contact."""
        d = np.maximum(np.asarray(deflection_m, dtype=float), 0.0)
        r0, q2 = self.unloaded_radius_m, self.quadratic_stiffness_coeff
        if q2 == 0.0:
            force = self.vertical_stiffness_n_per_m * d
        else:
            x = d / r0
            force = self.nominal_load_n * (self.linear_coeff * x + q2 * x * x)
        if self.has_rim:
            force = force + self.bottom_stiffness_n_per_m * np.maximum(d - self.bottoming_depth_m, 0.0)
        return force

    def deflection_m(self, force_n: float) -> float:
        """Static deflection (m) that carries ``force_n`` (inverse of ``force_n`` below bottoming)."""
        if self.quadratic_stiffness_coeff == 0.0:
            d = force_n / self.vertical_stiffness_n_per_m
        else:
            q1, q2 = self.linear_coeff, self.quadratic_stiffness_coeff
            f = force_n / self.nominal_load_n
            d = self.unloaded_radius_m * (-q1 + math.sqrt(q1 * q1 + 4.0 * q2 * f)) / (2.0 * q2)
        if d > self.bottoming_depth_m:  # bottomed under its static load: linear beyond the depth
            d_b = self.bottoming_depth_m
            slope = self.vertical_stiffness_n_per_m + self.bottom_stiffness_n_per_m
            d = d_b + (force_n - float(self.force_n(d_b))) / slope
        return d

    def stiffness_n_per_m(self, deflection_m: float) -> float:
        """Tangent stiffness dF/d(deflection) below bottoming, N/m."""
        if self.quadratic_stiffness_coeff == 0.0:
            return self.vertical_stiffness_n_per_m
        x = deflection_m / self.unloaded_radius_m
        q1, q2 = self.linear_coeff, self.quadratic_stiffness_coeff
        return self.nominal_load_n / self.unloaded_radius_m * (q1 + 2.0 * q2 * x)


class MacPhersonHardpoints(_Model):
    """Left-front hardpoints relative to the design wheel centre, m."""

    lca_front: Vec3
    lca_rear: Vec3
    lca_outer: Vec3
    strut_lower: Vec3
    strut_top: Vec3
    tie_rod_outer: Vec3
    tie_rod_inner: Vec3

    @model_validator(mode="after")
    def _linkage_possible(self):
        _check_arm("lca", self, "lower arm")
        _require(self.strut_top[2] - self.strut_lower[2] >= 0.2, "strut_top must be >= 0.2 m above strut_lower")
        _check_tie_rod(self)
        _require(_dist(self.tie_rod_outer, self.lca_outer) >= 0.05,
                 "tie_rod_outer must be >= 0.05 m from lca_outer (steering arm)")
        return self


class TwistBeamHardpoints(_Model):
    """Left-rear hardpoints relative to the design wheel centre, m."""

    arm_pivot: Vec3
    spring_lower: Vec3
    spring_upper: Vec3
    damper_lower: Vec3
    damper_upper: Vec3

    @model_validator(mode="after")
    def _linkage_possible(self):
        _require(_dist(self.arm_pivot, (0.0, self.arm_pivot[1], 0.0)) >= 0.15,
                 "arm_pivot must be >= 0.15 m from the wheel centre in the x-z plane")
        _check_spring_damper(self)
        return self


class DoubleWishboneHardpoints(_Model):
    """Left-front double-wishbone hardpoints relative to the design wheel centre, m."""

    lca_front: Vec3
    lca_rear: Vec3
    lca_outer: Vec3
    uca_front: Vec3
    uca_rear: Vec3
    uca_outer: Vec3
    spring_lower: Vec3
    spring_upper: Vec3
    damper_lower: Vec3
    damper_upper: Vec3
    tie_rod_outer: Vec3
    tie_rod_inner: Vec3

    @model_validator(mode="after")
    def _linkage_possible(self):
        _check_arm("lca", self, "lower arm")
        _check_arm("uca", self, "upper arm")
        _require(self.uca_outer[2] - self.lca_outer[2] >= 0.15,
                 "uca_outer must be >= 0.15 m above lca_outer (the kingpin axis)")
        _check_spring_damper(self)
        _check_tie_rod(self)
        _require(_distance_to_axis(self.tie_rod_outer, self.lca_outer, self.uca_outer) >= 0.05,
                 "tie_rod_outer must be >= 0.05 m from the kingpin axis (steering arm)")
        return self


ELEMENT_KEYS = ("damper", "spring", "jounce_bumper", "rebound_stop", "recession", "top_mount")


class _Axle(_Model):
    track_m: float = Field(ge=0.8, le=2.5)
    spring_rate_n_per_m: float = Field(ge=1.0e3, le=1.0e6)
    damper_n_s_per_m: float = Field(ge=10.0, le=1.0e5)
    wheel_mass_share: float = Field(gt=0.0, lt=1.0)
    limit_travel_m: float = Field(ge=0.02, le=0.3)
    rebound_travel_m: float = Field(ge=0.02, le=0.3)
    # force elements (ridesim.params.elements); None: today's linear spring and damper, the rigid
    # travel limits as the only stops, rigid links
    damper: DamperCurve | None = None
    spring: SpringCurve | None = None
    jounce_bumper: Stop | None = None
    rebound_stop: Stop | None = None
    recession: Recession | None = None

    @model_validator(mode="after")
    def _stops_within_travel(self):
        for key, travel_key in (("jounce_bumper", "limit_travel_m"), ("rebound_stop", "rebound_travel_m")):
            stop, travel = getattr(self, key), getattr(self, travel_key)
            if stop is not None and stop.gap_m >= travel:
                raise ValueError(f"{key}.gap_m = {stop.gap_m}: the free gap must be below {travel_key} = {travel} "
                                 "(the stop engages within the travel)")
        return self

    @model_serializer(mode="wrap")
    def _absent_elements_left_out(self, handler):
        """An absent element is left out of the dump, so a car without tables dumps (and hashes:
        summary.config_key) as before they existed."""
        data = handler(self)
        if isinstance(data, dict):
            for key in ELEMENT_KEYS:
                if key in data and data[key] is None:
                    del data[key]
        return data

    @property
    def table_damper(self) -> DamperCurve | None:
        """The damper's force-velocity table, or None for a linear damper."""
        return self.damper if self.damper is not None and self.damper.kind == "table" else None

    def _check_shares(self, *names: str):
        total = sum(getattr(self, n) for n in names)
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"mass shares must sum to 1: {' + '.join(names)} = {total:.4f}")
        return self


class MacPhersonAxle(_Axle):
    """MacPherson strut axle; spring and damper rates act along the strut axis."""

    suspension: Literal["macpherson"] = "macpherson"
    knuckle_mass_share: float = Field(gt=0.0, lt=1.0)
    arm_mass_share: float = Field(gt=0.0, lt=1.0)
    strut_rod_mass_kg: float = Field(gt=0.0, le=20.0)
    hardpoints: MacPhersonHardpoints
    top_mount: TopMount | None = None  # None: the strut rod closed rigidly to the body

    @model_validator(mode="after")
    def _shares(self):
        if self.top_mount is not None and self.top_mount.mass_kg >= self.strut_rod_mass_kg:
            raise ValueError(f"top_mount.mass_kg = {self.top_mount.mass_kg}: must be below strut_rod_mass_kg = "
                             f"{self.strut_rod_mass_kg} (the rod's mass includes its top mount)")
        return self._check_shares("wheel_mass_share", "knuckle_mass_share", "arm_mass_share")


class DoubleWishboneAxle(_Axle):
    """Double-wishbone (short-long arm) axle; spring and damper act along their own axes
    between the lower arm and the body."""

    suspension: Literal["double_wishbone"] = "double_wishbone"
    knuckle_mass_share: float = Field(gt=0.0, lt=1.0)
    lower_arm_mass_share: float = Field(gt=0.0, lt=1.0)
    upper_arm_mass_share: float = Field(gt=0.0, lt=1.0)
    hardpoints: DoubleWishboneHardpoints

    @model_validator(mode="after")
    def _shares(self):
        return self._check_shares("wheel_mass_share", "knuckle_mass_share", "lower_arm_mass_share",
                                  "upper_arm_mass_share")


class TwistBeamAxle(_Axle):
    """Twist-beam axle; spring and damper rates act along their own axes."""

    suspension: Literal["twist_beam"] = "twist_beam"
    arm_mass_share: float = Field(gt=0.0, lt=1.0)
    twist_beam_torsion_n_m_per_rad: float = Field(ge=0.0, le=1.0e6)
    hardpoints: TwistBeamHardpoints

    @model_validator(mode="after")
    def _shares(self):
        return self._check_shares("wheel_mass_share", "arm_mass_share")


# Old names (before the suspension type was a key); kept for scripts that import them.
FrontAxle = MacPhersonAxle
RearAxle = TwistBeamAxle

AXLE_TYPES = {cls.model_fields["suspension"].default: cls
              for cls in (MacPhersonAxle, DoubleWishboneAxle, TwistBeamAxle)}
FRONT_SUSPENSIONS = Annotated[MacPhersonAxle | DoubleWishboneAxle, Field(discriminator="suspension")]
REAR_SUSPENSIONS = Annotated[TwistBeamAxle, Field(discriminator="suspension")]
# an axle file without the key is the original car: MacPherson front, twist-beam rear
DEFAULT_SUSPENSION = {"front": "macpherson", "rear": "twist_beam"}


class Points(_Model):
    """Comfort measuring points in the vehicle frame (origin front axle centre, ground)."""

    front_floor: Vec3
    front_seat_rail: Vec3
    rear_floor: Vec3
    rear_seat_rail: Vec3


class Vehicle(_Model):
    """A complete, validated vehicle and its design-pose geometry.

    Geometry (wheel centres, CoG, static tyre deflection) is given in the world frame at
    t = 0: ISO 8855 axes, ground at z = 0, the front axle at ``start_x``.
    """

    name: str
    description: str = ""
    body: Body
    unsprung: Unsprung
    tyre: Tyre
    front: FRONT_SUSPENSIONS
    rear: REAR_SUSPENSIONS
    points: Points
    # the suspension's model tier: "linkage" (every link a body, loops closed by equalities: the
    # reference) or "reduced" (one hinge per corner on the linkage's own path, installation
    # ratios and unsprung masses, no constraint rows: ridesim.model.reduced, docs/vehicles.md)
    suspension_model: Literal["linkage", "reduced"] = "linkage"

    @model_serializer(mode="wrap")
    def _linkage_left_out(self, handler):
        """The default tier is left out of the dump, so a linkage car dumps (and hashes:
        summary.config_key, the optimiser's store keys) as before the tier existed."""
        data = handler(self)
        if isinstance(data, dict) and data.get("suspension_model") == "linkage":
            del data["suspension_model"]
        return data

    @model_validator(mode="before")
    @classmethod
    def _default_suspensions(cls, data):
        if isinstance(data, dict):
            for axle, kind in DEFAULT_SUSPENSION.items():
                if isinstance(data.get(axle), dict) and "suspension" not in data[axle]:
                    data = {**data, axle: {"suspension": kind, **data[axle]}}
        return data

    @property
    def wheelbase_m(self) -> float:
        return self.body.wheelbase_m

    def axle(self, name: str) -> _Axle:
        """The parameters of the ``front`` or ``rear`` axle."""
        return self.front if name == "front" else self.rear

    def static_corner_load_n(self, axle: str) -> float:
        """Static tyre load of one corner: study eq 18 (sprung share) plus unsprung weight."""
        b = self.body
        lever = b.cog_to_rear_axle_m if axle == "front" else b.cog_to_front_axle_m
        sprung = b.sprung_mass_kg * GRAVITY * lever / (2.0 * b.wheelbase_m)
        return sprung + self.unsprung.corner_mass_kg(axle) * GRAVITY

    def static_tyre_deflection_m(self, axle: str) -> float:
        """Tyre deflection under the static corner load (eq 18 load, the tyre's vertical law), m."""
        return self.tyre.deflection_m(self.static_corner_load_n(axle))

    def wheel_centres(self, start_x: float = 0.0) -> dict[str, np.ndarray]:
        """Design wheel-centre positions in the world at t = 0 (front axle at ``start_x``)."""
        r0 = self.tyre.unloaded_radius_m
        out = {}
        for axle, corners in AXLE_CORNERS.items():
            x = start_x if axle == "front" else start_x - self.wheelbase_m
            z = r0 - self.static_tyre_deflection_m(axle)
            for corner in corners:
                out[corner] = np.array([x, corner_side(corner) * self.axle(axle).track_m / 2, z])
        return {c: out[c] for c in ("fl", "fr", "rl", "rr")}

    def cog_position(self, start_x: float = 0.0) -> np.ndarray:
        """Sprung-mass CoG in the world at t = 0 (front axle at ``start_x``)."""
        return np.array([start_x - self.body.cog_to_front_axle_m, 0.0, self.body.cog_height_m])
