"""Sweeps: a speed sweep (the main job) or a design-variable sweep, as runs in parallel.

Each run is a ridesim.runs.RunJob in its own folder; a re-run of an interrupted sweep with
the same folder reuses the finished runs. Progress is reported through a callback
``progress(done, total)``; the command line draws the bar.
"""

from __future__ import annotations

import csv
import io
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path

from ridesim.errors import InputError
from ridesim.io.atomic import folder_lock, write_text_atomic
from ridesim.io.readers import read_signals
from ridesim.params import Vehicle, apply_scale, parse_scale, validate
from ridesim.runs import RunJob, check_jobs, execute, finished
from ridesim.sim.config import SimConfig
from ridesim.summary import flat_metrics
from roads.spec import RoadSpec

Progress = Callable[[int, int], None]
UNITS = ("m/s2", "g")  # accelerations in plots: SI, or the study's g


def speed_jobs(vehicle: Vehicle, road: RoadSpec, config: SimConfig, speeds: list[float],
               out: Path, plots: bool = True) -> list[RunJob]:
    """One job per speed, in folders ``v030.0kmh`` ..."""
    return [RunJob(vehicle, road, replace(config, speed_kmh=float(v)), str(out / f"v{v:05.1f}kmh"),
                   f"{v:g} km/h", plots) for v in speeds]


def vary_jobs(vehicle: Vehicle, road: RoadSpec, config: SimConfig, name: str, factors: list[float],
              out: Path, plots: bool = True) -> list[RunJob]:
    """One job per factor of one design variable, in folders ``{name}_x{factor}``."""
    raw = vehicle.model_dump(mode="json")
    jobs = []
    for f in factors:
        parse_scale(f"{name}={f}")  # validates the name and the factor's range
        v = validate(apply_scale(raw, {name: f}), source=f"--vary {name}={f}")
        jobs.append(RunJob(v, road, config, str(out / f"{name}_x{f:g}"), f"{name} x{f:g}", plots))
    return jobs


def run_jobs(jobs: list[RunJob], n_jobs: int | None = None, progress: Progress | None = None) -> list[dict]:
    """Run jobs in parallel processes (finished ones are reused); summaries in job order."""
    check_jobs(jobs)
    results: dict[int, dict] = {}
    todo = []
    for i, job in enumerate(jobs):
        done = finished(job)
        if done is not None:
            results[i] = done
        else:
            todo.append(i)
    n_jobs = max(1, min(n_jobs or os.cpu_count() or 1, len(todo) or 1))
    report = progress or (lambda done, total: None)
    report(len(results), len(jobs))
    if n_jobs == 1 or len(todo) <= 1:
        for i in todo:
            results[i] = execute(jobs[i])
            report(len(results), len(jobs))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx) as pool:
            futures = {pool.submit(execute, jobs[i]): i for i in todo}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                report(len(results), len(jobs))
    return [results[i] for i in range(len(jobs))]


def write_sweep(out: Path, jobs: list[RunJob], summaries: list[dict], x_key: str, x_label: str,
                units: str = "m/s2", all_metrics: bool = False) -> None:
    """sweep.csv (one row per run, the summary's flat metrics), the overlays, the objectives
    page and, with ``all_metrics``, one plot per metric in plots/metrics/."""
    from ridesim.plots.sweep import metric_plots, objective_plots, overlay_plots

    rows = []
    for job, summary in zip(jobs, summaries):
        row = {"label": job.label, **flat_metrics(summary)}
        if x_key != "speed_kmh":
            row[x_key] = float(job.label.split("x")[-1])
        row["folder"] = Path(job.folder).name
        rows.append(row)
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(out / "sweep.csv", buf.getvalue())
    runs = [(job.label, read_signals(Path(job.folder) / "signals.parquet"), s)
            for job, s in zip(jobs, summaries) if s["ok"]]
    if runs:
        overlay_plots(runs, out / "plots", title=f"sweep over {x_label}", units=units)
        objective_plots(rows, x_key, x_label, out / "plots", units=units)
        if all_metrics:
            metric_plots(rows, x_key, x_label, out / "plots" / "metrics")


def sweep(vehicle: Vehicle, road: RoadSpec, config: SimConfig, out: Path, *, speeds: list[float] | None = None,
          vary: tuple[str, list[float]] | None = None, n_jobs: int | None = None,
          progress: Progress | None = None, units: str = "m/s2",
          all_metrics: bool = False) -> tuple[list[RunJob], list[dict]]:
    """A speed sweep (``speeds``, km/h) or, with ``vary=(name, factors)``, a design-variable
    sweep at ``config.speed_kmh``, into ``out`` (one folder per run, sweep.csv, plots).

    Returns the jobs and their summaries; a failed run has ``ok`` False in its summary.
    """
    if n_jobs is not None and not (1 <= n_jobs <= 256):
        raise InputError(f"--jobs = {n_jobs}: allowed range [1, 256]")
    if units not in UNITS:
        raise InputError(f"--units {units!r}: allowed {', '.join(UNITS)}")
    out = Path(out)
    if vary is not None:
        name, factors = vary
        jobs = vary_jobs(vehicle, road, config, name, factors, out)
        x_key, x_label = name, f"{name} factor at {config.speed_kmh:g} km/h"
    else:
        speeds = speeds or [30.0, 40.0, 50.0, 60.0]
        for v in speeds:
            replace(config, speed_kmh=float(v)).validate()
        jobs = speed_jobs(vehicle, road, config, speeds, out)
        x_key, x_label = "speed_kmh", "speed (km/h)"
    check_jobs(jobs)
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):  # a second sweep into the same folder is refused
        summaries = run_jobs(jobs, n_jobs, progress)
        write_sweep(out, jobs, summaries, x_key, x_label, units, all_metrics)
    return jobs, summaries
