"""Report kind ``dyno``: a virtual dyno folder (dyno.json, the CSV tables, plots/)."""

from __future__ import annotations

from pathlib import Path

from ridesim.io.readers import read_json
from ridesim.report.figures import figures
from ridesim.report.kind import ReportKind

MARKERS = ("dyno.json",)
CAPTIONS = {
    "front_damper.png": "Front damper: force at peak velocity of each sinusoid (dyno) against its input, and "
                        "the force-displacement loops",
    "rear_damper.png": "Rear damper: force-velocity against its input, and the loops",
    "front_spring_stops.png": "Front spring (force against compression) and stops (force at the wheel against "
                              "wheel travel), dyno against input",
    "rear_spring_stops.png": "Rear spring and stops, dyno against input",
}
PLOT_ORDER = tuple(CAPTIONS)


def detect(folder: Path) -> bool:
    """A dyno folder holds dyno.json."""
    return any((Path(folder) / name).is_file() for name in MARKERS)


def _rows(element: dict, unit: str) -> list[dict]:
    return [{"x": x, "input": i, "dyno": d, "error": e, "unit": unit}
            for x, i, d, e in zip(element["x"], element["input_n"], element["dyno_n"], element["error"])]


def context(folder: Path) -> dict:
    """Per axle and element the input against the dyno at the input's points, and the figures."""
    folder = Path(folder)
    result = read_json(folder / "dyno.json", "dyno result", ("vehicle", "axles", "tolerance", "all_within_tolerance"))
    axles = []
    for name, a in result["axles"].items():
        elements = [{"title": f"damper ({a['damper']['kind']}), bump", "x_label": "velocity (m/s)",
                     "rows": _rows(a["damper"]["bump"], "m/s"), "max_error": a["damper"]["bump"]["max_error"]},
                    {"title": f"damper ({a['damper']['kind']}), rebound", "x_label": "velocity (m/s)",
                     "rows": _rows(a["damper"]["rebound"], "m/s"), "max_error": a["damper"]["rebound"]["max_error"]},
                    {"title": f"spring ({a['spring']['kind']})", "x_label": "compression (m)",
                     "rows": _rows(a["spring"], "m"), "max_error": a["spring"]["max_error"]}]
        for key, stop in {**a["stops"], **a["compliances"]}.items():
            label = "wheel travel (m)" if key in ("jounce_bumper", "rebound_stop") else "deflection (m)"
            elements.append({"title": key.replace("_", " "), "x_label": label, "rows": _rows(stop, "m"),
                             "max_error": stop["max_error"]})
            if "path" in stop:  # the stop in the car, along its linkage's own path
                elements.append({"title": f"{key.replace('_', ' ')}, in the car along its path", "x_label": label,
                                 "rows": _rows(stop["path"], "m"), "max_error": stop["path"]["max_error"]})
        axles.append({"name": name, "suspension": a["suspension"], "corner": a["corner"], "elements": elements})
    return {"title": f"Dyno: {result['vehicle']}", "result": result, "axles": axles,
            "figures": figures(folder, folder / "plots", CAPTIONS, PLOT_ORDER)}


KIND = ReportKind("dyno", "Dyno", detect, context, "dyno.html.j2", priority=0)
