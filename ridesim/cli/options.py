"""Option groups of the command line: each group is declared once, parsed once into a dataclass,
and means the same in every command that takes it.

``@options(vehicle=VEHICLE, road=ROAD, ...)`` adds a group's options to a command's signature
(typer reads it) and hands the command the parsed dataclass under the group's name.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from functools import wraps
from pathlib import Path

from typer import Option

from ridesim.errors import InputError


@dataclass(frozen=True)
class VehicleOptions:
    """--vehicle, --set, --scale, --tyre, --suspension-model: which car, in which model tier."""

    vehicle: str = "baseline"
    set_: list[str] | None = None
    scale: list[str] | None = None
    tyre: Path | None = None
    suspension_model: str | None = None

    def load(self):
        """The validated vehicle (InputError names a bad field)."""
        from ridesim.params import load_vehicle, parse_scale, with_suspension_model

        vehicle = load_vehicle(self.vehicle, self.set_ or [], parse_scale(self.scale),
                               tyre_file=str(self.tyre) if self.tyre else None)
        return vehicle if self.suspension_model is None else with_suspension_model(vehicle, self.suspension_model)

    def variant(self, name: str | None):
        """``ridesim study --variant``: the named preset or TOML as it is, in this tier (None
        without one; InputError names --variant)."""
        from ridesim.errors import InputError

        if name is None:
            return None
        try:
            return VehicleOptions(name, suspension_model=self.suspension_model).load()
        except InputError as exc:
            raise InputError(f"--variant {name}: {exc}") from None


@dataclass(frozen=True)
class RoadOptions:
    """--course, --iso-class, --length, --road-seed, --bump..., --dx: which road."""

    course: str = "bump"
    iso_class: str | None = None
    length: float | None = None
    road_seed: int = 1
    seed: int | None = None  # the old name of --road-seed in road, model, run and sweep
    bump: str | None = None
    bump_height: float | None = None
    bump_base: float | None = None
    bump_top: float | None = None
    dx: float | None = None

    def spec(self):
        """The road spec, validated now: bad road input is exit 2 before anything is written."""
        from roads.spec import RoadSpec

        seed = self.road_seed if self.seed is None else self.seed
        spec = RoadSpec(course=self.course, iso_class=self.iso_class, length_m=self.length, seed=seed, dx_m=self.dx,
                        bump_shape=self.bump, bump_height_m=self.bump_height, bump_base_m=self.bump_base,
                        bump_top_m=self.bump_top)
        spec.build()
        return spec


@dataclass(frozen=True)
class SimOptions:
    """--speed, --tyre-model, --tyre-structure, --enveloping, --tyre-fore-aft, --timestep,
    --output-rate: how to run."""

    speed: float = 30.0
    tyre_model: str = "ringmap1"
    tyre_structure: str | None = None
    enveloping: str | None = None
    tyre_fore_aft: bool = False
    timestep: float = 0.001
    output_rate: float = 1000.0

    @property
    def tyre(self) -> str:
        """The tyre model's canonical name (a named pair, or STRUCTURE/ENVELOPING)."""
        from ridesim.tyre import choose

        return choose(self.tyre_model, self.tyre_structure, self.enveloping)

    def config(self, speed: float | None = None):
        """The validated run settings (at ``speed`` km/h if given)."""
        from ridesim.sim.config import SimConfig

        return SimConfig(speed_kmh=self.speed if speed is None else speed, tyre_model=self.tyre,
                         tyre_fore_aft=self.tyre_fore_aft, timestep_s=self.timestep,
                         output_rate_hz=self.output_rate).validate()


@dataclass(frozen=True)
class Group:
    """A dataclass and the typer options of its fields."""

    cls: type
    params: dict  # field -> (annotation, typer option)

    def without(self, *names: str) -> Group:
        """The group without some options (their fields keep their defaults)."""
        return Group(self.cls, {k: v for k, v in self.params.items() if k not in names})


VEHICLE = Group(VehicleOptions, {
    "vehicle": (str, Option("baseline", "--vehicle", help="preset name or TOML file")),
    "set_": (list[str] | None, Option(None, "--set", help="override KEY=VALUE (dotted key), repeatable")),
    "scale": (list[str] | None, Option(None, "--scale", help="design factors NAME=F[,NAME=F]")),
    "tyre": (Path | None, Option(None, "--tyre", help="MF-Tyre/MF-Swift property file (.tir) for the tyre's values")),
    "suspension_model": (str | None, Option(None, "--suspension-model",
                                            help="linkage (every link, the reference; default) or reduced (one "
                                                 "hinge per corner on the linkage's laws)")),
})
ROAD = Group(RoadOptions, {
    "course": (str, Option("bump", "--course", help="bump (the study's), random or flat")),
    "iso_class": (str | None, Option(None, "--iso-class", help="ISO 8608 class A-H (bump: A, random: C)")),
    "length": (float | None, Option(None, "--length", help="course length, m")),
    "road_seed": (int, Option(1, "--road-seed", help="the road's random-phase seed")),
    "seed": (int | None, Option(None, "--seed", hidden=True, help="old name of --road-seed")),
    "bump": (str | None, Option(None, "--bump", help="trapezoid, triangle, half_sine, cleat, pothole")),
    "bump_height": (float | None, Option(None, "--bump-height", help="obstacle height (pothole: depth), m")),
    "bump_base": (float | None, Option(None, "--bump-base", help="obstacle length along the road, m")),
    "bump_top": (float | None, Option(None, "--bump-top", help="trapezoid flat-top length, m")),
    "dx": (float | None, Option(None, "--dx", help="grid spacing along the road, m")),
})
SIM = Group(SimOptions, {
    "speed": (float, Option(30.0, "--speed", help="speed, km/h")),
    "tyre_model": (str, Option("ringmap1", "--tyre-model", help="ringmap1 (default), ringmap (the reference), point, "
                                                                "envelope, cam, ring, rig or contact (each a structure "
                                                                "with an enveloping); follower = ringmap1")),
    "tyre_structure": (str | None, Option(None, "--tyre-structure", help="tendon, ring or disc: changes the tyre "
                                                                         "model's structure")),
    "enveloping": (str | None, Option(None, "--enveloping", help="point, envelope, cam, rig, ringmap, ringmap1 or "
                                                                "contact: changes the tyre model's enveloping")),
    "tyre_fore_aft": (bool, Option(False, "--tyre-fore-aft/--no-tyre-fore-aft",
                                   help="apply the obstacle's fore-aft force at the hub (off: vertical only, as "
                                        "the study)")),
    "timestep": (float, Option(0.001, "--timestep", help="integration step, s")),
    "output_rate": (float, Option(1000.0, "--output-rate", help="output sample rate, Hz (>= 1000 for Wk to 63 Hz)")),
})
SEP = "__"  # a group's option's parameter name: GROUP__FIELD


def options(**groups: Group):
    """Decorator: add each group's options to the command and pass it the parsed dataclass."""

    def decorate(fn):
        sig = inspect.signature(fn)
        own = [p for p in sig.parameters.values() if p.name not in groups]
        added = [inspect.Parameter(f"{g}{SEP}{field}", inspect.Parameter.KEYWORD_ONLY, default=option,
                                   annotation=annotation)
                 for g, group in groups.items() for field, (annotation, option) in group.params.items()]

        @wraps(fn)
        def wrapper(*args, **kwargs):
            for g, group in groups.items():
                values = {f: kwargs.pop(f"{g}{SEP}{f}") for f in group.params}
                kwargs[g] = group.cls(**values)
            return fn(*args, **kwargs)

        keyword = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own]
        wrapper.__signature__ = sig.replace(parameters=keyword[:1] + added + keyword[1:]
                                            if own and own[0].name == "ctx" else added + keyword)
        return wrapper

    return decorate


def floats(text: str, name: str) -> list[float]:
    """A comma-separated list of numbers (InputError naming the option otherwise)."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"{name}: {text!r} is not a comma-separated list of numbers") from None
    if not values:
        raise InputError(f"{name}: empty list")
    return values


def names(text: str) -> tuple[str, ...]:
    """A comma-separated list of names."""
    return tuple(v.strip() for v in text.split(",") if v.strip())

