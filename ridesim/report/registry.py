"""The registry of report kinds: how a folder is recognised, read and rendered.

A kind is one module in ``ridesim/report/kinds/`` that defines ``KIND = ReportKind(...)`` and one
Jinja template in ``ridesim/report/templates/``; the modules of that package are found at first
use, so adding a kind (a study folder, say) touches nothing else. Detection tries the kinds from
the highest ``priority`` down and takes the first whose ``detect`` says yes.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ridesim.errors import InputError


@dataclass(frozen=True)
class ReportKind:
    """One kind of result folder and how its report is made.

    Attributes:
        name: short name (``run``, ``sweep``, ``optimisation``); the template context gets it as ``kind``.
        title: what the page calls it ("Run", "Sweep", ...).
        detect: ``detect(folder) -> bool``, from marker files only: it must still say yes when a
            file the report needs is missing, so that ``context`` can refuse naming that file.
        context: ``context(folder) -> dict`` of everything the template shows; reads only through
            ``ridesim.io.readers`` (a missing or bad file raises InputError naming it) and writes nothing.
        template: the template's file name in ``ridesim/report/templates/``.
        priority: detection order, highest first (a kind whose markers include another's goes higher).
        parts: ``parts(folder) -> [sub-folders]`` whose own reports this one links to (a study's
            sweeps, runs and optimisation); ``write_tree`` writes them first. None: no parts.
    """

    name: str
    title: str
    detect: Callable[[Path], bool]
    context: Callable[[Path], dict]
    template: str
    priority: int = 0
    parts: Callable[[Path], list[Path]] | None = None


_KINDS: dict[str, ReportKind] | None = None


def registered_kinds() -> tuple[ReportKind, ...]:
    """Every registered kind, highest detection priority first."""
    global _KINDS
    if _KINDS is None:
        package = importlib.import_module("ridesim.report.kinds")

        found: dict[str, ReportKind] = {}
        for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name):
            module = importlib.import_module(f"{package.__name__}.{info.name}")
            kind = getattr(module, "KIND", None)
            if not isinstance(kind, ReportKind):
                raise RuntimeError(f"{module.__name__}: a report-kind module must define KIND = ReportKind(...)")
            if kind.name in found:
                raise RuntimeError(f"{module.__name__}: report kind {kind.name!r} is defined twice")
            found[kind.name] = kind
        _KINDS = found
    return tuple(sorted(_KINDS.values(), key=lambda k: (-k.priority, k.name)))


def kind_named(name: str) -> ReportKind:
    """The kind of this name (InputError listing the known ones otherwise)."""
    for kind in registered_kinds():
        if kind.name == name:
            return kind
    raise InputError(f"report kind {name!r}: unknown (known: {', '.join(k.name for k in registered_kinds())})")


def detect(folder: Path) -> ReportKind:
    """The kind of a result folder; InputError when it is not a folder or no kind recognises it."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder (expected a ridesim run, sweep or optimisation folder)")
    for kind in registered_kinds():
        if kind.detect(folder):
            return kind
    names = ", ".join(k.name for k in registered_kinds())
    raise InputError(f"{folder}: not a ridesim result folder (none of the files that mark a folder of the kinds "
                     f"{names})")
