"""Vehicle parameters: the schema (ridesim.params.schema) and loading (ridesim.params.load)."""

from ridesim.params.load import (
    SCALE_RANGE,
    apply_overrides,
    apply_scale,
    list_presets,
    load_raw,
    load_vehicle,
    parse_scale,
    preset_path,
    validate,
    vehicle_from_dict,
    with_suspension_model,
)
from ridesim.params.schema import GRAVITY, Vehicle

__all__ = ["GRAVITY", "SCALE_RANGE", "Vehicle", "apply_overrides", "apply_scale", "list_presets", "load_raw",
           "load_vehicle", "parse_scale", "preset_path", "validate", "vehicle_from_dict",
           "with_suspension_model"]
