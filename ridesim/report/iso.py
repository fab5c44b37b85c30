"""The ISO 2631-1:1997 reading of a run's measuring points, as a report shows it.

From the summary's ``iso2631`` block; a summary written before that block existed (a reused
run of an older sweep) gets it computed from its point metrics and the record length of its
signals.parquet, the same way ``ridesim.summary.build_summary`` does.
"""

from __future__ import annotations

from pathlib import Path

from ridesim.comfort import COMFORT_BANDS
from ridesim.errors import InputError
from ridesim.io.readers import read_signals
from ridesim.names import POINTS
from ridesim.summary import iso2631_points

POINT_LABELS = {
    "front_floor": "front floor (driver row)",
    "front_seat_rail": "front seat rail (driver row)",
    "rear_floor": "rear floor (rear row)",
    "rear_seat_rail": "rear seat rail (rear row)",
}
CRITERIA = {"crest_factor": "crest factor > 9", "mtvv_ratio": "MTVV/a_w > 1.5",
            "vdv_ratio": "VDV/(a_w T^1/4) > 1.75"}

_BAND_INDEX = {label: i for i, (_, _, label) in enumerate(COMFORT_BANDS)}


def readings(summary: dict, folder: Path) -> dict[str, dict] | None:
    """Per measuring point the ISO 2631-1 reading of a run (None for a failed run)."""
    if not summary.get("ok") or not summary.get("points"):
        return None
    block = summary.get("iso2631")
    if block is None:
        fs = summary["sim"].get("output_rate_hz")
        if not fs:
            raise InputError(f"{Path(folder) / 'summary.json'}: sim.output_rate_hz missing (needed for the "
                             "ISO 2631-1 duration T)")
        time = read_signals(Path(folder) / "signals.parquet", ["time_s"])["time_s"]
        block = iso2631_points(summary["points"], len(time) / fs)
    return block


def rows(summary: dict, folder: Path) -> list[dict]:
    """Table rows of the reading: ``{"point", "label", **reading, "criteria"}`` in POINTS order,
    ``criteria`` the exceeded criteria of clause 6.3 in words, ``severity`` the index (0-5) of
    the highest Annex C band the value falls in; [] for a failed run."""
    block = readings(summary, folder)
    if block is None:
        return []
    out = []
    for point in [p for p in POINTS if p in block] + [p for p in block if p not in POINTS]:
        r = block[point]
        out.append({"point": point, "label": POINT_LABELS.get(point, point.replace("_", " ")), **r,
                    "criteria": ", ".join(CRITERIA.get(c, c) for c in r.get("exceeded", [])) or "none",
                    "severity": max((_BAND_INDEX.get(label, 0) for label in r.get("comfort_labels", [])), default=0)})
    return out
