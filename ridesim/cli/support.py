"""What every command shares: exit codes without tracebacks, progress bars, the command record
and the report at the end."""

from __future__ import annotations

import textwrap
from functools import wraps
from pathlib import Path

import typer

from ridesim.errors import InputError, RunFailed


def fail(message: str, code: int) -> None:
    """Print ``error: message`` on stderr and exit with ``code``."""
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
            fail(str(exc), 2)
        except RunFailed as exc:
            fail(str(exc), 1)

    return wrapper


class progress_bar:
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


def progress_lines(event) -> None:
    """The optimiser's progress as lines on stderr, none wider than 80 columns (a stage line is
    formatted to fit: ridesim.optimize.driver.Progress; a note is wrapped)."""
    for line in textwrap.wrap(str(event), 80) or [""]:
        typer.echo(line, err=True)


def command_argv(ctx: typer.Context) -> list[str]:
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


def write_report(out: Path) -> Path | None:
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


def finish(ctx: typer.Context, out: Path, report: bool) -> None:
    """Record the command line in out/command.json and, unless --no-report, write report.html."""
    from ridesim.report.command import record_command

    record_command(out, command_argv(ctx))
    if report:
        write_report(out)


def checked_out(path: Path, kind: str | None = None) -> Path:
    """The output folder, checked before any work (ridesim.io.files.check_output_dir), and
    refused if it holds another kind of result than ``kind``."""
    from ridesim.io.files import check_output_dir, check_result_kind

    check_output_dir(path)
    if kind is not None:
        check_result_kind(path, kind)
    return path


def with_units(job, units: str):
    """The run job with its plots' acceleration units (m/s2 or g), checked."""
    from dataclasses import replace

    from ridesim.names import ACCELERATION_UNITS as UNITS  # not the plots: no matplotlib for --no-plots

    if units not in UNITS:
        raise InputError(f"--units {units!r}: allowed {', '.join(UNITS)}")
    return replace(job, units=units)


def echo_vehicle(car, report: dict) -> None:
    """What ``ridesim model`` prints of a built car (its vehicle.json ``report``)."""
    m = car.model
    typer.echo(f"{car.vehicle.name}: nq={m.nq} nv={m.nv} nu={m.nu}, total mass "
               f"{report['masses_kg']['total_model']:.1f} kg, ride height error "
               f"{1000 * report['ride_height_error_m']:.2f} mm")
    for axle, a in report["axles"].items():
        loads = ", ".join(f"{c} {f:.0f} N" for c, f in a["static_corner_load_model_n"].items())
        typer.echo(f"  {axle} ({a['suspension']}): wheel rate {a['wheel_rate_n_per_m']:.0f} N/m (ratio "
                   f"{a['spring_ratio']:.3f}), wheel damping {a['wheel_damping_n_s_per_m']:.0f} "
                   f"N s/m, static loads {loads}")


def warn(summaries: list[dict]) -> None:
    """On stderr, wrapped to 80 columns: the runs' notes (summary.json ``notes``, each once) and a
    warning for an axle whose suspension travelled beyond its travel limit (the rigid limit is a
    last stop, not a bump stop: the run's numbers there are not a car's)."""
    lines = [f"note: {n}" for s in summaries for n in s.get("notes") or []]
    for s in summaries:
        for axle, a in (s.get("axles") or {}).items():
            if a["susp_defl_max_m"] > a["limit_travel_m"]:
                lines.append(f"warning: {s.get('label') or s['speed_kmh']}: the {axle} suspension travelled "
                             f"{1000 * a['susp_defl_max_m']:.1f} mm, beyond its {1000 * a['limit_travel_m']:.0f} mm "
                             "travel limit")
    for line in dict.fromkeys(lines):
        typer.echo(textwrap.fill(line, 80, subsequent_indent="  "), err=True)


def echo_rig(result: dict) -> None:
    """What ``ridesim tyre-rig`` prints: per axle, every model's effective height of two cleats."""
    for axle, obstacles in result["comparison"].items():
        typer.echo(f"{axle} static load {result['static_load_n'][axle]:.0f} N: peak / area / width above 5 mm")
        for name in ("cleat_60mm", "cleat_20mm"):
            cells = [f"{m}: {1e3 * r['peak_effective_height_m']:.1f} mm / {1e6 * r['area_m2']:.0f} mm2 / "
                     f"{1e3 * r['width_above_5mm_m']:.0f} mm" for m, r in obstacles[name].items()]
            typer.echo(f"  {name}: " + "; ".join(cells))


def echo_indicator(summary: dict) -> None:
    """What ``ridesim optimize`` prints of its best.json before the report: the hypervolume and,
    for a three-stage run, the largest difference between the tiers."""
    hv = summary["indicator"]
    if hv["hypervolume"] is not None:
        typer.echo(f"hypervolume {hv['hypervolume']:.4g} +- {hv['standard_error']:.2g} ({hv['points']} designs inside "
                   f"{hv['reference']} x the baseline; Pareto set {hv['pareto_set_hypervolume']:.4g})")
    tiers = summary.get("tiers")
    if tiers is not None:
        diff = tiers["max_relative_difference"]
        worst = "-" if diff["overall"] is None else f"{100 * diff['overall']:.2f} % ({diff['overall_objective']})"
        typer.echo(f"{tiers['designs_on_both']} designs re-evaluated on the {tiers['result']['suspension_model']} "
                   f"(the results); largest difference from the {tiers['explore']['suspension_model']} tier {worst}")


def echo_compromise(summary: dict, out: Path) -> None:
    """The compromise design and how it compares with the baseline (RunFailed if there is none)."""
    best = summary["best"]
    if best is None:
        raise RunFailed("no feasible design found (see best.json)")
    typer.echo("compromise design: " + ", ".join(f"{k} x{v:.3f}" for k, v in best["factors"].items()))
    typer.echo("change vs baseline: " + ", ".join(f"{k} {v:+.1f} %" for k, v in best["change_percent"].items()))
    typer.echo(f"{'dominates' if best['dominates_baseline'] else 'trades off against'} the baseline; "
               f"{summary['feasible_pareto_size']} feasible Pareto designs; wrote {out}")
