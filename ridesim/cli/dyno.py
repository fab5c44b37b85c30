"""``ridesim dyno``: the virtual dyno of a vehicle's suspension force elements (ridesim.dyno).

Registered on the command line's app by ridesim.cli: a thin command, as every other, over one
library function.
"""

from __future__ import annotations

from pathlib import Path

import typer

from ridesim.cli import support
from ridesim.cli.options import VEHICLE, VehicleOptions, options
from ridesim.cli.support import finish, guarded, progress_bar


@guarded
@options(vehicle=VEHICLE)
def dyno(
    ctx: typer.Context,
    vehicle: VehicleOptions,
    plots: bool = typer.Option(True, "--plots/--no-plots", help="write plots/*.png"),
    report: bool = typer.Option(True, "--report/--no-report", help="write report.html at the end"),
    out: Path = typer.Option(..., "--out", help="output folder"),
):
    """Virtual dyno: each axle's damper (sinusoids at the dyno's peak velocities), spring and stops
    (quasi-static) stroked in MuJoCo with the elements as the car has them, against their inputs."""
    from ridesim.dyno import TOLERANCE, run_dyno
    from ridesim.io.atomic import folder_lock
    from ridesim.io.manifest import write_manifest

    support.checked_out(out, "dyno")
    v = vehicle.load()
    plot = None
    if plots:
        from ridesim.plots.dyno import dyno_plots as plot
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out), progress_bar("dyno axles") as progress:
        result = run_dyno(v, out, plot=plot, progress=progress)
        write_manifest(out)
        finish(ctx, out, report)
    for axle, a in result["axles"].items():
        d = a["damper"]
        elements = [f"damper ({d['kind']}) {100 * max(d['bump']['max_error'], d['rebound']['max_error']):.2g} %",
                    f"spring ({a['spring']['kind']}) {100 * a['spring']['max_error']:.2g} %"]
        elements += [f"{k} {100 * s['max_error']:.2g} % (along the car's path: {100 * s['path']['max_error']:.2g} %)"
                     for k, s in a["stops"].items()]
        elements += [f"{k} {100 * s['max_error']:.2g} %" for k, s in a["compliances"].items()]
        typer.echo(f"{axle} ({a['suspension']}), largest error against the inputs: " + ", ".join(elements))
    verdict = "within" if result["all_within_tolerance"] else "NOT within"
    typer.echo(f"every element {verdict} {100 * TOLERANCE:g} % of its input; wrote {out / 'dyno.json'}")
