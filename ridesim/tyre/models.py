"""Tyre models: a named pair of a structure (ridesim.tyre.structures) and an enveloping
(ridesim.tyre.enveloping). ``--tyre-model NAME`` picks a named pair; ``--tyre-structure`` and
``--enveloping`` pick any pair that makes physical sense: a structure driven through road points
needs a road-following enveloping, and the rigid disc needs MuJoCo's contact. A pair without a
name is named ``STRUCTURE/ENVELOPING``; a named pair is always called by its name, so a run's
settings (and its key) do not depend on how the pair was chosen.
"""

from __future__ import annotations

from dataclasses import dataclass

from ridesim.errors import InputError
from ridesim.tyre.enveloping import ENVELOPINGS, Enveloping
from ridesim.tyre.structures import STRUCTURES, Structure

# name -> (structure, enveloping), in the order the command line lists them
NAMED = {
    "point": ("tendon", "point"),
    "envelope": ("tendon", "envelope"),
    "cam": ("tendon", "cam"),
    "ring": ("ring", "cam"),
    "rig": ("tendon", "rig"),
    "ringmap": ("tendon", "ringmap"),
    "ringmap1": ("tendon", "ringmap1"),
    "contact": ("disc", "contact"),
}
DEFAULT = "ringmap1"  # the cheapest model within 10 % of ringmap on the bump and a cleat (docs/tyres.md)
ALIASES = {"follower": DEFAULT}  # the first version's road-following tyre, kept as an alias
NAMES = (*NAMED, *ALIASES)
SEPARATOR = "/"


@dataclass(frozen=True)
class TyreModel:
    """A tyre structure with an enveloping, under its canonical name."""

    name: str
    structure: Structure
    enveloping: Enveloping

    @property
    def description(self) -> str:
        """One line: the structure and what road it feels."""
        return f"{self.structure.description}; {self.enveloping.description}"

    @property
    def steady_start(self) -> bool:
        """Whether a run may start from the linear steady state (ridesim.sim.steady): the road
        ahead must be known before the run, as an effective road."""
        return self.enveloping.road_following


def _allowed() -> str:
    return (f"allowed {', '.join(NAMES)}, or {{structure}}{SEPARATOR}{{enveloping}} with structure "
            f"{', '.join(STRUCTURES)} and enveloping {', '.join(ENVELOPINGS)}")


def pair_name(structure: str, enveloping: str) -> str:
    """The canonical name of a (structure, enveloping) pair; InputError for an unknown or
    senseless pair, naming the options."""
    if structure not in STRUCTURES:
        raise InputError(f"tyre_structure: {structure!r} unknown (allowed {', '.join(STRUCTURES)})")
    if enveloping not in ENVELOPINGS:
        raise InputError(f"enveloping: {enveloping!r} unknown (allowed {', '.join(ENVELOPINGS)})")
    s, e = STRUCTURES[structure], ENVELOPINGS[enveloping]
    if s.road_points != e.road_following:
        fitting = [n for n, x in ENVELOPINGS.items() if x.road_following == s.road_points]
        raise InputError(f"tyre_structure {structure!r} with enveloping {enveloping!r}: no such tyre "
                         f"(the {structure} structure takes enveloping {', '.join(fitting)})")
    if e.iterated and structure != "tendon":
        raise InputError(f"tyre_structure {structure!r} with enveloping {enveloping!r}: no such tyre "
                         f"(the {enveloping} enveloping applies the ring's whole force through the tendon "
                         "structure's law; use --tyre-structure tendon)")
    for name, pair in NAMED.items():
        if pair == (structure, enveloping):
            return name
    return f"{structure}{SEPARATOR}{enveloping}"


def tyre_model(name: str) -> TyreModel:
    """The tyre model of a name (a named pair, an alias or ``STRUCTURE/ENVELOPING``)."""
    if not isinstance(name, str):
        raise InputError(f"tyre_model: {name!r} unknown ({_allowed()})")
    name = ALIASES.get(name, name)
    if name in NAMED:
        structure, enveloping = NAMED[name]
    elif name.count(SEPARATOR) == 1:
        structure, enveloping = name.split(SEPARATOR)
        name = pair_name(structure, enveloping)
    else:
        raise InputError(f"tyre_model: {name!r} unknown ({_allowed()})")
    return TyreModel(name, STRUCTURES[structure], ENVELOPINGS[enveloping])


def resolved(name: str) -> str:
    """The canonical name a tyre-model name stands for (aliases resolved)."""
    return tyre_model(name).name


def choose(model: str | None = None, structure: str | None = None, enveloping: str | None = None) -> str:
    """The canonical tyre-model name of a command line's choice: ``--tyre-model`` alone, or
    ``--tyre-structure`` and/or ``--enveloping`` changing that model's parts."""
    base = tyre_model(model or DEFAULT)
    if structure is None and enveloping is None:
        return base.name
    return pair_name(structure or base.structure.name, enveloping or base.enveloping.name)
