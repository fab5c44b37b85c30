"""Command line: thin wrappers that load input, call one library function and write output.

Exit status: 0 success, 1 the run itself failed (summary says why), 2 bad input.
"""

from __future__ import annotations

import logging
import shlex
import sys
from functools import wraps
from pathlib import Path

import typer

from ridesim.errors import InputError, RunFailed

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_show_locals=False)

VehicleOpt = typer.Option("baseline", "--vehicle", help="preset name or TOML file")
SetOpt = typer.Option(None, "--set", help="override KEY=VALUE (dotted key), repeatable")
ScaleOpt = typer.Option(None, "--scale", help="design factors NAME=F[,NAME=F]")
TirOpt = typer.Option(None, "--tyre", help="MF-Tyre/MF-Swift property file (.tir) for the tyre's values")


@app.callback()
def _root() -> None:
    """ridesim: vehicle ride-comfort simulation (MuJoCo car, ISO 8608 roads, ISO 2631-1)."""


def _err(message: str, code: int) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def guarded(fn):
    """Turn InputError (and a road's RoadError) into exit 2 and RunFailed into exit 1, without a
    traceback."""
    from roads.errors import RoadError

    @wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (InputError, RoadError) as exc:
            _err(str(exc), 2)
        except RunFailed as exc:
            _err(str(exc), 1)

    return wrapper


def _vehicle(vehicle: str, overrides: list[str] | None, scale: list[str] | None, tyre_file: Path | None = None):
    from ridesim.params import load_vehicle, parse_scale

    return load_vehicle(vehicle, overrides or [], parse_scale(scale), tyre_file=str(tyre_file) if tyre_file else None)


CourseOpt = typer.Option("bump", "--course", help="bump, random or flat")
ClassOpt = typer.Option(None, "--iso-class", help="ISO 8608 class A-H (bump: A, random: C)")
LengthOpt = typer.Option(None, "--length", help="course length, m")
SeedOpt = typer.Option(1, "--seed", help="random-phase seed")
BumpOpt = typer.Option(None, "--bump", help="trapezoid, triangle, half_sine, cleat, pothole")
BumpHOpt = typer.Option(None, "--bump-height", help="obstacle height (pothole: depth), m")
BumpBaseOpt = typer.Option(None, "--bump-base", help="obstacle length along the road, m")
BumpTopOpt = typer.Option(None, "--bump-top", help="trapezoid flat-top length, m")
DxOpt = typer.Option(None, "--dx", help="grid spacing along the road, m")
SpeedOpt = typer.Option(30.0, "--speed", help="speed, km/h")
TyreOpt = typer.Option("cam", "--tyre-model",
                       help="point, envelope, cam (default), ring, rig or contact; follower = the default (old name)")
DtOpt = typer.Option(0.001, "--timestep", help="integration step, s")


@app.command()
@guarded
def model(
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    scale: list[str] | None = ScaleOpt,
    tyre: Path | None = TirOpt,
    speed: float = SpeedOpt,
    course: str = CourseOpt,
    iso_class: str | None = ClassOpt,
    length: float | None = LengthOpt,
    seed: int = SeedOpt,
    bump: str | None = BumpOpt,
    bump_height: float | None = BumpHOpt,
    bump_base: float | None = BumpBaseOpt,
    bump_top: float | None = BumpTopOpt,
    dx: float | None = DxOpt,
    tyre_model: str = TyreOpt,
    timestep: float = DtOpt,
    with_road: bool = typer.Option(True, "--road/--no-road", help="the car placed as a run with these road, "
                                   "speed and tyre options starts, with the road as visual heightfields "
                                   "(default: the bump course at 30 km/h); --no-road: the car alone"),
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Render and check the MJCF car; write model.xml (the car on its road) and vehicle.json."""
    from ridesim.io.atomic import write_json_atomic, write_text_atomic
    from ridesim.model.build import build_car
    from ridesim.sim.scene import start_scene

    v = _vehicle(vehicle, set_, scale, tyre)
    if with_road:
        spec = _road_spec(course, iso_class, length, seed, bump, bump_height, bump_base, bump_top, dx)
        car, xml = start_scene(v, spec.build(), _config(speed, tyre_model, timestep))
    else:
        car = build_car(v, timestep_s=timestep)
        xml = car.xml
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "model.xml", xml)
    report = {"vehicle": car.vehicle.model_dump(mode="json"), **car.info}
    write_json_atomic(out / "vehicle.json", report)
    m = car.model
    typer.echo(f"{car.vehicle.name}: nq={m.nq} nv={m.nv} nu={m.nu}, total mass "
               f"{report['masses_kg']['total_model']:.1f} kg, ride height error "
               f"{1000 * report['ride_height_error_m']:.2f} mm")
    for axle, a in report["axles"].items():
        loads = ", ".join(f"{c} {f:.0f} N" for c, f in a["static_corner_load_model_n"].items())
        typer.echo(f"  {axle} ({a['suspension']}): wheel rate {a['wheel_rate_n_per_m']:.0f} N/m (ratio "
                   f"{a['spring_ratio']:.3f}), wheel damping {a['wheel_damping_n_s_per_m']:.0f} "
                   f"N s/m, static loads {loads}")
    if with_road:
        typer.echo(f"  on the {course} course as a {speed:g} km/h {tyre_model} run starts (road: visual heightfields)")
    typer.echo(f"wrote {out / 'model.xml'} and {out / 'vehicle.json'}")


@app.command()
@guarded
def road(
    course: str = CourseOpt,
    iso_class: str | None = ClassOpt,
    length: float | None = LengthOpt,
    seed: int = SeedOpt,
    bump: str | None = BumpOpt,
    bump_height: float | None = BumpHOpt,
    bump_base: float | None = BumpBaseOpt,
    bump_top: float | None = BumpTopOpt,
    dx: float | None = DxOpt,
    crg: bool = typer.Option(False, "--crg", help="also write road.crg (OpenCRG ASCII)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Build a road; write road.npz, road.png, road.glb, road.stl (and road.crg)."""
    from ridesim.io.atomic import write_bytes_atomic
    from roads import export

    r = _road_spec(course, iso_class, length, seed, bump, bump_height, bump_base, bump_top, dx).build()
    out.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out / "road.npz", lambda p: export.save_npz(r, p))
    surface = export.mesh(r)
    write_bytes_atomic(out / "road.glb", lambda p: surface.export(p, file_type="glb"))
    write_bytes_atomic(out / "road.stl", lambda p: surface.export(p, file_type="stl"))
    if crg:
        write_bytes_atomic(out / "road.crg", lambda p: export.write_crg(r, p))
    write_bytes_atomic(out / "road.png", lambda p: export.plot_road(r, p))
    typer.echo(f"{r.meta['course']} road: {r.length_m:.1f} m x {r.y_m[-1] - r.y_m[0]:.2f} m, "
               f"dx {r.dx_m * 1000:.1f} mm, class {r.meta['iso_class']}, written to {out}")


RateOpt = typer.Option(1000.0, "--output-rate", help="output sample rate, Hz (>= 1000 for Wk to 63 Hz)")
PlotsOpt = typer.Option(True, "--plots/--no-plots", help="write plots/*.png")
ReportOpt = typer.Option(True, "--report/--no-report", help="write report.html at the end (see ridesim report)")


def _command_argv(ctx: typer.Context) -> list[str]:
    """The running command's arguments as given on its command line (options left at their
    defaults omitted), rebuilt from the parsed parameters in the command's order: exact under
    the console script, ``python -m ridesim`` and test runners alike."""
    argv = [ctx.info_name or ""]
    for param in ctx.command.params:
        source = ctx.get_parameter_source(param.name)
        if source is None or source.name != "COMMANDLINE":
            continue
        value = ctx.params[param.name]
        values = list(value) if isinstance(value, (list, tuple)) else [value]
        if param.param_type_name == "argument":
            argv += [str(v) for v in values]
        elif getattr(param, "is_flag", False) and isinstance(value, bool):
            if value or param.secondary_opts:
                argv.append(param.opts[0] if value else param.secondary_opts[0])
        else:
            for v in values:
                argv += [param.opts[0], str(v)]
    return argv


def _write_report(out: Path) -> Path | None:
    """Write out/report.html (and those of its parts, for a study); a folder the report cannot
    read is reported on stderr, not fatal (the results are written; ``ridesim report DIR`` can
    be re-run)."""
    from ridesim.report import write_tree

    try:
        outcomes = write_tree(out)
    except InputError as exc:
        typer.echo(f"warning: report.html not written: {exc}", err=True)
        return None
    for o in outcomes:
        if not o.ok:
            typer.echo(f"warning: {o.folder / 'report.html'} not written: {o.error}", err=True)
    main = outcomes[-1]
    if main.ok:
        typer.echo(f"wrote {main.path}" + (f" and {len(outcomes) - 1} part reports" if len(outcomes) > 1 else ""))
    return main.path


def _finish(ctx: typer.Context, out: Path, report: bool) -> None:
    """Record the command line in out/command.json and, unless --no-report, write report.html."""
    from ridesim.report.command import record_command

    record_command(out, _command_argv(ctx))
    if report:
        _write_report(out)


def _road_spec(course, iso_class, length, seed, bump, bump_height, bump_base, bump_top, dx):
    from roads.spec import RoadSpec

    spec = RoadSpec(course, iso_class, length, seed, dx, bump, bump_height, bump_base, bump_top)
    spec.build()  # validate now: bad road input is exit 2 before anything is written
    return spec


def _config(speed, tyre_model, timestep, output_rate=1000.0):
    from ridesim.sim.config import SimConfig

    return SimConfig(speed_kmh=speed, tyre_model=tyre_model, timestep_s=timestep,
                     output_rate_hz=output_rate).validate()


@app.command()
@guarded
def run(
    ctx: typer.Context,
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    scale: list[str] | None = ScaleOpt,
    tyre: Path | None = TirOpt,
    speed: float = SpeedOpt,
    course: str = CourseOpt,
    iso_class: str | None = ClassOpt,
    length: float | None = LengthOpt,
    seed: int = SeedOpt,
    bump: str | None = BumpOpt,
    bump_height: float | None = BumpHOpt,
    bump_base: float | None = BumpBaseOpt,
    bump_top: float | None = BumpTopOpt,
    dx: float | None = DxOpt,
    tyre_model: str = TyreOpt,
    timestep: float = DtOpt,
    output_rate: float = RateOpt,
    plots: bool = PlotsOpt,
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
        job = RunJob(_vehicle(vehicle, set_, scale, tyre),
                     _road_spec(course, iso_class, length, seed, bump, bump_height, bump_base, bump_top, dx),
                     _config(speed, tyre_model, timestep, output_rate), str(out), f"{speed:g} km/h", plots)
    check_jobs([job])
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        summary = execute(job)
        _finish(ctx, out, report)
    if not summary["ok"]:
        raise RunFailed(f"run failed: {summary['error']} (summary in {out / 'summary.json'})")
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


def _floats(text: str, name: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"{name}: {text!r} is not a comma-separated list of numbers") from None
    if not values:
        raise InputError(f"{name}: empty list")
    return values


class _progress_bar:
    """A rich progress bar that library code drives through a ``progress(done, total)`` callback."""

    def __init__(self, label: str):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(bar_width=30), MofNCompleteColumn(),
                            TimeElapsedColumn(), transient=False)
        self.label, self.task = label, None

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __call__(self, done: int, total: int) -> None:
        if self.task is None:
            self.task = self.bar.add_task(f"{self.label} ({done} reused)" if done else self.label, total=total)
        self.bar.update(self.task, completed=done, total=total)

    def __exit__(self, *exc):
        return self.bar.__exit__(*exc)


@app.command()
@guarded
def sweep(
    ctx: typer.Context,
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    scale: list[str] | None = ScaleOpt,
    tyre: Path | None = TirOpt,
    speeds: str = typer.Option("30,40,50,60", "--speeds", help="comma-separated speeds, km/h"),
    vary: str | None = typer.Option(None, "--vary", help="NAME=F1,F2,... design-variable sweep"),
    speed: float = typer.Option(30.0, "--speed", help="speed for --vary, km/h"),
    course: str = CourseOpt,
    iso_class: str | None = ClassOpt,
    length: float | None = LengthOpt,
    seed: int = SeedOpt,
    bump: str | None = BumpOpt,
    bump_height: float | None = BumpHOpt,
    bump_base: float | None = BumpBaseOpt,
    bump_top: float | None = BumpTopOpt,
    dx: float | None = DxOpt,
    tyre_model: str = TyreOpt,
    timestep: float = DtOpt,
    jobs: int | None = typer.Option(None, "--jobs", help="parallel processes (default: cores)"),
    units: str = typer.Option("m/s2", "--units", help="accelerations in the plots: m/s2 or g (the study's)"),
    all_metrics: bool = typer.Option(False, "--all-metrics", help="also one plot per metric in plots/metrics/"),
    report: bool = ReportOpt,
    out: Path = typer.Option(Path("runs/sweep"), "--out", help="sweep folder"),
):
    """Speed sweep (the main job) or, with --vary, a design-variable sweep at one speed."""
    from ridesim.sweep import sweep as run_sweep

    v = _vehicle(vehicle, set_, scale, tyre)
    road_spec = _road_spec(course, iso_class, length, seed, bump, bump_height, bump_base, bump_top, dx)
    if vary:
        name, sep, values = vary.partition("=")
        if not sep:
            raise InputError(f"--vary: expected NAME=F1,F2,..., got {vary!r}")
        cfg, kw = _config(speed, tyre_model, timestep), {"vary": (name.strip(), _floats(values, "--vary"))}
    else:
        speed_list = _floats(speeds, "--speeds")
        cfg, kw = _config(speed_list[0], tyre_model, timestep), {"speeds": speed_list}
    with _progress_bar("runs") as progress:
        job_list, summaries = run_sweep(v, road_spec, cfg, out, n_jobs=jobs, progress=progress, units=units,
                                        all_metrics=all_metrics, **kw)
    failed = [(j.label, s["error"]) for j, s in zip(job_list, summaries) if not s["ok"]]
    for job, s in zip(job_list, summaries):
        if s["ok"] and s["objectives"]:
            o = s["objectives"]
            typer.echo(f"{job.label:>18s}: f1 {o['f1']:.3f} f2 {o['f2']:.3f} f5 {o['f5']:.3f} f6 {o['f6']:.3f} "
                       f"f9 {o['f9']:.3f} f10 {o['f10']:.3f} f11 {1000 * o['f11']:.1f} mm f12 "
                       f"{1000 * o['f12']:.1f} mm")
    typer.echo(f"wrote {out / 'sweep.csv'} and {out / 'plots'}")
    _finish(ctx, out, report)
    if failed:
        raise RunFailed("; ".join(f"{label}: {err}" for label, err in failed))


@app.command()
@guarded
def linear(
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    scale: list[str] | None = ScaleOpt,
    tyre: Path | None = TirOpt,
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
    car = build_car(_vehicle(vehicle, set_, scale, tyre))
    p, result = lin.report(car, cls, speed)
    modes = list(zip(result["mode_names"], result["natural_frequencies_hz"], result["damping_ratios"]))
    if out is not None:
        from ridesim.io.atomic import write_json_atomic
        from ridesim.plots.linear import linear_plots

        write_json_atomic(out / "linear.json", result)
        linear_plots(p, out / "plots", cls, speed)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    typer.echo(f"{car.vehicle.name}: 7-DOF linear model, class {cls} road at {speed:g} km/h")
    for name, f, z in modes:
        typer.echo(f"  {name:18s} {f:6.2f} Hz  damping ratio {z:.2f}")
    for pt in ("front_floor", "front_seat_rail", "rear_floor", "rear_seat_rail"):
        typer.echo(f"  {pt:16s} Wk RMS {result['rms'][pt + '_az_wk']:.3f} m/s^2")


def _optimize_progress(event) -> None:
    """The optimiser's progress as lines on stderr, none wider than 80 columns (a stage line is
    formatted to fit: ridesim.optimize.driver.Progress; a note is wrapped)."""
    import textwrap

    for line in textwrap.wrap(str(event), 80) or [""]:
        typer.echo(line, err=True)


@app.command()
@guarded
def optimize(
    ctx: typer.Context,
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    scale: list[str] | None = ScaleOpt,
    tyre: Path | None = TirOpt,
    pop: int = typer.Option(100, "--pop", help="population size"),
    gens: int = typer.Option(50, "--gens", help="generations"),
    algorithm: str = typer.Option("nsga2", "--algorithm", help="nsga2, nsga3 or unsga3"),
    seed: int = typer.Option(1, "--seed", help="random seed (always set)"),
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
    speed: float = typer.Option(30.0, "--speed", help="speed, km/h (study: 30)"),
    course: str = CourseOpt,
    iso_class: str | None = ClassOpt,
    seed_road: int = typer.Option(1, "--road-seed", help="road random-phase seed"),
    bump: str | None = BumpOpt,
    bump_height: float | None = BumpHOpt,
    tyre_model: str = TyreOpt,
    timestep: float = DtOpt,
    report: bool = ReportOpt,
    out: Path = typer.Option(..., "--out", help="optimisation folder"),
):
    """Many-objective suspension optimisation (NSGA-II by default), locally or on Dask."""
    from ridesim.optimize import Settings, StudySpec, run_optimization

    lo, hi = _floats(bounds, "--bounds")[:2] if len(_floats(bounds, "--bounds")) == 2 else (None, None)
    if lo is None:
        raise InputError(f"--bounds: expected LOWER,UPPER, got {bounds!r}")
    spec = StudySpec(_vehicle(vehicle, set_, scale, tyre),
                     _road_spec(course, iso_class, None, seed_road, bump, bump_height, None, None, None),
                     _config(speed, tyre_model, timestep),
                     tuple(v.strip() for v in variables.split(",") if v.strip()), lo, hi,
                     tuple(o.strip() for o in objectives.split(",") if o.strip()))
    settings = Settings(pop, gens, algorithm, seed, workers, scheduler, resume,
                        tuple(_floats(weights, "--weights")) if weights else None, screen)
    summary = run_optimization(spec, settings, out, progress=_optimize_progress)
    hv = summary["indicator"]
    if hv["hypervolume"] is not None:
        typer.echo(f"hypervolume {hv['hypervolume']:.4g} +- {hv['standard_error']:.2g} ({hv['points']} designs inside "
                   f"{hv['reference']} x the baseline; Pareto set {hv['pareto_set_hypervolume']:.4g})")
    _finish(ctx, out, report)
    best = summary["best"]
    if best is None:
        raise RunFailed("no feasible design found (see best.json)")
    typer.echo("compromise design: " + ", ".join(f"{k} x{v:.3f}" for k, v in best["factors"].items()))
    typer.echo("change vs baseline: " + ", ".join(f"{k} {v:+.1f} %" for k, v in best["change_percent"].items()))
    typer.echo(f"{'dominates' if best['dominates_baseline'] else 'trades off against'} the baseline; "
               f"{summary['feasible_pareto_size']} feasible Pareto designs; wrote {out}")


@app.command()
@guarded
def study(
    ctx: typer.Context,
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    tyre: Path | None = TirOpt,
    tyre_model: str = TyreOpt,
    quick: bool = typer.Option(False, "--quick", help="optimisation 20 x 5 instead of the paper's 100 x 50"),
    jobs: int | None = typer.Option(None, "--jobs", help="parallel processes (default: cores)"),
    seed: int = typer.Option(1, "--seed", help="the optimiser's random seed"),
    report: bool = ReportOpt,
    out: Path = typer.Option(..., "--out", help="study folder"),
):
    """The paper reproduced: speed sweep, one-at-a-time factors, running RMS, optimisation, Table 3."""
    from ridesim.study import StudyOptions, run_study

    v = _vehicle(vehicle, set_, None, tyre)
    options = StudyOptions(tyre_model=tyre_model, quick=quick, jobs=jobs, seed=seed)
    with _progress_bar("study runs") as progress:
        record = run_study(v, out, options, progress=progress, report_line=lambda line: typer.echo(line, err=True),
                           command=shlex.join(["ridesim", *_command_argv(ctx)]))
    for c in record["conclusions"]:
        verdict = "reproduced" if c["reproduced"] else "not reproduced"
        typer.echo(f"{verdict:>15s} ({c['holds']:2d}/{c['of']:2d}): {c['statement']}")
    typer.echo(f"wrote {out / 'paper_comparison.json'} and {out / 'report.md'}")
    _finish(ctx, out, report)


@app.command("report")
@guarded
def report_cmd(
    folder: Path = typer.Argument(..., help="a run, sweep, optimisation or study folder"),
):
    """HTML report of a result folder: report.html beside its plots/ (exit 2 naming a missing file).

    A study folder also gets the reports of its parts; a part that cannot be read is named and
    the others are still written."""
    from ridesim.report import write_tree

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
def tyre_rig(
    vehicle: str = VehicleOpt,
    set_: list[str] | None = SetOpt,
    tyre: Path | None = TirOpt,
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Virtual tyre test rig at each axle's static load, and every road-following model beside it."""
    from ridesim.plots.tyre_rig import model_comparison_plot, rig_plots
    from ridesim.tyre_study import tyre_study

    v = _vehicle(vehicle, set_, None, tyre)
    with _progress_bar("rig positions") as progress:
        result = tyre_study(v, out, progress=progress, plot=rig_plots, comparison_plot=model_comparison_plot)
    for axle, obstacles in result["comparison"].items():
        typer.echo(f"{axle} static load {result['static_load_n'][axle]:.0f} N: peak / area / width above 5 mm")
        for name in ("cleat_60mm", "cleat_20mm"):
            cells = [f"{m}: {1e3 * r['peak_effective_height_m']:.1f} mm / {1e6 * r['area_m2']:.0f} mm2 / "
                     f"{1e3 * r['width_above_5mm_m']:.0f} mm" for m, r in obstacles[name].items()]
            typer.echo(f"  {name}: " + "; ".join(cells))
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
