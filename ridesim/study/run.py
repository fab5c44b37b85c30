"""``ridesim study``: what the paper did, in one command, beside the paper's printed values.

Runs, into one folder:
- ``speeds/``: the bump course at 30, 40, 50 and 60 km/h (the paper's Figs 4-7);
- ``factors/<variable>/``: each spring and damper x0.5, x1, x2 at 30 km/h, one at a time
  (Figs 8-9 are the rear seat rail);
- ``tyre_models/``: the 30 km/h run with every road-following tyre model (the modelling
  choice that moves the bump numbers most, issue 12);
- ``paper_optimum/``: the paper's optimum factors applied to ridesim's car;
- ``optimisation/``: NSGA-II at the paper's scale, 100 x 50 (``quick``: 20 x 5), with the
  Pareto pairs of Figs 11-12 and Table 3;
then ``paper_comparison.json`` (every comparison and conclusion), ``plots/`` (Figs 8-10), ``report.md``
and ``report.html``. With a variant vehicle, ``variant/`` holds the same study of that car, and the
conclusions are set side by side (``variant`` in paper_comparison.json, a table in the reports).
All runs go through one process pool; a re-run reuses finished runs and
resumes the optimisation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ridesim.errors import InputError
from ridesim.io.atomic import folder_lock, write_json_atomic
from ridesim.io.manifest import write_manifest
from ridesim.io.readers import read_json, read_signals
from ridesim.names import STUDY_VARIABLES, susp_defl
from ridesim.optimize import OptimisationSpec, Settings, run_optimization
from ridesim.params import Vehicle, apply_scale, validate
from ridesim.runs import RunJob
from ridesim.sim.config import SimConfig
from ridesim.study import compare, paper
from ridesim.study.markdown import write_markdown
from ridesim.sweep import run_jobs, speed_jobs, vary_jobs, write_sweep
from ridesim.tyre import DEFAULT, resolved
from roads.spec import RoadSpec

SPEEDS = (30.0, 40.0, 50.0, 60.0)
FACTORS = (0.5, 1.0, 2.0)
# road-following: the contact sphere is a reference only
TYRE_MODELS = ("point", "envelope", "cam", "ring", "rig", "ringmap1", "ringmap")
RESULT_FILE = "paper_comparison.json"  # the optimiser's own study.json is its problem record
SCALE = {False: (100, 50), True: (20, 5)}  # (population, generations): the paper's scale, and --quick
VARIANT_FOLDER = "variant"


@dataclass(frozen=True)
class StudyOptions:
    """How the study runs: the tyre model, the optimiser's scale, parallel processes."""

    tyre_model: str = DEFAULT
    quick: bool = False
    jobs: int | None = None
    seed: int = 1
    units: str = "g"  # the paper's unit in the plots

    def check(self) -> StudyOptions:
        """Validate (InputError names the option)."""
        SimConfig(tyre_model=self.tyre_model).validate()
        if self.jobs is not None and not (1 <= self.jobs <= 256):
            raise InputError(f"--jobs = {self.jobs}: allowed range [1, 256]")
        return self


def _jobs(vehicle: Vehicle, cfg: SimConfig, out: Path) -> dict[str, list[RunJob]]:
    road = RoadSpec()
    groups = {"speeds": speed_jobs(vehicle, road, cfg, list(SPEEDS), out / "speeds")}
    for name in STUDY_VARIABLES:
        groups[f"factors/{name}"] = vary_jobs(vehicle, road, cfg, name, list(FACTORS), out / "factors" / name)
    groups["tyre_models"] = [RunJob(vehicle, road, replace(cfg, tyre_model=m), str(out / "tyre_models" / m), m)
                             for m in TYRE_MODELS]
    optimum = validate(apply_scale(vehicle.model_dump(mode="json"), paper.paper_optimum_factors()),
                       source="the paper's optimum factors")
    groups["paper_optimum"] = [RunJob(optimum, road, cfg, str(out / "paper_optimum"), "paper optimum")]
    return groups


def _wheel_hop_hz(vehicle: Vehicle) -> float:
    from ridesim.linear import report
    from ridesim.model.build import build_car

    _, lin = report(build_car(vehicle), "A", 30.0)
    return float(dict(zip(lin["mode_names"], lin["natural_frequencies_hz"]))["front_axle_hop"])


def _pulse_ms(folder: Path) -> float:
    """How long the front-left tyre's road input stays 5 mm above the road before the bump."""
    sig = read_signals(folder / "signals.parquet")
    z = sig["fl_road_z_m"]
    above = np.flatnonzero(z - np.median(z[: max(len(z) // 5, 1)]) > 0.005)
    if above.size == 0:
        return float("nan")
    dt = float(sig["time_s"][1] - sig["time_s"][0])
    first_pass = above[np.concatenate([[True], np.diff(above) == 1]).cumprod().astype(bool)]
    return 1000.0 * dt * first_pass.size


def _peak_rate(folder: Path, corner: str) -> tuple[float, float]:
    """Peak suspension closing speed (m/s) and peak deflection (m) at a corner."""
    sig = read_signals(folder / "signals.parquet")
    x = sig[susp_defl(corner)]
    v = np.gradient(x, sig["time_s"])
    return float(np.max(np.abs(v))), float(np.max(np.abs(x)))


def _mechanisms(vehicle: Vehicle, out: Path, by_speed: dict, tyre_rows: dict, tyre_model: str) -> dict[str, str]:
    """One sentence per conclusion naming the mechanism where ridesim may disagree, from
    quantities measured in this study (not from the paper's numbers)."""
    hop = _wheel_hop_hz(vehicle)
    pulses = {v: _pulse_ms(out / "speeds" / f"v{v:05.1f}kmh") for v in SPEEDS}
    rate_f, defl_f = _peak_rate(out / "speeds" / "v030.0kmh", "fl")
    c_front = vehicle.axle("front").damper_n_s_per_m
    k_front = vehicle.axle("front").spring_rate_n_per_m
    table = vehicle.axle("front").table_damper  # a force-velocity table: its bump force at that speed
    f_damper = float(table.force_n(rate_f, c_front)) if table is not None else c_front * rate_f
    source = (f", from its table; a linear damper of coefficient {c_front:.0f} N s/m would give "
              f"{c_front * rate_f:.0f} N") if table is not None else ""
    f1 = {m: row["f1"] for m, row in tyre_rows.items()}
    lo, hi = min(f1, key=f1.get), max(f1, key=f1.get)
    return {
        "speed": (f"With the {tyre_model} tyre the 60 mm bump reaches the wheel as a pulse above 5 mm for "
                  + ", ".join(f"{pulses[v]:.0f} ms at {v:g} km/h" for v in SPEEDS)
                  + f", shorter than the front wheel-hop period ({1000 / hop:.0f} ms, {hop:.1f} Hz in the 7-DOF "
                  "model): "
                  "the wheel takes an impulse whose size falls as the pass gets shorter, so faster passes excite "
                  "the body less, and the study's windows shrink as 1/speed as well."),
        "spring": ("On a pulse this short the response is an impulse response of the body and wheel-hop modes "
                   "together; the spring does not detune a resonance monotonically here (see the numbers)."),
        "damper": (f"On the bump the front suspension closes at up to {rate_f:.2f} m/s while deflecting "
                   f"{1000 * defl_f:.0f} mm: the damper's force (about {f_damper:.0f} N{source}) is "
                   f"{f_damper / (k_front * defl_f):.1f} times the spring's ({k_front * defl_f:.0f} N, both "
                   "taken at the wheel without installation ratios), and doubling it sends more of the "
                   "impulse into the body; damping lowers responses near the body resonance on long waves, not "
                   "on a short obstacle."),
        "optimum_comfort": ("ridesim's optimum follows from ridesim's objectives, whose response to the dampers "
                            "differs from the paper's (see the damper conclusion); the compromise is picked with "
                            "equal pseudo-weights on f1..f12, the paper does not say how it picked its own."),
        "optimum_loads": ("The tyre-load change follows the dampers: softer dampers let the wheel's load vary "
                          "more; ridesim's f9/f10 are relative dynamic loads (eq 25)."),
        "optimum_parameters": ("The parameter changes follow from the objectives' response to each variable in "
                               "ridesim's car (the factor runs above)."),
        "level": (f"The tyre model sets the input the wheel sees: at 30 km/h f1 is {f1[lo]:.2f} m/s2 with the "
                  f"{lo} model and {f1[hi]:.2f} m/s2 with the {hi} model; the paper does not say how its "
                  "commercial tool's tyre met the bump."),
    }


def _summaries(groups: dict[str, list[RunJob]], summaries: list[dict]) -> dict[str, list[tuple[RunJob, dict]]]:
    out, i = {}, 0
    for name, jobs in groups.items():
        out[name] = list(zip(jobs, summaries[i : i + len(jobs)]))
        i += len(jobs)
    return out


def run_study(vehicle: Vehicle, out: Path, options: StudyOptions = StudyOptions(),
              progress: Callable[[int, int], None] | None = None,
              report_line: Callable[[str], None] | None = None, command: str | None = None,
              variant: Vehicle | None = None) -> dict:
    """Run the whole study into ``out``; returns the content of paper_comparison.json.

    ``progress(done, total)`` follows the runs, ``report_line`` receives the optimiser's
    lines and the stages; nothing is printed here. ``variant``: a second vehicle, whose whole
    study (the same options) goes into ``out/variant`` and whose conclusions the record sets
    beside this one's.
    """
    say = report_line or (lambda line: None)
    options.check()
    out = Path(out)
    cfg = SimConfig(speed_kmh=30.0, tyre_model=options.tyre_model).validate()
    groups = _jobs(vehicle, cfg, out)
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        jobs = [j for g in groups.values() for j in g]
        say(f"runs: {len(jobs)} (4 speeds, 4 variables x {len(FACTORS)} factors, {len(TYRE_MODELS)} tyre models, "
            "the paper's optimum)")
        results = _summaries(groups, run_jobs(jobs, options.jobs, progress, lock_folder=out))
        failed = [f"{j.folder}: {s['error']}" for g in results.values() for j, s in g if not s["ok"]]
        if failed:
            raise InputError("study runs failed (the study needs all of them): " + "; ".join(failed))
        for name, pairs in results.items():
            if name == "speeds":
                write_sweep(out / name, [j for j, _ in pairs], [s for _, s in pairs], "speed_kmh", "speed (km/h)",
                            options.units)
            elif name.startswith("factors/"):
                var = name.split("/")[1]
                write_sweep(out / name, [j for j, _ in pairs], [s for _, s in pairs], var,
                            f"{var} factor at 30 km/h", options.units)
        pop, gens = SCALE[options.quick]
        opt_dir = out / "optimisation"
        say(f"optimisation: NSGA-II, population {pop} x {gens} generations at 30 km/h")
        spec = OptimisationSpec(vehicle, RoadSpec(), cfg)
        best = run_optimization(spec, Settings(pop=pop, gens=gens, seed=options.seed, workers=options.jobs,
                                               resume=(opt_dir / "study.json").exists()), opt_dir, progress=say)
        band = None
        if not options.quick:  # the tyre's stated uncertainty on the bump (ridesim.experiments.tyre_uncertainty)
            from ridesim.experiments.tyre_uncertainty import objective_band

            say("tyre uncertainty: the ring map with the fitted ring's parameters moved (30 km/h)")
            band = objective_band(vehicle, RoadSpec().build(), cfg)
        record = _record(vehicle, out, options, results, best, pop, gens, command, band)
        if variant is not None:
            say(f"variant: the same study of {variant.name} into {out / VARIANT_FOLDER}")
            other = run_study(variant, out / VARIANT_FOLDER, options, progress, report_line, command)
            record["variant"] = variant_record(record, other)
            record["folders"]["variant"] = VARIANT_FOLDER
        _plots(out, results, options.units)
        write_json_atomic(out / RESULT_FILE, record)
        write_markdown(out, record)
        write_manifest(out)  # last: its parts carry their own
    return record


def _record(vehicle, out, options, results, best, pop, gens, command, band=None) -> dict:
    by_speed = {s["speed_kmh"]: s["objectives"] for _, s in results["speeds"]}
    base_summary = next(s for j, s in results["speeds"] if j.config.speed_kmh == 30.0)
    base = base_summary["objectives"]
    factors = {}
    for name in STUDY_VARIABLES:
        factors[name] = {float(j.label.split("x")[-1]): s["objectives"] for j, s in results[f"factors/{name}"]}
    tyre_rows = {j.label: s["objectives"] for j, s in results["tyre_models"]}
    paper_opt = results["paper_optimum"][0][1]
    mech = _mechanisms(vehicle, out, by_speed, tyre_rows, resolved(options.tyre_model))
    conclusions = [
        compare.speed_trend(by_speed, mech["speed"]),
        compare.local_vs_global(base, mech["level"]),
        compare.rear_vs_front(base, mech["level"]),
        compare.factor_effect("spring", base, factors, ["front_spring", "rear_spring"], True, True, mech["spring"]),
        compare.factor_effect("damper", base, factors, ["front_damper", "rear_damper"], False, False,
                              mech["damper"]),
        *compare.optimum_checks(best, mech),
    ]
    best_objectives = best["best"]["objectives"] if best.get("best") else None
    preset = {name: _preset_value(vehicle, name) for name in STUDY_VARIABLES}
    return {
        "kind": "study",
        "command": command,
        "tyre_model": resolved(options.tyre_model),
        "quick": options.quick,
        "optimisation": {"population": pop, "generations": gens, "seed": options.seed, "folder": "optimisation",
                         "pareto_size": best.get("pareto_size"),
                         "feasible_pareto_size": best.get("feasible_pareto_size"),
                         "best_factors": (best.get("best") or {}).get("factors")},
        "vehicle": vehicle.name,
        "speeds_kmh": list(SPEEDS),
        "objectives_by_speed": {f"{v:g}": o for v, o in by_speed.items()},
        "factors": {n: {f"{f:g}": o for f, o in fs.items()} for n, fs in factors.items()},
        "tyre_models": tyre_rows,
        "paper_optimum": {"factors": paper.paper_optimum_factors(), "objectives": paper_opt["objectives"],
                          "change_percent": {o: 100.0 * (paper_opt["objectives"][o] / base[o] - 1.0) for o in base}},
        "table3": compare.table3(best["baseline"]["objectives"], best_objectives,
                                 {a: base_summary["axles"][a]["static_load_n"] for a in ("front", "rear")}, band),
        "tyre_band": band and {"low": band["low"], "high": band["high"], "variants": list(band["variants"]),
                               "reference": band["nominal"]},
        "table3_reading": paper.READING_NOTE,
        "table3_printed_order": [row[0] for row in paper.TABLE3_PRINTED],
        "parameters": compare.parameter_table(best, preset),
        "conclusions": conclusions,
        "mechanisms": mech,
        "folders": {"speeds": "speeds", "factors": {n: f"factors/{n}" for n in STUDY_VARIABLES},
                    "tyre_models": "tyre_models", "paper_optimum": "paper_optimum", "optimisation": "optimisation"},
    }


def variant_record(record: dict, other: dict) -> dict:
    """paper_comparison.json's ``variant``: the variant vehicle's conclusions beside this study's
    (the same keys in the same order), and its optimum's factors."""
    theirs = {c["key"]: c for c in other["conclusions"]}
    return {"vehicle": other["vehicle"], "folder": VARIANT_FOLDER,
            "best_factors": other["optimisation"]["best_factors"],
            "conclusions": [{"key": c["key"], "statement": c["statement"],
                             "this": {k: c[k] for k in ("reproduced", "holds", "of", "numbers")},
                             "variant": {k: theirs[c["key"]][k] for k in ("reproduced", "holds", "of", "numbers")}}
                            for c in record["conclusions"]]}


def _preset_value(vehicle: Vehicle, name: str) -> float:
    from ridesim.names import DESIGN_VARIABLES

    var = DESIGN_VARIABLES[name]
    return float(vehicle.model_dump(mode="json")[var.section][var.key])


def _plots(out: Path, results: dict, units: str) -> None:
    from ridesim.plots.study import factor_figure, running_rms_figure

    runs = {}
    for name in STUDY_VARIABLES:
        runs[name] = [(float(j.label.split("x")[-1]), read_signals(Path(j.folder) / "signals.parquet"), s)
                      for j, s in results[f"factors/{name}"]]
    factor_figure(runs, out / "plots" / "factors_rear_seat_rail.png", units)
    job, summary = next((j, s) for j, s in results["speeds"] if j.config.speed_kmh == 30.0)
    running_rms_figure(read_signals(Path(job.folder) / "signals.parquet"), summary,
                       out / "plots" / "running_rms_30kmh.png", units)


def read_study(folder: Path) -> dict:
    """paper_comparison.json of a study folder (checked)."""
    return read_json(Path(folder) / RESULT_FILE, f"ridesim {RESULT_FILE}")
