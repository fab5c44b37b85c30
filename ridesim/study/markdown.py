"""report.md of a study folder: the paper's values beside ridesim's, and the conclusions.

Written from paper_comparison.json alone, so it can be rebuilt without simulating.
"""

from __future__ import annotations

from pathlib import Path

from ridesim.io.atomic import write_text_atomic
from ridesim.names import OBJECTIVE_NAMES, OBJECTIVE_UNITS


def _n(value, fmt: str = ".3g") -> str:
    return "-" if value is None else format(value, fmt)


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def conclusions_table(record: dict) -> str:
    """The paper's conclusions, reproduced or not, with ridesim's numbers."""
    rows = []
    for c in record["conclusions"]:
        verdict = "reproduced" if c["reproduced"] else "not reproduced"
        note = c["numbers"] + (f" -- *{c['mechanism']}*" if c["mechanism"] else "")
        rows.append([c["statement"], f"**{verdict}** ({c['holds']} of {c['of']} hold)", note])
    return _table(["the paper's conclusion", "ridesim", "numbers (and mechanism where it differs)"], rows)


def variant_table(record: dict) -> str:
    """The conclusions of this study's vehicle and of the variant's, side by side."""
    v = record["variant"]

    def cell(c: dict) -> str:
        return f"{'reproduced' if c['reproduced'] else 'not reproduced'} ({c['holds']} of {c['of']})"

    def factors(best: dict | None) -> str:
        return ", ".join(f"{k} x{x:.2f}" for k, x in (best or {}).items()) or "-"

    rows = [[c["statement"], cell(c["this"]), cell(c["variant"])] for c in v["conclusions"]]
    rows.append(["the optimum's factors", factors(record["optimisation"]["best_factors"]), factors(v["best_factors"])])
    return _table(["the paper's conclusion", f"`{record['vehicle']}`", f"`{v['vehicle']}` ({v['folder']}/)"], rows)


def table3_table(record: dict) -> str:
    """Table 3 in its printed order, ridesim beside it in the paper's units, and the ratios."""
    rows = []
    for i, r in enumerate(record["table3"], 1):
        if r["kind"] == "deflection":
            ours = f"{_n(r['ours_before'] and 1000 * r['ours_before'], '.2f')} -> " \
                   f"{_n(r['ours_after'] and 1000 * r['ours_after'], '.2f')} mm"
        else:
            ours = f"{_n(r['ours_before'])} -> {_n(r['ours_after'])} {r['ours_unit']}"
            if r["kind"] == "load" and "ours_before_kn" in r:
                ours += f" ({_n(r['ours_before_kn'])} -> {_n(r.get('ours_after_kn'))} kN)"
        band = r.get("band_percent")
        rows.append([str(i), r["printed_label"], r["objective"],
                     f"{r['paper_before']:g} -> {r['paper_after']:g} ({r['paper_change_percent']:+.2f} %)",
                     f"{ours} ({_n(r['ours_change_percent'], '+.2f')} %)",
                     "not computed (--quick)" if band is None else f"{band[0]:+.1f} / {band[1]:+.1f} %",
                     f"{_n(r['ratio_before'], '.2f')} / {_n(r['ratio_after'], '.2f')}"])
    return _table(["printed row", "printed label", "read as", "paper before -> after", "ridesim before -> after",
                   "tyre uncertainty", "ratio ridesim/paper (before / after)"], rows)


def parameter_rows(record: dict) -> str:
    """Table 3's parameters beside ridesim's optimum."""
    rows = [[p["variable"], p["unit"], f"{p['paper_before']:.4g} -> {p['paper_after']:.4g} "
             f"({p['paper_change_percent']:+.2f} %)",
             f"{p['ours_before']:.4g} -> {_n(p['ours_after'], '.4g')} ({_n(p['ours_change_percent'], '+.2f')} %)"]
            for p in record["parameters"]]
    return _table(["parameter", "unit", "paper before -> after", "ridesim before -> after"], rows)


def _objective_rows(columns: dict[str, dict]) -> str:
    header = ["objective", "unit", *columns]
    rows = [[o, OBJECTIVE_UNITS[o], *(_n(col.get(o), ".4g") for col in columns.values())] for o in OBJECTIVE_NAMES]
    return _table(header, rows)


def write_markdown(folder: Path, record: dict) -> Path:
    """report.md of the study folder."""
    opt = record["optimisation"]
    parts = [
        "# ridesim study: Gao & Han (2023) reproduced",
        "",
        f"Vehicle `{record['vehicle']}`, tyre model `{record['tyre_model']}`, bump course (60 mm trapezoid on a "
        f"class-A road), optimisation NSGA-II {opt['population']} x {opt['generations']} (seed {opt['seed']})"
        + (" -- **quick** scale, not the paper's" if record["quick"] else "") + ".",
        "",
        f"Command: `{record.get('command') or 'not recorded'}`",
        "",
        "No parameter of ridesim was chosen by comparing with the paper's values: the comparison is a result.",
        "",
        "## The paper's conclusions",
        "",
        conclusions_table(record),
        "",
        *([f"## The variant `{record['variant']['vehicle']}` beside it", "", variant_table(record), ""]
          if record.get("variant") else []),
        "## Table 3 side by side",
        "",
        record["table3_reading"],
        "",
        "Printed order of the rows: " + ", ".join(f"{i}. {label}" for i, label in
                                                enumerate(record["table3_printed_order"], 1)) + ".",
        "",
        table3_table(record),
        "",
        "Units: " + "; ".join(f"{k}: {v}" for k, v in {r["kind"]: r["unit_note"] for r in record["table3"]}.items())
        + ".",
        "",
        parameter_rows(record),
        "",
        "## Objectives by speed (Figs 4-7: speeds/report.html)",
        "",
        _objective_rows({f"{v} km/h": o for v, o in record["objectives_by_speed"].items()}),
        "",
        "## One at a time at 30 km/h (Figs 8-9: plots/factors_rear_seat_rail.png)",
        "",
        _objective_rows({f"{n} x{f}": o for n, fs in record["factors"].items() for f, o in fs.items()
                         if f != "1"}),
        "",
        "## Tyre models at 30 km/h",
        "",
        _objective_rows(record["tyre_models"]),
        "",
        "## The paper's optimum factors on ridesim's car",
        "",
        ", ".join(f"{k} x{v:.3f}" for k, v in record["paper_optimum"]["factors"].items()) + ": "
        + ", ".join(f"{o} {c:+.1f} %" for o, c in record["paper_optimum"]["change_percent"].items()),
        "",
    ]
    path = Path(folder) / "report.md"
    write_text_atomic(path, "\n".join(parts))
    return path
