"""Loading vehicles: preset or TOML file, ``base = "PRESET"``, ``--set`` overrides, ``--scale``.

Errors are ``InputError`` messages that name the file, the field and the allowed range.
"""

from __future__ import annotations

import copy
import math
from importlib import resources
from pathlib import Path
from typing import Any

import tomllib
from pydantic import ValidationError

from ridesim.errors import InputError
from ridesim.names import DESIGN_VARIABLES
from ridesim.params.schema import AXLE_TYPES, Vehicle
from ridesim.params.tir import tyre_values

SCALE_RANGE = (0.05, 20.0)  # accepted range for a design-variable factor on the command line
SUSPENSION_TAGS = tuple(AXLE_TYPES)  # the suspension types the schema knows
MAX_BASE_DEPTH = 8  # a chain of `base =` files longer than this is refused (catches cycles)


def _format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"invalid vehicle parameters in {source}:"]
    for e in err.errors():
        # a discriminated union adds the suspension tag to the location: drop it, users
        # write front.spring_rate_n_per_m
        parts = [str(p) for p in e["loc"]]
        if len(parts) > 1 and parts[0] in ("front", "rear") and parts[1] in SUSPENSION_TAGS:
            del parts[1]
        loc = ".".join(parts)
        value = e.get("input")
        shown = "" if isinstance(value, dict) else f" = {value!r}"
        message = e["msg"]
        if e["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc, shown = f"{loc}.suspension", f" = {e.get('ctx', {}).get('tag', '')!r}"
            message = f"unknown suspension type (allowed {e.get('ctx', {}).get('expected_tags', '')})"
        lines.append(f"  {loc or '(top level)'}{shown}: {message}")
    return "\n".join(lines)


def preset_path(name: str) -> Path:
    """Path of a shipped preset, e.g. ``baseline``."""
    return Path(str(resources.files("vehicle_mjcf") / "presets" / f"{name}.toml"))


def list_presets() -> list[str]:
    """Names of the shipped presets."""
    folder = resources.files("vehicle_mjcf") / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


VEHICLE_MAX_BYTES = 2**20  # 1 MiB: a vehicle file is a few kB, tables included
TOML_MAX_DEPTH = 32  # tables and arrays nested; a vehicle file needs 5


def _depth(value: Any) -> int:
    """Nesting depth of tables and arrays, counted without recursion (a hostile file is deep)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > TOML_MAX_DEPTH:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def _read_toml(path: Path) -> dict[str, Any]:
    from ridesim.io.files import read_regular

    try:
        data = read_regular(path, "vehicle file", VEHICLE_MAX_BYTES)
    except InputError as exc:
        raise InputError(f"vehicle: {exc}") from None
    too_deep = InputError(f"vehicle: {path} nests tables or arrays deeper than the bound of {TOML_MAX_DEPTH}")
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"vehicle: {path} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"vehicle: {path} is not a text (UTF-8) TOML file") from None
    except RecursionError:
        raise too_deep from None
    if _depth(raw) > TOML_MAX_DEPTH:
        raise too_deep
    return raw


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` over ``base``, section by section (tables merge, values replace). An axle
    table that names another suspension type replaces the base's table whole (its keys differ)."""
    out = copy.deepcopy(base)
    for key, value in changes.items():
        other_type = isinstance(value, dict) and isinstance(out.get(key), dict) and \
            value.get("suspension", out[key].get("suspension")) != out[key].get("suspension")
        if isinstance(value, dict) and isinstance(out.get(key), dict) and not other_type:
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --- .tir tyre property files (ridesim.params.tir) ---------------------------------------------
def _apply_tyre_file(raw: dict[str, Any], folder: Path, source: str, tir: str | None = None) -> dict[str, Any]:
    """The ``[tyre]`` table overlaid with a .tir file's values: ``tir`` (relative to the current
    folder) or else the table's own ``file = "x.tir"`` (relative to ``folder``, the TOML's folder).
    The file wins for the keys it provides; the table's other keys stay."""
    tyre = raw.get("tyre", {})
    if tir is None:
        given = tyre.get("file") if isinstance(tyre, dict) else None
        if given is None:
            return raw
        if not isinstance(given, str) or not given:
            raise InputError(f"vehicle: {source}: tyre.file = {given!r} must be the path of a .tir file")
        if not (folder / given).is_file():
            raise InputError(f"vehicle: {source}: tyre.file = {given!r}: no such file ({(folder / given).resolve()})")
        try:
            return {**raw, "tyre": {**tyre, **tyre_values(folder / given)}}
        except InputError as exc:
            raise InputError(f"vehicle: {source}: tyre.file = {given!r}: {exc}") from None
    if not isinstance(tyre, dict):
        raise InputError(f"vehicle: {source}: [tyre] must be a table")
    return {**raw, "tyre": {**tyre, **tyre_values(tir)}}
# --- end of .tir tyre property files -----------------------------------------------------------


# --- force-element tables from CSV files (ridesim.params.elements) -----------------------------
ELEMENT_TABLES = {"damper": None, "spring": "points", "jounce_bumper": "points", "rebound_stop": "points"}
TABLE_MAX_BYTES = 2**16  # a dyno sheet is a few hundred bytes


def read_table_csv(path: Path, key: str) -> list[list[float]]:
    """[x, force] rows of a two-column CSV (an optional header line, ``#`` comments); InputError
    naming ``key`` for a file that cannot be read or a row that is not two numbers."""
    from ridesim.io.files import read_regular

    try:
        text = read_regular(path, f"{key}.file", TABLE_MAX_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{key}.file {path}: not a text (UTF-8) CSV file") from None
    rows, first = [], True
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.replace(";", ",").split(",")]
        header, first = first and not all(_numeric(c) for c in cells), False
        if header:
            continue
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise InputError(f"{key}.file {path}: line {number} {line!r} is not two numbers") from None
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise InputError(f"{key}.file {path}: line {number} {line!r}: expected two finite numbers "
                             "(x, force)")
        rows.append(values)
    if not rows:
        raise InputError(f"{key}.file {path}: no [x, force] rows")
    return rows


def _numeric(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def damper_branches(rows: list[list[float]], key: str) -> dict[str, list[list[float]]]:
    """A dyno sheet's signed rows (velocity + bump, - rebound; force signed alike) as the two
    positive branches; a force whose sign is not its velocity's is refused."""
    bump, rebound = [], []
    for v, f in rows:
        if v * f < 0 or (v == 0 and f != 0):
            raise InputError(f"{key}: force of the wrong sign at velocity {v:g} m/s: {f:g} N (+ bump, - rebound, "
                             "the force's sign is its velocity's)")
        if v >= 0:
            bump.append([v, f])
        if v <= 0:
            rebound.append([-v, -f])
    return {"bump": bump, "rebound": sorted(rebound)}


def _apply_element_files(raw: dict[str, Any], folder: Path, source: str) -> dict[str, Any]:
    """Each axle's element tables given as ``file = "x.csv"`` (relative to the TOML's folder),
    read into the table's arrays (the file's name is kept as a record)."""
    out = raw
    for axle in ("front", "rear"):
        section = raw.get(axle)
        if not isinstance(section, dict):
            continue
        for element, column in ELEMENT_TABLES.items():
            table = section.get(element)
            if not isinstance(table, dict) or "file" not in table:
                continue
            key = f"{axle}.{element}"
            given = table["file"]
            if not isinstance(given, str) or not given:
                raise InputError(f"vehicle: {source}: {key}.file = {given!r} must be the path of a CSV file")
            arrays = ("bump", "rebound") if column is None else (column,)
            if any(a in table for a in arrays):
                raise InputError(f"vehicle: {source}: {key}: give the table in the file or as "
                                 f"{' and '.join(arrays)}, not both")
            try:
                rows = read_table_csv(folder / given, key)
                values = damper_branches(rows, key) if column is None else {column: rows}
            except InputError as exc:
                raise InputError(f"vehicle: {source}: {exc}") from None
            out = {**out, axle: {**out[axle], element: {**table, **values}}}
    return out


def _scale_tables(section: dict[str, Any], key: str, factor: float) -> None:
    """A design variable's factor on the force axis of its element's table (damper, spring)."""
    element = {"damper_n_s_per_m": "damper", "spring_rate_n_per_m": "spring"}.get(key)
    table = section.get(element) if element else None
    if not isinstance(table, dict):
        return
    for branch in ("bump", "rebound", "points"):
        if isinstance(table.get(branch), list):
            table[branch] = [[p[0], float(p[1]) * factor] if isinstance(p, list | tuple) and len(p) == 2 else p
                             for p in table[branch]]
# --- end of force-element tables ------------------------------------------------------------------


def load_raw(vehicle: str, _depth: int = 0) -> dict[str, Any]:
    """Read a preset name or a TOML file path into a plain dict, resolving ``base =``.

    A file that starts with ``base = "baseline"`` (a preset name, or a path relative to the
    file) holds only the keys that change; tables are merged key by key.
    """
    path = Path(vehicle)
    if not (path.suffix == ".toml" and path.exists()):
        if vehicle not in list_presets():
            raise InputError(
                f"vehicle: {vehicle!r} is neither a preset ({', '.join(list_presets())}) "
                "nor an existing .toml file"
            )
        path = preset_path(vehicle)
    raw = _read_toml(path)
    base = raw.pop("base", None)
    raw = _apply_tyre_file(raw, path.parent, str(path))
    raw = _apply_element_files(raw, path.parent, str(path))
    if base is None:
        return raw
    if not isinstance(base, str):
        raise InputError(f"vehicle: {path}: base = {base!r} must be a preset name or a .toml path")
    if _depth >= MAX_BASE_DEPTH:
        raise InputError(f"vehicle: {path}: more than {MAX_BASE_DEPTH} nested `base =` files (a cycle?)")
    relative = path.parent / base
    target = str(relative) if base.endswith(".toml") and relative.exists() else base
    return _merge(load_raw(target, _depth + 1), raw)


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare string; validation decides


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` overrides with dotted keys (``front.spring_rate_n_per_m=25000``)."""
    out = copy.deepcopy(raw)
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(f"--set: expected KEY=VALUE, got {item!r}")
        node = out
        parts = key.strip().split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise InputError(f"--set: unknown parameter {key!r} (no section {part!r})")
            node = node[part]
        if parts[-1] not in node:
            raise InputError(f"--set: unknown parameter {key!r}")
        node[parts[-1]] = _parse_value(value.strip())
    return out


def parse_scale(items: list[str] | str | None, option: str = "--scale") -> dict[str, float]:
    """Parse ``front_spring=0.5,rear_damper=2`` (repeatable) into factors; a name given twice
    is refused. ``option`` names the command-line option in the messages.

    The names are the design variables of ``ridesim.names.DESIGN_VARIABLES``, the same
    table that ``--vary`` and ``optimize --variables`` use.
    """
    if not items:
        return {}
    if isinstance(items, str):
        items = [items]
    factors: dict[str, float] = {}
    for chunk in items:
        for item in chunk.split(","):
            if not item.strip():
                continue
            name, sep, value = item.partition("=")
            name = name.strip()
            if not sep or name not in DESIGN_VARIABLES:
                raise InputError(
                    f"{option}: {item!r}: expected NAME=FACTOR with NAME one of "
                    f"{', '.join(DESIGN_VARIABLES)}"
                )
            try:
                factor = float(value)
            except ValueError:
                raise InputError(f"{option} {name}: {value!r} is not a number") from None
            lo, hi = SCALE_RANGE
            if not (lo <= factor <= hi) or not math.isfinite(factor):
                raise InputError(f"{option} {name} = {factor}: allowed range is [{lo}, {hi}]")
            if name in factors:
                raise InputError(f"{option}: {name} is given twice ({factors[name]:g} and {factor:g}); give each "
                                 "design variable once")
            factors[name] = factor
    return factors


def apply_scale(raw: dict[str, Any], factors: dict[str, float]) -> dict[str, Any]:
    """Multiply the parameters of the named design variables by their factors (a damper or
    spring table's forces with its coefficient: the factor scales the force axis)."""
    out = copy.deepcopy(raw)
    for name, factor in factors.items():
        var = DESIGN_VARIABLES[name]
        section = out.get(var.section)
        if not isinstance(section, dict) or var.key not in section:
            kind = section.get("suspension", "?") if isinstance(section, dict) else "?"
            raise InputError(f"design variable {name}: this vehicle has no {var.section}.{var.key} "
                             f"(its {var.section} suspension is {kind})")
        section[var.key] = float(section[var.key]) * factor
        _scale_tables(section, var.key, factor)
    return out


def validate(raw: dict[str, Any], source: str = "vehicle") -> Vehicle:
    """Validate a raw parameter dict; errors name every bad field and its allowed range."""
    try:
        return Vehicle.model_validate(raw)
    except ValidationError as err:
        raise InputError(_format_validation_error(err, source)) from None


def load_vehicle(
    vehicle: str = "baseline",
    overrides: list[str] | None = None,
    scale: dict[str, float] | None = None,
    tyre_file: str | None = None,
) -> Vehicle:
    """Load a preset or TOML file, apply ``--set`` overrides, then ``--scale`` factors.

    ``tyre_file`` (``--tyre FILE.tir``, relative to the current folder) overlays a .tir file's
    values on the ``[tyre]`` table before the overrides."""
    raw = load_raw(vehicle)
    if tyre_file is not None:
        raw = _apply_tyre_file(raw, Path.cwd(), vehicle, tir=tyre_file)
    raw = apply_overrides(raw, overrides or [])
    raw = apply_scale(raw, scale or {})
    return validate(raw, source=vehicle)


def with_suspension_model(vehicle: Vehicle, tier: str) -> Vehicle:
    """The vehicle in another suspension model tier (``linkage`` or ``reduced``; InputError names
    the field and the allowed values)."""
    return validate({**vehicle.model_dump(mode="json"), "suspension_model": tier}, source="--suspension-model")


def vehicle_from_dict(data: dict[str, Any]) -> Vehicle:
    """Rebuild a vehicle from the resolved dict stored in vehicle.json / summary.json."""
    if not isinstance(data, dict):
        raise InputError("resolved vehicle: expected a table of parameters")
    return validate(data, source="resolved vehicle")
