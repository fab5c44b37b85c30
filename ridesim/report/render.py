"""Rendering: the Jinja environment of the report templates (HTML-escaped, StrictUndefined) and
its number filters."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import jinja2

TEMPLATES = Path(__file__).resolve().parent / "templates"
DASH = "\u2013"


def num(value, spec: str = ".3g") -> str:
    """A number formatted by ``spec`` (a float format); None, NaN and non-numbers as they are
    or a dash, booleans as yes/no."""
    if value is None:
        return DASH
    if isinstance(value, bool):
        return "yes" if value else "no"
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(x):
        return DASH
    return format(x, spec)


def scaled(value, factor: float, spec: str = ".3g") -> str:
    """``num(value * factor)``: a value shown in another unit (m -> mm: factor 1000)."""
    try:
        return num(None if value is None else float(value) * factor, spec)
    except (TypeError, ValueError):
        return str(value)


def value(v) -> str:
    """Any parameter value as text: numbers to 6 significant digits, lists as "a, b, c"."""
    if isinstance(v, list):
        return ", ".join(value(x) for x in v)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return num(v, ".6g")
    return num(v)


@functools.lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """The template environment (cached): templates/ of this package, autoescaped HTML."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters.update(num=num, scaled=scaled, value=value)
    return env


def render(template: str, context: dict) -> str:
    """The page of one template with its context."""
    return environment().get_template(template).render(**context)
