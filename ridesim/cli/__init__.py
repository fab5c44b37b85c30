"""Command line: thin wrappers that parse option groups (ridesim.cli.options), call one library
function and print what it did. Exit status: 0 success, 1 the run itself failed (summary says why), 2 bad input.
"""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

import typer

from ridesim.cli import support
from ridesim.cli.dyno import dyno as dyno_command
from ridesim.cli.options import ROAD, SIM, VEHICLE, RoadOptions, SimOptions, VehicleOptions, floats, names, options
from ridesim.cli.support import command_argv, finish, guarded, progress_bar, progress_lines
from ridesim.errors import InputError, RunFailed

_out = support.checked_out
app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_show_locals=False)

PlotsOpt = typer.Option(True, "--plots/--no-plots", help="write plots/*.png")
ReportOpt = typer.Option(True, "--report/--no-report", help="write report.html at the end (see ridesim report)")
UnitsOpt = typer.Option("m/s2", "--units", help="accelerations in the plots: m/s2 or g (the study's)")
JobsOpt = typer.Option(None, "--jobs", help="parallel processes (default: cores)")
OptimiserSeedOpt = typer.Option(1, "--seed", help="the optimiser's random seed (always set)")
app.command("dyno")(dyno_command)  # its body: ridesim.cli.dyno


@app.callback()
def _root() -> None:
    """ridesim: vehicle ride-comfort simulation (MuJoCo car, ISO 8608 roads, ISO 2631-1)."""


@app.command()
@guarded
@options(vehicle=VEHICLE, road=ROAD, sim=SIM.without("output_rate"))
def model(
    vehicle: VehicleOptions,
    road: RoadOptions,
    sim: SimOptions,
    with_road: bool = typer.Option(True, "--road/--no-road", help="the car placed as a run with these road, "
                                   "speed and tyre options starts, with the road as visual heightfields "
                                   "(default: the bump course at 30 km/h); --no-road: the car alone"),
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Render and check the MJCF car; write model.xml (the car on its road) and vehicle.json."""
    from ridesim.io.atomic import folder_lock
    from ridesim.io.manifest import write_manifest
    from ridesim.model.build import build_car
    from ridesim.model.report import vehicle_file, write_model_files
    from ridesim.sim.scene import start_scene

    _out(out, "model")
    v = vehicle.load()
    if with_road:
        car, xml = start_scene(v, road.spec().build(), sim.config())
    else:
        car = build_car(v, timestep_s=sim.timestep)
        xml = car.xml
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        paths = write_model_files(out, car, xml)
        write_manifest(out)
    support.echo_vehicle(car, vehicle_file(car))
    if with_road:
        typer.echo(f"  on the {road.course} course as a {sim.speed:g} km/h {sim.tyre} run starts "
                   "(road: visual heightfields)")
    typer.echo(f"wrote {paths[0]} and {paths[1]}")


@app.command("road")
@guarded
@options(road=ROAD)
def road_cmd(
    road: RoadOptions,
    crg: bool = typer.Option(False, "--crg", help="also write road.crg (OpenCRG ASCII)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Build a road; write road.npz, road.png, road.glb, road.stl (and road.crg)."""
    from concurrent.futures import ThreadPoolExecutor

    from ridesim.io.atomic import folder_lock, write_bytes_atomic
    from ridesim.io.manifest import write_manifest
    from roads import export

    _out(out, "road")
    r = road.spec().build()
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out), ThreadPoolExecutor(1) as background:
        # road.npz's compression (zlib releases the GIL) runs beside the meshes and the picture
        npz = background.submit(write_bytes_atomic, out / "road.npz", lambda p: export.save_npz(r, p))
        surface = export.mesh(r)
        write_bytes_atomic(out / "road.glb", lambda p: surface.export(p, file_type="glb"))
        write_bytes_atomic(out / "road.stl", lambda p: surface.export(p, file_type="stl"))
        if crg:
            write_bytes_atomic(out / "road.crg", lambda p: export.write_crg(r, p))
        write_bytes_atomic(out / "road.png", lambda p: export.plot_road(r, p))
        npz.result()
        write_manifest(out)
    typer.echo(f"{r.meta['course']} road: {r.length_m:.1f} m x {r.y_m[-1] - r.y_m[0]:.2f} m, "
               f"dx {r.dx_m * 1000:.1f} mm, class {r.meta['iso_class']}, written to {out}")


@app.command()
@guarded
@options(vehicle=VEHICLE, road=ROAD, sim=SIM)
def run(
    ctx: typer.Context,
    vehicle: VehicleOptions,
    road: RoadOptions,
    sim: SimOptions,
    plots: bool = PlotsOpt,
    units: str = UnitsOpt,
    report: bool = ReportOpt,
    rerun: bool = typer.Option(False, "--rerun", help="also write replay.rrd (rerun recording)"),
    from_summary: Path | None = typer.Option(None, "--from", help="rerun exactly the run of this summary.json "
                                             "(vehicle, road and settings options are then ignored)"),
    out: Path = typer.Option(..., "--out", help="run folder"),
):
    """One simulation plus comfort post-processing into a run folder."""
    from ridesim.io.atomic import folder_lock
    from ridesim.runs import RunJob, check_jobs, execute, job_from_summary

    if from_summary is not None:
        job = job_from_summary(from_summary, str(out), plots)
    else:
        job = RunJob(vehicle.load(), road.spec(), sim.config(), str(out), f"{sim.speed:g} km/h", plots)
    job = support.with_units(job, units)
    _out(out, "run")
    check_jobs([job])
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        summary = execute(job)
        finish(ctx, out, report)
    if not summary["ok"]:
        raise RunFailed(f"run failed: {summary['error']} (summary in {out / 'summary.json'})")
    support.warn([summary])
    obj = summary["objectives"]
    typer.echo(f"{summary['speed_kmh']:g} km/h: simulation {summary['sim']['wall_time_s']:.3f} s, "
               f"{summary['sim']['steps']} steps")
    for p, m in summary["points"].items():
        extra = f", DeltaRmsLocal {m['delta_rms_local']:.3f}" if m["delta_rms_local"] is not None else ""
        typer.echo(f"  {p:16s} a_w rms {m['rms']:.3f} m/s^2, MTVV {m['mtvv']:.3f}, VDV {m['vdv']:.3f}{extra}")
    if obj:
        typer.echo("  objectives " + ", ".join(f"{k}={v:.4g}" for k, v in obj.items()))
    if rerun:
        from ridesim.replay import record_run

        record_run(out, out / "replay.rrd")
    typer.echo(f"wrote {out}")


@app.command()
@guarded
@options(vehicle=VEHICLE, road=ROAD, sim=SIM.without("output_rate"))
def sweep(
    ctx: typer.Context,
    vehicle: VehicleOptions,
    road: RoadOptions,
    sim: SimOptions,
    speeds: str = typer.Option("30,40,50,60", "--speeds", help="comma-separated speeds, km/h"),
    vary: str | None = typer.Option(None, "--vary", help="NAME=F1,F2,... design-variable sweep at --speed"),
    jobs: int | None = JobsOpt,
    units: str = UnitsOpt,
    all_metrics: bool = typer.Option(False, "--all-metrics", help="also one plot per metric in plots/metrics/"),
    report: bool = ReportOpt,
    out: Path = typer.Option(Path("runs/sweep"), "--out", help="sweep folder"),
):
    """Speed sweep (the main job) or, with --vary, a design-variable sweep at one speed."""
    from ridesim.sweep import sweep as run_sweep

    v, road_spec = vehicle.load(), road.spec()
    if vary:
        name, sep, values = vary.partition("=")
        if not sep:
            raise InputError(f"--vary: expected NAME=F1,F2,..., got {vary!r}")
        cfg, kw = sim.config(), {"vary": (name.strip(), floats(values, "--vary"))}
    else:
        speed_list = floats(speeds, "--speeds")
        cfg, kw = sim.config(speed_list[0]), {"speeds": speed_list}
    _out(out, "sweep")
    with progress_bar("runs") as progress:
        job_list, summaries = run_sweep(v, road_spec, cfg, out, n_jobs=jobs, progress=progress, units=units,
                                        all_metrics=all_metrics, **kw)
    failed = [(j.label, s["error"]) for j, s in zip(job_list, summaries) if not s["ok"]]
    support.warn(summaries)
    for job, s in zip(job_list, summaries):
        if s["ok"] and s["objectives"]:
            o = s["objectives"]
            typer.echo(f"{job.label:>18s}: f1 {o['f1']:.3f} f2 {o['f2']:.3f} f5 {o['f5']:.3f} f6 {o['f6']:.3f} "
                       f"f9 {o['f9']:.3f} f10 {o['f10']:.3f} f11 {1000 * o['f11']:.1f} mm f12 "
                       f"{1000 * o['f12']:.1f} mm")
    typer.echo(f"wrote {out / 'sweep.csv'} and {out / 'plots'}")
    finish(ctx, out, report)
    if failed:
        raise RunFailed("; ".join(f"{label}: {err}" for label, err in failed))


@app.command()
@guarded
@options(vehicle=VEHICLE)
def linear(
    vehicle: VehicleOptions,
    speed: float = typer.Option(50.0, "--speed", help="speed, km/h"),
    iso_class: str = typer.Option("C", "--iso-class", help="ISO 8608 class A-H"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    out: Path | None = typer.Option(None, "--out", help="also write linear.json and plots here"),
):
    """7-DOF linear model: natural frequencies, modes, random-road RMS (and plots)."""
    import json

    from ridesim import linear as lin
    from ridesim.model.build import build_car
    from ridesim.sim.config import SimConfig
    from roads.errors import RoadError
    from roads.iso8608 import check_class

    try:
        cls = check_class(iso_class)
    except RoadError as exc:
        raise InputError(str(exc)) from None
    SimConfig(speed_kmh=speed).validate()
    if out is not None:
        _out(out, "linear model")
    car = build_car(vehicle.load())
    p, result = lin.report(car, cls, speed)
    if out is not None:
        from ridesim.io.atomic import folder_lock
        from ridesim.io.manifest import write_manifest
        from ridesim.plots.linear import linear_plots

        out.mkdir(parents=True, exist_ok=True)
        with folder_lock(out):
            lin.write_linear_file(out, result)
            linear_plots(p, out / "plots", cls, speed)
            write_manifest(out)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    typer.echo(f"{car.vehicle.name}: 7-DOF linear model, class {cls} road at {speed:g} km/h")
    for name, f, z in zip(result["mode_names"], result["natural_frequencies_hz"], result["damping_ratios"]):
        typer.echo(f"  {name:18s} {f:6.2f} Hz  damping ratio {z:.2f}")
    for pt in ("front_floor", "front_seat_rail", "rear_floor", "rear_seat_rail"):
        typer.echo(f"  {pt:16s} Wk RMS {result['rms'][pt + '_az_wk']:.3f} m/s^2")


@app.command()
@guarded
@options(vehicle=VEHICLE, road=ROAD.without("seed"), sim=SIM)
def optimize(
    ctx: typer.Context,
    vehicle: VehicleOptions,
    road: RoadOptions,
    sim: SimOptions,
    pop: int = typer.Option(100, "--pop", help="population size"),
    gens: int = typer.Option(50, "--gens", help="generations"),
    algorithm: str = typer.Option("nsga2", "--algorithm", help="nsga2, nsga3 or unsga3"),
    seed: int = OptimiserSeedOpt,
    workers: int | None = typer.Option(None, "--workers", help="local processes (default: cores)"),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Dask scheduler ADDRESS (tcp://host:port)"),
    resume: bool = typer.Option(False, "--resume", help="continue the run in --out"),
    variables: str = typer.Option("front_spring,rear_spring,front_damper,rear_damper", "--variables",
                                  help="design factors (also tyre_stiffness, twist_beam)"),
    bounds: str = typer.Option("0.5,2", "--bounds", help="LOWER,UPPER of every factor"),
    objectives: str = typer.Option(",".join(f"f{i}" for i in range(1, 13)), "--objectives",
                                   help="objective subset, e.g. f1,f2,f9,f10"),
    weights: str | None = typer.Option(None, "--weights", help="pseudo-weights for the compromise (one per objective)"),
    screen: str = typer.Option("none", "--screen", help="linear: seed the multibody NSGA-II with NSGA-II on the "
                               "7-DOF linear model (only multibody evaluations are results); none: off"),
    explore_timestep: float | None = typer.Option(None, "--explore-timestep", help="with --suspension-model reduced: "
                                                  "the reduced tier's step, s (default 0.002; the linkage "
                                                  "re-evaluates the front at --timestep)"),
    report: bool = ReportOpt,
    out: Path = typer.Option(..., "--out", help="optimisation folder"),
):
    """Many-objective suspension optimisation (NSGA-II by default), locally or on Dask."""
    from ridesim.optimize import OptimisationSpec, Settings, run_optimization

    limits = floats(bounds, "--bounds")
    if len(limits) != 2:
        raise InputError(f"--bounds: expected LOWER,UPPER, got {bounds!r}")
    spec = OptimisationSpec(vehicle.load(), road.spec(), sim.config(), names(variables), limits[0], limits[1],
                            names(objectives))
    settings = Settings(pop, gens, algorithm, seed, workers, scheduler, resume,
                        tuple(floats(weights, "--weights")) if weights else None, screen, explore_timestep)
    _out(out, "optimisation")
    summary = run_optimization(spec, settings, out, progress=progress_lines)
    support.echo_indicator(summary)
    finish(ctx, out, report)
    support.echo_compromise(summary, out)


@app.command()
@guarded
@options(vehicle=VEHICLE.without("scale"), sim=SIM.without("speed", "timestep", "output_rate"))
def study(
    ctx: typer.Context,
    vehicle: VehicleOptions,
    sim: SimOptions,
    quick: bool = typer.Option(False, "--quick", help="optimisation 20 x 5 instead of the paper's 100 x 50"),
    variant: str | None = typer.Option(None, "--variant", help="a second vehicle (preset or TOML, as it is, in "
                                       "the same --suspension-model): its study in variant/, conclusions side by side"),
    jobs: int | None = JobsOpt,
    seed: int = OptimiserSeedOpt,
    report: bool = ReportOpt,
    out: Path = typer.Option(..., "--out", help="study folder"),
):
    """The paper reproduced: speed sweep, one-at-a-time factors, running RMS, optimisation, Table 3."""
    from ridesim.study import StudyOptions, run_study

    v = vehicle.load()
    other = vehicle.variant(variant)
    options_ = StudyOptions(tyre_model=sim.tyre, quick=quick, jobs=jobs, seed=seed)
    _out(out, "study")
    with progress_bar("study runs") as progress:
        record = run_study(v, out, options_, progress=progress, report_line=lambda line: typer.echo(line, err=True),
                           command=shlex.join(["ridesim", *command_argv(ctx)]), variant=other)
    for c in record["conclusions"]:
        verdict = "reproduced" if c["reproduced"] else "not reproduced"
        typer.echo(f"{verdict:>15s} ({c['holds']:2d}/{c['of']:2d}): {c['statement']}")
    typer.echo(f"wrote {out / 'paper_comparison.json'} and {out / 'report.md'}")
    finish(ctx, out, report)


@app.command("report")
@guarded
def report_cmd(
    folder: Path = typer.Argument(..., help="a run, sweep, optimisation or study folder"),
):
    """HTML report of a result folder: report.html beside its plots/ (exit 2 naming a missing file).

    A study folder also gets the reports of its parts; a part that cannot be read is named and
    the others are still written."""
    from ridesim.report import write_tree

    _out(folder)  # the folder must exist and be writable before any work
    outcomes = write_tree(folder)
    for o in outcomes:
        if o.ok:
            typer.echo(f"wrote {o.path}")
    errors = [o.error for o in outcomes if not o.ok]
    if errors:
        raise InputError("; ".join(errors))


@app.command()
@guarded
def replay(
    run_dir: Path = typer.Argument(..., help="a run folder, or a sweep folder (one recording per run)"),
    save: Path | None = typer.Option(None, "--save", help="FILE.rrd (a sweep: a folder for one .rrd per run)"),
    spawn: bool = typer.Option(False, "--spawn", help="open the rerun viewer"),
):
    """Rerun recording of a run (or of every run of a sweep), without re-simulating."""
    from ridesim.replay import replay_folder

    for target in replay_folder(run_dir, save, spawn):
        if target is not None:
            typer.echo(f"wrote {target}")


@app.command("tyre-rig")
@guarded
@options(vehicle=VEHICLE.without("scale"))
def tyre_rig(
    vehicle: VehicleOptions,
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Virtual tyre test rig at each axle's static load, and every road-following model beside it."""
    from ridesim.experiments.tyre_study import tyre_study
    from ridesim.io.atomic import folder_lock
    from ridesim.io.manifest import write_manifest
    from ridesim.plots.tyre_rig import model_comparison_plot, rig_plots

    v = vehicle.load()
    _out(out, "tyre rig").mkdir(parents=True, exist_ok=True)
    with folder_lock(out), progress_bar("rig positions") as progress:
        result = tyre_study(v, out, progress=progress, plot=rig_plots, comparison_plot=model_comparison_plot)
        write_manifest(out)
    support.echo_rig(result)
    typer.echo(f"wrote {out / 'comparison.json'}, {out / 'comparison.csv'} and the rig folders front/, rear/")


def main() -> None:
    """Console entry point: run the command line, exit 130 on Ctrl-C."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
