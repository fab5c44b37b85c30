"""The inputs that made a result, as table rows: vehicle, road, settings, versions.

Generic over the vehicle's sections: a parameter's unit is read from its name's suffix
(``spring_rate_n_per_m`` -> N/m), so a new suspension type's keys show without changes here.
"""

from __future__ import annotations

from typing import Any

# suffix -> unit, longest first (ridesim names carry their SI unit)
_UNITS = (
    ("_n_m_per_rad", "N m/rad"), ("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"), ("_kg_m2", "kg m^2"),
    ("_kmh", "km/h"), ("_kg", "kg"), ("_hz", "Hz"), ("_rad", "rad"), ("_deg", "deg"), ("_n", "N"),
    ("_s", "s"), ("_m", "m"),
)

# the parameters a ride engineer looks for first: (section, key, label); absent ones are left out
KEY_PARAMETERS = (
    ("body", "sprung_mass_kg", "sprung mass"),
    ("unsprung", "total_mass_kg", "unsprung mass, all four corners"),
    ("unsprung", "front_axle_share", "unsprung mass, front axle share"),
    ("body", "cog_to_front_axle_m", "CoG to front axle (a)"),
    ("body", "cog_to_rear_axle_m", "CoG to rear axle (b)"),
    ("body", "cog_height_m", "CoG height (h)"),
    ("front", "suspension", "front suspension"),
    ("front", "spring_rate_n_per_m", "front spring rate, along the spring axis"),
    ("front", "damper_n_s_per_m", "front damper coefficient, along the damper axis"),
    ("front", "track_m", "front track"),
    ("front", "limit_travel_m", "front limit travel (jounce)"),
    ("rear", "suspension", "rear suspension"),
    ("rear", "spring_rate_n_per_m", "rear spring rate, along the spring axis"),
    ("rear", "damper_n_s_per_m", "rear damper coefficient, along the damper axis"),
    ("rear", "twist_beam_torsion_n_m_per_rad", "rear twist-beam torsion stiffness"),
    ("rear", "track_m", "rear track"),
    ("rear", "limit_travel_m", "rear limit travel (jounce)"),
    ("tyre", "vertical_stiffness_n_per_m", "tyre vertical stiffness Cz at the nominal load"),
    ("tyre", "quadratic_stiffness_coeff", "tyre quadratic stiffness term q_Fz2"),
    ("tyre", "nominal_load_n", "tyre nominal load Fz0"),
    ("tyre", "vertical_damping_n_s_per_m", "tyre vertical damping"),
    ("tyre", "unloaded_radius_m", "tyre unloaded radius R0"),
    ("tyre", "width_m", "tyre width"),
    ("tyre", "file", "tyre property file"),
    ("tyre", "file_sha256", "tyre property file sha256"),
)

# road.npz meta (summary "road") -> (label, unit)
ROAD_FIELDS = (
    ("course", "course", ""),
    ("iso_class", "ISO 8608 roughness class", ""),
    ("length_m", "course length", "m"),
    ("seed", "random-phase seed", ""),
    ("bump.shape", "obstacle shape", ""),
    ("bump.height_m", "obstacle height", "m"),
    ("bump.base_m", "obstacle base length", "m"),
    ("bump.top_m", "obstacle flat-top length", "m"),
    ("bump.start_m", "obstacle start along the course", "m"),
    ("track_m", "distance between the two wheel tracks", "m"),
    ("dx", "grid spacing along the road", "m"),
    ("dy", "grid spacing across the road", "m"),
    ("generator_version", "road generator", ""),
)


def unit_of(key: str) -> str:
    """The SI unit a ridesim parameter name carries in its suffix ('' for none, '-' for ratios)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    if key.endswith(("_share", "_ratio", "_coeff", "_index")):
        return "-"
    return ""


def label_of(key: str) -> str:
    """A parameter name in words, without its unit suffix."""
    for suffix, _ in _UNITS:
        if key.endswith(suffix):
            key = key[: -len(suffix)]
            break
    return key.replace("_", " ")


def _get(data: dict, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def key_parameters(vehicles: list[dict]) -> list[dict]:
    """Rows ``{"label", "unit", "values"}`` of the key parameters, one value per vehicle given
    (None where a vehicle lacks the parameter); a row no vehicle has is left out."""
    rows = []
    for section, key, label in KEY_PARAMETERS:
        values = [_get(v, f"{section}.{key}") for v in vehicles]
        if any(value is not None for value in values):
            rows.append({"label": label, "unit": unit_of(key), "values": values})
    return rows


def parameter_tables(vehicle: dict) -> list[dict]:
    """Every resolved parameter, one table per section: ``{"section", "rows": [{"key", "label",
    "unit", "value"}]}``; vectors (hardpoints, point positions) as "x, y, z" in m."""
    tables = []
    for section, block in vehicle.items():
        if not isinstance(block, dict):
            continue
        rows = []
        for key, value in _flatten(block):
            is_vector = isinstance(value, list)
            rows.append({"key": key, "label": label_of(key.rpartition(".")[2]),
                         "unit": "m" if is_vector else unit_of(key), "value": value})
        tables.append({"section": section, "rows": rows})
    return tables


def _flatten(block: dict, prefix: str = ""):
    for key, value in block.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def road_rows(meta: dict) -> list[dict]:
    """Rows ``{"label", "unit", "value"}`` of a road's meta (summary ``road``); a course without an
    obstacle says so; keys not in ROAD_FIELDS follow by their names."""
    rows = []
    known = set()
    for key, label, unit in ROAD_FIELDS:
        known.add(key.partition(".")[0])
        value = _get(meta, key)
        if value is not None:
            rows.append({"label": label, "unit": unit, "value": value})
    if meta.get("bump") is None:
        rows.insert(min(len(rows), 4), {"label": "obstacle", "unit": "", "value": "none"})
    for key, value in _flatten({k: v for k, v in meta.items() if k not in known}):
        rows.append({"label": label_of(key), "unit": unit_of(key), "value": value})
    return rows


# sim.config (summary) / config (optimisation study.json) -> (label, unit)
SETTING_FIELDS = (
    ("timestep_s", "integration step", "s"),
    ("output_rate_hz", "output sample rate", "Hz"),
    ("start", "start (steady: the car's response to the road's history; static: equilibrium)", "-"),
    ("history_s", "road history driving the steady start", "s"),
    ("lead_s", "lead-in before the record (not recorded)", "s"),
    ("pre_s", "record before the front tyre meets the obstacle", "s"),
    ("post_s", "record after the rear tyre has left it", "s"),
    ("duration_s", "record length (courses without an obstacle)", "s"),
    ("max_airborne_s", "longest tyre lift-off allowed", "s"),
    ("max_speed_error", "largest speed error allowed", "-"),
    ("max_wall_s", "wall-time limit per run", "s"),
)


def _distinct(items: list[tuple[str, dict]]) -> list[tuple[str, dict]]:
    """Group equal dicts: (the labels that share one, joined by ', ', the dict), first-seen order."""
    groups: list[tuple[list[str], dict]] = []
    for label, data in items:
        for labels, seen in groups:
            if seen == data:
                labels.append(label)
                break
        else:
            groups.append(([label], data))
    return [(", ".join(labels), data) for labels, data in groups]


def inputs_block(vehicles: list[tuple[str, dict]], road_meta: dict, tyre_models: list[str], speeds: list[float],
                 settings: dict, versions: list[tuple[str, dict]], command: dict | None) -> dict:
    """The "inputs" section of a report.

    Args:
        vehicles: (run label, resolved vehicle dict) per run; equal vehicles share a column.
        road_meta: the road's meta (summary ``road``).
        tyre_models: the tyre-road couplings used (summary ``sim.tire_model``).
        speeds: km/h.
        settings: the simulation settings (summary ``sim.config``).
        versions: (run label, versions dict) per run; equal ones share a column.
        command: the command record (``ridesim.report.command.read_command``) or None.
    """
    distinct = _distinct(vehicles)
    first = distinct[0][1] if distinct else {}
    versions_distinct = _distinct([(label, v) for label, v in versions if v])
    libraries: list[str] = []
    for _, v in versions_distinct:
        libraries += [k for k in v if k not in libraries]
    return {
        "vehicle_name": first.get("name", "?"),
        "vehicle_description": first.get("description", ""),
        "vehicle_columns": [label for label, _ in distinct],
        "key_rows": key_parameters([v for _, v in distinct]),
        "parameter_tables": parameter_tables(first),
        "road_rows": road_rows(road_meta or {}),
        "tyre_models": sorted(set(tyre_models)),
        "speeds": list(dict.fromkeys(float(s) for s in speeds)),
        "settings": [{"label": label, "unit": unit, "value": settings[key]}
                     for key, label, unit in SETTING_FIELDS if settings.get(key) is not None],
        "versions_columns": [label for label, _ in versions_distinct],
        "versions_rows": [{"name": lib, "values": [v.get(lib) for _, v in versions_distinct]} for lib in libraries],
        "command": command,
    }


def summaries_inputs(summaries: list[tuple[str, dict]], command: dict | None) -> dict:
    """``inputs_block`` of one or more run summaries ((label, summary) pairs, same road)."""
    first = summaries[0][1]
    versions = [(label, s.get("versions") or {"ridesim": s.get("ridesim_version")}) for label, s in summaries]
    # the start and lead a run used are in its placement (sim.config's lead_s is None: "the start's default")
    placement = first["sim"].get("placement") or {}
    settings = {**(first["sim"].get("config") or {}),
                **{k: placement[k] for k in ("start", "history_s", "lead_s") if placement.get(k) is not None}}
    return inputs_block([(label, s["vehicle"]) for label, s in summaries], first.get("road") or {},
                        [s["sim"].get("tire_model", "?") for _, s in summaries],
                        [s["speed_kmh"] for _, s in summaries], settings, versions, command)
