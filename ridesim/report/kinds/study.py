"""Report kind ``study``: a ``ridesim study`` folder (paper_comparison.json, the speed sweep, the
one-at-a-time factor sweeps, the tyre-model runs, the paper's optimum, the optimisation).

The page puts the paper's printed values beside ridesim's, marks each of the paper's
conclusions reproduced or not (with the mechanism where not), shows the paper's figures as
ridesim draws them, and links each part's own report.
"""

from __future__ import annotations

from pathlib import Path

from ridesim.io.readers import read_json, read_summary
from ridesim.names import OBJECTIVE_NAMES, OBJECTIVES
from ridesim.report.command import read_command
from ridesim.report.figures import figures
from ridesim.report.inputs import summaries_inputs
from ridesim.report.kind import ReportKind
from ridesim.report.kinds import run as run_kind
from ridesim.study.run import RESULT_FILE, SPEEDS, VARIANT_FOLDER

PAPER_FIGURES = [  # (the paper's figures, folder, plot files, caption)
    ("Figs 4-5", "speeds", ("overlay_floor.png", "overlay_seat_rail.png"),
     "Wk-weighted floor and seat-rail accelerations at 30-60 km/h, time and PSD"),
    ("Figs 6-7", "speeds", ("overlay_wheels.png",), "Tyre load and suspension deflection at 30-60 km/h"),
    ("Objectives", "speeds", ("objectives.png",), "The study's objectives f1..f12 against speed"),
    ("Figs 8-9", ".", ("factors_rear_seat_rail.png",), "Rear seat rail: springs and dampers x0.5, x1, x2"),
    ("Fig 10", ".", ("running_rms_30kmh.png",), "Local and global running RMS at 30 km/h"),
    ("Figs 11-12", "optimisation", ("pareto_pairs.png",), "Pareto pairs of the optimisation"),
    ("Optimisation", "optimisation", ("parallel_coordinates.png", "convergence.png"),
     "Pareto set against the baseline, and convergence"),
]
OBJECTIVE_TEXT = {o.name: f"{o.description} ({o.unit})" for o in OBJECTIVES}


def _speed_folder(folder: Path, speed: float) -> Path:
    return folder / "speeds" / f"v{speed:05.1f}kmh"


def detect(folder: Path) -> bool:
    """A study folder holds paper_comparison.json, or (having lost it) its speeds/, factors/ and
    optimisation/ parts."""
    folder = Path(folder)
    return (folder / RESULT_FILE).is_file() or all((folder / d).is_dir() for d in ("speeds", "factors", "optimisation"))


def parts(folder: Path) -> list[Path]:
    """The study's result folders with reports of their own, in the order the page lists them."""
    folder = Path(folder)
    found = [folder / "speeds"]
    for group in ("factors", "tyre_models"):
        if (folder / group).is_dir():
            found += sorted(p for p in (folder / group).iterdir() if p.is_dir())
    found += [folder / "paper_optimum", folder / "optimisation", folder / VARIANT_FOLDER]
    return [p for p in found if p.is_dir()]


def _figures(folder: Path) -> list[dict]:
    out = []
    for label, sub, names, caption in PAPER_FIGURES:
        found = [f for f in figures(folder, folder / sub / "plots") if f["name"] in names]
        for f in found:
            f["caption"] = f"{label}: {caption}"
        out += found
    return out


def context(folder: Path) -> dict:
    """Everything the study page shows; paper_comparison.json and the 30-60 km/h runs' summaries
    must be there (InputError names the first missing one)."""
    folder = Path(folder)
    record = read_json(folder / RESULT_FILE, f"ridesim {RESULT_FILE}",
                       ("conclusions", "table3", "parameters", "objectives_by_speed"))
    speed_runs = [(f"{v:g} km/h", _speed_folder(folder, v)) for v in SPEEDS]
    summaries = [(label, sub, read_summary(sub / "summary.json")) for label, sub in speed_runs]
    iso_rows = []
    for label, sub, summary in summaries:
        section = run_kind.run_section(sub, summary, folder)
        iso_rows += [{**row, "run": label, "speed_kmh": summary["speed_kmh"]} for row in section["iso"]]
    links = [{"name": p.relative_to(folder).as_posix(), "href": f"{p.relative_to(folder).as_posix()}/report.html",
              "exists": (p / "report.html").is_file()} for p in parts(folder)]
    verdicts = [c["reproduced"] for c in record["conclusions"]]
    return {
        "title": f"Study: Gao & Han (2023) reproduced with {record.get('vehicle', '?')}, "
                 f"tyre model {record.get('tyre_model', '?')}",
        "record": record,
        "reproduced": sum(verdicts),
        "conclusion_count": len(verdicts),
        "inputs": summaries_inputs([(label, s) for label, _, s in summaries], read_command(folder)),
        "iso_rows": iso_rows,
        "objective_names": list(OBJECTIVE_NAMES),
        "objective_text": OBJECTIVE_TEXT,
        "figures": _figures(folder),
        "links": links,
    }


# above the sweep (10) and optimisation (20) kinds: a study folder holds run folders and an optimisation
KIND = ReportKind("study", "Study", detect, context, "study.html.j2", priority=30, parts=parts)
