"""MkDocs hook: the manual's tables that are generated from the code at build time, so they
cannot go stale.

Markers in a page's Markdown are replaced:

- ``<!-- ridesim:vehicle-keys -->``: every key of a vehicle file (the pydantic schema,
  ridesim.params.schema), with its unit, its allowed range, the preset's value and the
  preset's own note on where the value comes from ([study], [assumed], [published]);
- ``<!-- ridesim:help CMD -->``: the command's own description (its docstring);
- ``<!-- ridesim:options CMD -->``: the command's options (name, type, default, help) as the
  command line defines them;
- ``<!-- ridesim:commands -->``: the table of every command with its one-line summary;
- ``<!-- ridesim:modules -->``: every module of the ``ridesim`` and ``roads`` packages with the
  first line of its docstring (read from the source tree, nothing imported).

The build fails (PluginError) on a marker that names no command, and when a command of the
command line has no page ``commands/<name>.md``.
"""

from __future__ import annotations

import ast
import re
import typing
from pathlib import Path

import tomllib
from mkdocs.exceptions import PluginError

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ROOT / "vehicle_mjcf" / "presets"
MARKER = re.compile(r"<!--\s*ridesim:([a-z-]+)(?:\s+([a-z-]+))?\s*-->")

# unit from the key's suffix (the schema names every dimensional key by its unit); longest first
UNITS = (("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"), ("_n_m_per_rad", "N m/rad"), ("_kg_m2", "kg m²"),
         ("_kg", "kg"), ("_hz", "Hz"), ("_m", "m"), ("_n", "N"), ("_s", "s"))


def _cli():
    import typer

    from ridesim.cli import app

    return typer.main.get_command(app)


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


# --- commands ---------------------------------------------------------------------------------


def _command(name: str):
    commands = _cli().commands
    if name not in commands:
        raise PluginError(f"docs: a marker names the command {name!r}, which the command line does not have "
                          f"(it has {', '.join(sorted(commands))})")
    return commands[name]


def _default(param) -> str:
    if param.param_type_name == "argument":
        return "required"
    if param.required:
        return "**required**"
    if param.is_flag and param.secondary_opts:
        return f"`{param.opts[0] if param.default else param.secondary_opts[0]}`"
    if param.is_flag or param.default in (None, (), []):
        return ""
    return f"`{param.default}`"


def options_table(name: str) -> str:
    """The options of ``ridesim NAME`` as a Markdown table."""
    rows = ["| option | default | meaning |", "|---|---|---|"]
    for param in _command(name).params:
        if getattr(param, "hidden", False):
            continue
        if param.param_type_name == "argument":
            flag = param.name.upper()
        else:
            flag = " / ".join(f"`{o}`" for o in (*param.opts, *param.secondary_opts))
            if param.multiple and "repeatable" not in (getattr(param, "help", None) or ""):
                flag += " (repeatable)"
        rows.append(f"| {flag} | {_default(param)} | {_cell(getattr(param, 'help', None) or '')} |")
    return "\n".join(rows)


def command_help(name: str) -> str:
    """The command's own description."""
    return (_command(name).help or "").strip()


def commands_table() -> str:
    """Every command with the first line of its help and a link to its page."""
    rows = ["| command | does |", "|---|---|"]
    for name, cmd in _cli().commands.items():
        first = (cmd.help or "").strip().split("\n\n")[0].replace("\n", " ")
        rows.append(f"| [`ridesim {name}`](commands/{name}.md) | {_cell(first)} |")
    return "\n".join(rows)


# --- vehicle files ----------------------------------------------------------------------------


TABLE_UNITS = {"bump": "m/s, N", "rebound": "m/s, N", "points": "m, N"}  # [x, force] tables (params.elements)


def _unit(key: str, annotation) -> str:
    if str(annotation).startswith("list["):
        return TABLE_UNITS.get(key, "-")
    if "tuple" in str(annotation):
        return "m (x, y, z)"
    for suffix, unit in UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


def _range(field) -> str:
    low = high = None
    for m in field.metadata:
        for attr, bracket in (("gt", "("), ("ge", "[")):
            if getattr(m, attr, None) is not None:
                low = f"{bracket}{getattr(m, attr):g}"
        for attr, bracket in (("lt", ")"), ("le", "]")):
            if getattr(m, attr, None) is not None:
                high = f"{getattr(m, attr):g}{bracket}"
    if str(field.annotation).startswith("list["):
        return "[x, force] points: x >= 0 rising, force >= 0 not falling, at least two"
    if "tuple" in str(field.annotation):
        return "each in [-5, 5]"
    if low is None and high is None:
        return ""
    return f"{low or '(-inf'}, {high or 'inf)'}"


def preset_notes(path: Path) -> dict[str, dict[str, tuple[str, str]]]:
    """{section: {key: (value text, note)}} of a preset TOML, with each key's comment (its
    inline comment, else the comment lines just above it); a section's opening comment is
    under the key ``""``."""
    out: dict[str, dict[str, tuple[str, str]]] = {"": {}}
    section, pending = "", []
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line:
            pending = []
            continue
        if line.startswith("#"):
            pending.append(line.lstrip("#").strip())
            continue
        code, _, comment = line.partition("#")
        if code.startswith("["):
            section = code.strip().strip("[]")
            out.setdefault(section, {})[""] = ("", comment.strip())
            pending = []
            continue
        key, _, value = code.partition("=")
        note = comment.strip()
        if pending and not note:
            note = " ".join(pending)
        elif pending and len(out[section]) <= 1:
            old = out[section].get("", ("", ""))[1]
            out[section][""] = ("", f"{old} {' '.join(pending)}".strip())
        out[section][key.strip()] = (value.strip(), note)
        pending = []
    return out


def _model_table(model, section: str, notes: dict) -> list[str]:
    from pydantic import BaseModel

    values = notes.get(section, {})
    rows = ["| key | unit | allowed | preset value | source / note |", "|---|---|---|---|---|"]
    subtables = []
    for key, field in model.model_fields.items():
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            subtables.append((key, annotation, False))
            continue
        inner = [a for a in typing.get_args(annotation) if isinstance(a, type) and issubclass(a, BaseModel)]
        if inner:  # an optional table (a force element): its own table, absent by default
            subtables.append((key, inner[0], True))
            continue
        value, note = values.get(key, ("", ""))
        allowed = _range(field)
        if key == "suspension":
            allowed = f"`\"{field.default}\"`"
        elif not field.is_required():
            allowed = f"{allowed}; optional, default `{field.default}`".lstrip("; ")
        rows.append(f"| `{key}` | {_unit(key, annotation)} | {_cell(allowed)} | {_cell(value)} | {_cell(note)} |")
    out = [f"### `[{section}]`" + (f" ({model.__name__})" if "." not in section else ""), ""]
    head = values.get("", ("", ""))[1]
    if head:
        out += [f"Preset note: *{_cell(head)}*", ""]
    out += rows + [""]
    for key, sub, optional in subtables:
        table = _model_table(sub, f"{section}.{key}", notes)
        if optional:
            table[0] += f" (optional, {sub.__name__}: absent, the element is not there; values of `baseline_curves`)"
        out += table
    return out


def vehicle_tables() -> str:
    """Every section of a vehicle file, from the schema, with the presets' values and notes."""
    from ridesim.params import schema

    # the force elements' optional tables take their values and notes from baseline_curves
    baseline = preset_notes(PRESETS / "baseline_curves.toml") | preset_notes(PRESETS / "baseline.toml")
    sections = [("body", schema.Body, baseline), ("unsprung", schema.Unsprung, baseline),
                ("tyre", schema.Tyre, baseline)]
    for axle, name in (("front", "FRONT_SUSPENSIONS"), ("rear", "REAR_SUSPENSIONS")):
        union = getattr(schema, name).__origin__ if hasattr(getattr(schema, name), "__origin__") else None
        types = getattr(union, "__args__", None) or (union,)
        for cls in types:
            kind = cls.model_fields["suspension"].default
            preset = next((p for p in sorted(PRESETS.glob("*.toml"))
                           if preset_notes(p).get(axle, {}).get("suspension", ("",))[0].strip('"') == kind), None)
            notes = (preset_notes(PRESETS / "baseline_curves.toml") | preset_notes(preset)) if preset else baseline
            if preset is None or preset.stem == "baseline":
                notes, preset = baseline, PRESETS / "baseline.toml"
            sections.append((axle, cls, notes, preset.stem))
    sections.append(("points", schema.Points, baseline))
    out = []
    for entry in sections:
        section, model, notes = entry[:3]
        table = _model_table(model, section, notes)
        if len(entry) == 4:
            table[0] = f"### `[{section}]`, `suspension = \"{model.model_fields['suspension'].default}\"` " \
                       f"({model.__name__}; values of the `{entry[3]}` preset)"
        out += table
    return "\n".join(out)


def preset_list() -> str:
    """The presets with their descriptions."""
    rows = ["| preset | description |", "|---|---|"]
    for path in sorted(PRESETS.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        base = f" (`base = \"{data['base']}\"`)" if "base" in data else ""
        rows.append(f"| `{path.stem}`{base} | {_cell(data.get('description', ''))} |")
    return "\n".join(rows)


# --- modules ----------------------------------------------------------------------------------


def modules_table() -> str:
    """Every module of ridesim and roads, with its docstring's first line (from the source)."""
    rows = ["| module | what it is for |", "|---|---|"]
    for package in ("ridesim", "roads"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            if any(p.startswith("_") for p in parts[1:]) and rel.name != "__init__":
                continue
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            rows.append(f"| `{'.'.join(parts)}` | {_cell(doc.split(chr(10) + chr(10))[0])} |")
    return "\n".join(rows)


# --- hooks ------------------------------------------------------------------------------------


def on_files(files, config):
    """Every command of the command line has its page."""
    missing = [name for name in _cli().commands if files.get_file_from_path(f"commands/{name}.md") is None]
    if missing:
        raise PluginError("docs: no page for " + ", ".join(f"`ridesim {m}` (write docs/commands/{m}.md and add "
                                                            "it to nav in mkdocs.yml)" for m in missing))
    return files


def on_page_markdown(markdown, page, config, files):
    """Replace the markers (module docstring) with the generated tables."""

    def replace(match: re.Match) -> str:
        kind, arg = match.group(1), match.group(2)
        if kind == "options":
            return options_table(arg)
        if kind == "help":
            return command_help(arg)
        if kind == "commands":
            return commands_table()
        if kind == "vehicle-keys":
            return vehicle_tables()
        if kind == "presets":
            return preset_list()
        if kind == "modules":
            return modules_table()
        raise PluginError(f"docs: unknown marker {match.group(0)} in {page.file.src_path}")

    return MARKER.sub(replace, markdown)
