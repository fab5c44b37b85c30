"""The scene written to disk: a car's MJCF with the road as visual heightfields.

The simulated model never holds the road (the road-following couplings feed the road as
precomputed inputs; the contact coupling has its own contact geometry): ``with_road`` takes a
car's XML text and returns it with the road added, placed in the car's world frame, so the
written model.xml shows the car on its road (``python -m mujoco.viewer --mjcf model.xml``) and
simulates exactly as the car. The fields are visual only (contype = conaffinity = 0) and drawn
in geom group ``ROAD_GROUP``; the road is decimated by roads.export.hfield_tiles.
"""

from __future__ import annotations

import numpy as np

from ridesim.model.build import BuiltCar
from ridesim.model.mjcf import _env
from ridesim.names import BODY
from roads.courses import Road
from roads.export import HFIELD_TOL_M, hfield_tiles

ROAD_GROUP = 2  # geom group of the road fields (the car's visual geoms are group 1)
ROAD_FIELD = "road_field"  # names road_field0, road_field1, ... (hfield asset and geom)


def start_x_m(car: BuiltCar) -> float:
    """World x of the front axle at t = 0 in a built car's model (its ``start_x``)."""
    cog = car.vehicle.cog_position(0.0)
    return float(car.model.body(BODY).pos[0] - cog[0])


def with_road(xml: str, road: Road, *, road_x_at_origin_m: float, offset_m: float,
              tol_m: float = HFIELD_TOL_M) -> str:
    """The car's MJCF text with the road's visual heightfields added.

    Args:
        xml: a car's MJCF (ridesim.model.mjcf.render); it must not hold road fields yet.
        road: the road of the run.
        road_x_at_origin_m: road x at world x = 0 (road x = world x + this).
        offset_m: road height at world z = 0 (world z = road z - this; the couplings' offset).
        tol_m: the decimated fields hold every road sample within this.
    """
    if xml.count("<worldbody>") != 1 or f'name="{ROAD_FIELD}0"' in xml:
        raise ValueError("with_road: expected one car model without road fields")
    fields = []
    for i, tile in enumerate(hfield_tiles(road, tol_m)):
        f = tile.mjcf()
        f["name"] = f"{ROAD_FIELD}{i}"
        f["pos"] = np.asarray(f["pos"]) - [road_x_at_origin_m, 0.0, offset_m]
        fields.append(f)
    macros = _env().get_template("road.xml.j2").module
    xml = xml.replace("  <worldbody>", f"{macros.assets(fields)}\n\n  <worldbody>", 1)
    head, sep, tail = xml.partition("<worldbody>")
    return head + sep + macros.geoms(fields, ROAD_GROUP) + tail


def car_scene(car: BuiltCar, road: Road, front_axle_start_m: float, offset_m: float) -> str:
    """A built car's XML with the road placed as a run has it: the front axle at road x
    ``front_axle_start_m`` at t = 0 and the road lowered by the coupling's ``offset_m``."""
    return with_road(car.xml, road, road_x_at_origin_m=front_axle_start_m - start_x_m(car), offset_m=offset_m)
