"""Making reports: detect a folder's kind, build its context, render, write report.html.

``write_report`` reads and renders everything before it writes, so a folder that lacks a file
raises InputError (naming it) and keeps its old report.html. ``write_reports`` and
``sub_reports`` do the same for many folders and collect each folder's error instead of
stopping, so a folder holding several results (a study) renders what it can.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path

from ridesim.errors import InputError
from ridesim.io.atomic import write_text_atomic
from ridesim.report.registry import ReportKind, detect, kind_named
from ridesim.report.render import render
from ridesim.version import __version__

REPORT_FILE = "report.html"


def _kind(folder: Path, kind: str | ReportKind | None) -> ReportKind:
    if kind is None:
        return detect(folder)
    return kind if isinstance(kind, ReportKind) else kind_named(kind)


def build_context(folder: Path, kind: str | ReportKind | None = None) -> dict:
    """The template context of a folder's report: the kind's own context plus ``kind``,
    ``kind_title``, ``folder`` (its name), ``folder_path``, ``generated`` (UTC) and
    ``ridesim_version`` (of the renderer). InputError names a missing or bad file."""
    folder = Path(folder)
    k = _kind(folder, kind)
    context = k.context(folder)
    context.update(kind=k.name, kind_title=k.title, folder=folder.resolve().name, folder_path=str(folder.resolve()),
                   generated=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                   ridesim_version=__version__)
    return context


def render_report(folder: Path, kind: str | ReportKind | None = None) -> str:
    """The HTML of a folder's report (nothing written)."""
    folder = Path(folder)
    k = _kind(folder, kind)
    return render(k.template, build_context(folder, k))


def write_report(folder: Path, kind: str | ReportKind | None = None) -> Path:
    """Write ``folder/report.html`` (figures referenced from the folder's plots/); returns its path.

    ``kind`` (a name or a ReportKind) skips detection. Raises InputError, before anything is
    written, when the folder is not a result folder or lacks a file its report needs.
    """
    folder = Path(folder)
    html = render_report(folder, kind)
    path = folder / REPORT_FILE
    write_text_atomic(path, html)
    return path


@dataclass(frozen=True)
class ReportOutcome:
    """What became of one folder's report: ``path`` written, or ``error`` (the InputError's text)."""

    folder: Path
    path: Path | None
    error: str | None

    @property
    def ok(self) -> bool:
        """True when the report was written."""
        return self.error is None


def write_reports(folders: list[Path]) -> list[ReportOutcome]:
    """``write_report`` for each folder; a folder's InputError is collected, the others go on."""
    out = []
    for folder in folders:
        try:
            out.append(ReportOutcome(Path(folder), write_report(folder), None))
        except InputError as exc:
            out.append(ReportOutcome(Path(folder), None, str(exc)))
    return out


@dataclass(frozen=True)
class SubReport:
    """A folder's report context for embedding in another report (``context`` None on ``error``)."""

    folder: Path
    kind: str | None
    context: dict | None
    error: str | None


def sub_reports(folders: list[Path]) -> list[SubReport]:
    """The contexts of several folders (a study's sweep and optimisation folders, say); a folder's
    InputError is collected in its entry and the others still build."""
    out = []
    for folder in folders:
        folder = Path(folder)
        try:
            k = detect(folder)
            out.append(SubReport(folder, k.name, build_context(folder, k), None))
        except InputError as exc:
            out.append(SubReport(folder, None, None, str(exc)))
    return out


def write_tree(folder: Path) -> list[ReportOutcome]:
    """The report of a folder and, first, of each of its parts (a study's sweeps, runs and
    optimisation): every report that can be written is; each failure is in its outcome."""
    folder = Path(folder)
    kind = detect(folder)  # not a result folder at all: InputError
    outcomes = write_reports(kind.parts(folder)) if kind.parts else []
    try:
        outcomes.append(ReportOutcome(folder, write_report(folder, kind), None))
    except InputError as exc:
        outcomes.append(ReportOutcome(folder, None, str(exc)))
    return outcomes
