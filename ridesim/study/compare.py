"""The study's conclusions checked on ridesim's numbers, and Table 3 side by side.

Pure functions over summaries (summary.json) and the optimiser's best.json, so the checks
are testable without simulating. A conclusion is "reproduced" when it holds in every
comparison it makes; the count of comparisons that hold is always given beside it.
"""

from __future__ import annotations

from ridesim.study.paper import (
    CONCLUSIONS,
    G0,
    TABLE3_PARAMETERS,
    TABLE3_PRINTED,
    TABLE3_READING,
    UNIT_NOTES,
)

COMFORT = [f"f{i}" for i in range(1, 9)]
LOCAL_GLOBAL = [("f1", "f3"), ("f2", "f4"), ("f5", "f7"), ("f6", "f8")]  # (local, global) per point
REAR_FRONT = [("f2", "f1"), ("f4", "f3"), ("f6", "f5"), ("f8", "f7")]  # (rear, front) per quantity


def _verdict(key: str, holds: list[bool], numbers: str, mechanism: str | None) -> dict:
    ok = bool(holds) and all(holds)
    return {"key": key, "statement": CONCLUSIONS[key], "reproduced": ok, "holds": int(sum(holds)),
            "of": len(holds), "numbers": numbers, "mechanism": None if ok else mechanism}


def _fmt(values: list[float]) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def speed_trend(by_speed: dict[float, dict], mechanism: str | None = None) -> dict:
    """f1..f8 grow from each test speed to the next (30 -> 60 km/h)."""
    speeds = sorted(by_speed)
    holds, parts = [], []
    for o in COMFORT:
        values = [by_speed[v][o] for v in speeds]
        holds += [b > a for a, b in zip(values, values[1:])]
        parts.append(f"{o} {_fmt(values)}")
    text = f"m/s2 at {', '.join(f'{v:g}' for v in speeds)} km/h: " + "; ".join(parts)
    return _verdict("speed", holds, text, mechanism)


def local_vs_global(objectives: dict, mechanism: str | None = None) -> dict:
    """DeltaRmsLocal > DeltaRmsGlobal at every point (30 km/h)."""
    holds = [objectives[a] > objectives[b] for a, b in LOCAL_GLOBAL]
    text = "; ".join(f"{a} {objectives[a]:.3g} vs {b} {objectives[b]:.3g}" for a, b in LOCAL_GLOBAL)
    return _verdict("local_global", holds, text + " m/s2", mechanism)


def rear_vs_front(objectives: dict, mechanism: str | None = None) -> dict:
    """Rear-row values above front-row values, floor and seat rail, local and global (30 km/h)."""
    holds = [objectives[a] > objectives[b] for a, b in REAR_FRONT]
    text = "; ".join(f"{a} {objectives[a]:.3g} vs {b} {objectives[b]:.3g}" for a, b in REAR_FRONT)
    return _verdict("rear_front", holds, text + " m/s2", mechanism)


def _changes(base: dict, other: dict) -> dict[str, float]:
    return {o: 100.0 * (other[o] / base[o] - 1.0) for o in COMFORT}


def factor_effect(key: str, base: dict, factors: dict[str, dict[float, dict]], names: list[str],
                  up_raises: bool, check_down: bool, mechanism: str | None = None) -> dict:
    """Each named variable at x2 raises (``up_raises``) or lowers f1..f8 against the baseline;
    with ``check_down``, x0.5 does the opposite."""
    holds, parts = [], []
    for name in names:
        up = _changes(base, factors[name][2.0])
        holds += [(c > 0) == up_raises for c in up.values()]
        text = f"{name} x2: " + ", ".join(f"{o} {c:+.1f} %" for o, c in up.items())
        if check_down:
            down = _changes(base, factors[name][0.5])
            holds += [(c < 0) == up_raises for c in down.values()]
            text += f"; {name} x0.5: " + ", ".join(f"{o} {c:+.1f} %" for o, c in down.items())
        parts.append(text)
    return _verdict(key, holds, " | ".join(parts), mechanism)


def optimum_checks(best: dict | None, mechanisms: dict[str, str] | None = None) -> list[dict]:
    """The optimum's comfort changes (-4..-16 %), tyre-load changes (+6..+9 %) and the signs of
    its parameter changes (all four lowered), from best.json."""
    mechanisms = mechanisms or {}
    if not best or not best.get("best"):
        return [_verdict(k, [], "no feasible optimum found", mechanisms.get(k))
                for k in ("optimum_comfort", "optimum_loads", "optimum_parameters")]
    change = best["best"]["change_percent"]
    comfort = [change[o] for o in COMFORT if o in change]
    loads = [change[o] for o in ("f9", "f10") if o in change]
    factors = best["best"]["factors"]
    params = {name: 100.0 * (factors[name] - 1.0) for name, *_ in TABLE3_PARAMETERS if name in factors}
    return [
        _verdict("optimum_comfort", [-16.0 <= c <= -4.0 for c in comfort],
                 ", ".join(f"{o} {change[o]:+.1f} %" for o in COMFORT if o in change),
                 mechanisms.get("optimum_comfort")),
        _verdict("optimum_loads", [6.0 <= c <= 9.0 for c in loads],
                 ", ".join(f"{o} {change[o]:+.1f} %" for o in ("f9", "f10") if o in change),
                 mechanisms.get("optimum_loads")),
        _verdict("optimum_parameters", [c < 0 for c in params.values()],
                 ", ".join(f"{n} {c:+.1f} %" for n, c in params.items()), mechanisms.get("optimum_parameters")),
    ]


def _kind(o: str) -> str:
    return "comfort" if o in COMFORT else "load" if o in ("f9", "f10") else "deflection"


def table3(baseline: dict, best: dict | None, static_load_n: dict[str, float] | None = None,
           band: dict | None = None) -> list[dict]:
    """Table 3 in the paper's printed order with ridesim's values beside it, in the paper's
    units where they are meaningful, and the ratio ridesim / paper.

    ``baseline``/``best``: objectives f1..f12 (SI); ``static_load_n``: static corner load per
    axle, for the RMS dynamic load in kN (f9/f10 x static load) shown beside the ratio;
    ``band``: the tyre's uncertainty (ridesim.experiments.tyre_uncertainty.objective_band), shown per row as
    the lowest and highest change (%) it allows.
    """
    rows = []
    for (label, p_before, p_after, p_change), o in zip(TABLE3_PRINTED, TABLE3_READING):
        kind = _kind(o)
        ours_before = baseline.get(o)
        ours_after = best.get(o) if best else None
        scale = 1.0 / G0 if kind == "comfort" else 1.0
        row = {"printed_label": label, "objective": o, "kind": kind, "unit_note": UNIT_NOTES[kind],
               "paper_before": p_before, "paper_after": p_after, "paper_change_percent": p_change,
               "ours_before": None if ours_before is None else ours_before * scale,
               "ours_after": None if ours_after is None else ours_after * scale,
               "ours_change_percent": None if not (ours_before and ours_after) else
               100.0 * (ours_after / ours_before - 1.0),
               "band_percent": None if band is None else [100.0 * (band["low"][o] - 1.0),
                                                          100.0 * (band["high"][o] - 1.0)]}
        if kind == "deflection":
            row["ours_unit"] = "m (shown as mm)"
            row["ratio_before"] = row["ratio_after"] = None
        else:
            row["ours_unit"] = "g" if kind == "comfort" else "ratio"
            row["ratio_before"] = None if row["ours_before"] is None else row["ours_before"] / p_before
            row["ratio_after"] = None if row["ours_after"] is None else row["ours_after"] / p_after
        if kind == "load":
            axle = "front" if o == "f9" else "rear"
            for when in ("before", "after"):
                if static_load_n and row[f"ours_{when}"] is not None:
                    row[f"ours_{when}_kn"] = row[f"ours_{when}"] * static_load_n[axle] / 1000.0
        rows.append(row)
    return rows


def parameter_table(best: dict | None, preset_values: dict[str, float]) -> list[dict]:
    """Table 3's parameter rows beside ridesim's optimum (rates on the preset's values)."""
    rows = []
    factors = (best or {}).get("best", {}) or {}
    factors = factors.get("factors", {})
    for name, before, after, change, unit in TABLE3_PARAMETERS:
        ours = preset_values[name]
        f = factors.get(name)
        rows.append({"variable": name, "unit": unit, "paper_before": before, "paper_after": after,
                     "paper_change_percent": change, "ours_before": ours,
                     "ours_after": None if f is None else ours * f,
                     "ours_change_percent": None if f is None else 100.0 * (f - 1.0)})
    return rows
