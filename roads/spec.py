"""RoadSpec: the arguments of a course, small and hashable, so jobs carry it instead of a road.

A spec builds its road deterministically (and caches the last few per process), so a run
folder can store the spec and every worker or a later ``--from`` rebuilds the same road.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, fields

from roads.courses import Road, make_course
from roads.errors import RoadError
from roads.obstacles import obstacle


@dataclass(frozen=True)
class RoadSpec:
    """Arguments of roads.make_course (see ``ridesim road --help`` for their meaning)."""

    course: str = "bump"
    iso_class: str | None = None
    length_m: float | None = None
    seed: int = 1
    dx_m: float | None = None
    bump_shape: str | None = None
    bump_height_m: float | None = None
    bump_base_m: float | None = None
    bump_top_m: float | None = None

    def build(self) -> Road:
        """The road (validated: a bad argument raises RoadError naming it)."""
        return _cached_road(self)

    def to_dict(self) -> dict:
        """The spec as a plain dict (stored as summary.json road_spec)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RoadSpec:
        """A spec from its stored dict; unknown or missing keys raise RoadError."""
        if not isinstance(data, dict):
            raise RoadError("road_spec: expected a table of course arguments")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise RoadError(f"road_spec: unknown keys {sorted(unknown)} (allowed {sorted(known)})")
        return cls(**data)


@functools.lru_cache(maxsize=4)
def _cached_road(spec: RoadSpec) -> Road:
    obs = None
    if spec.course == "bump" or spec.bump_shape is not None:
        obs = obstacle(spec.bump_shape or "trapezoid", height_m=spec.bump_height_m,
                       base_m=spec.bump_base_m, top_m=spec.bump_top_m)
    return make_course(spec.course, iso_class=spec.iso_class, length_m=spec.length_m, seed=spec.seed,
                       bump=obs, dx_m=spec.dx_m)
