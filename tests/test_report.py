"""`ridesim report DIR` and the reports that run, sweep and optimize write: the inputs, the ISO 2631-1
reading per point (per speed for a sweep), figures that exist, static offline HTML, the command line,
and exit 2 naming the missing file with nothing written over."""

from __future__ import annotations

import copy
import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
import typer
from helpers.report_folders import cli, result_folder

from ridesim.errors import InputError
from ridesim.io.manifest import write_manifest
from ridesim.names import POINTS
from ridesim.report import (
    REPORT_FILE,
    detect,
    registered_kinds,
    render_report,
    sub_reports,
    write_report,
    write_reports,
)
from ridesim.report.iso import POINT_LABELS, rows


class Page(HTMLParser):
    """The parts of a page the tests look at."""

    def __init__(self, text: str):
        super().__init__()
        self.images: list[str] = []
        self.links: list[str] = []
        self.tags: set[str] = set()
        self.headers: list[str] = []
        self._in_th = False
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if tag == "img":
            self.images.append(a["src"])
        if tag in ("a", "link") and "href" in a:
            self.links.append(a["href"])
        if tag == "th":
            self._in_th = True
            self.headers.append("")

    def handle_endtag(self, tag):
        if tag == "th":
            self._in_th = False

    def handle_data(self, data):
        if self._in_th:
            self.headers[-1] += data


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return result_folder(tmp_path_factory, "run")


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    return result_folder(tmp_path_factory, "sweep")


@pytest.fixture(scope="module")
def opt_dir(tmp_path_factory):
    return result_folder(tmp_path_factory, "optimisation")


def check_static(folder: Path) -> tuple[str, Page]:
    """report.html of a folder: no scripts, nothing remote, every image a PNG file in the folder."""
    text = (folder / REPORT_FILE).read_text()
    page = Page(text)
    assert "script" not in page.tags and "<script" not in text.lower()
    assert "http://" not in text and "https://" not in text  # nothing fetched or linked off the machine
    for src in page.images:
        assert not src.startswith("/") and ".." not in src, src
        path = folder / src
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", src
    for href in page.links:
        assert href.startswith("#"), href
    return text, page


def test_summary_has_the_iso2631_block(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    block = summary["iso2631"]
    assert list(block) == list(POINTS)
    for point, r in block.items():
        m = summary["points"][point]
        assert r["a_w"] == m["rms"] and r["crest_factor"] == m["crest_factor"]
        assert r["mtvv_ratio"] == pytest.approx(m["mtvv"] / m["rms"])
        assert r["duration_s"] > 0 and r["vdv_ratio"] == pytest.approx(m["vdv"] / (m["rms"] * r["duration_s"] ** 0.25))
        assert r["basic_method_valid"] == (m["crest_factor"] <= 9)
        assert r["method"] in ("basic", "additional (MTVV/VDV)")
        assert r["comfort_band"] and r["comfort_labels"]


def test_run_report_states_inputs_and_the_iso_reading(run_dir, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    assert not (folder / REPORT_FILE).exists()  # made with --no-report
    record = json.loads((folder / "command.json").read_text())
    assert record["command"] == f"ridesim run --no-report --out {run_dir}"
    assert record["argv"] == ["run", "--no-report", "--out", str(run_dir)] and "mujoco" in record["versions"]
    done = cli("report", str(folder))
    assert done.returncode == 0, done.stderr
    text, page = check_static(folder)
    summary = json.loads((folder / "summary.json").read_text())
    for needle in ("baseline", "21300", "1430", "22730", "913", "1097", "209652", "trapezoid", "cam",
                   summary["versions"]["mujoco"], "ridesim run --no-report --out", "ISO 2631-1"):
        assert needle in text, needle
    for point in POINTS:
        r = summary["iso2631"][point]
        assert POINT_LABELS[point] in text and f"{r['a_w']:.3f}" in text and r["comfort_band"] in text
    assert len(page.images) == len(list((folder / "plots").glob("*.png"))) == 4
    # every column of a numeric table carries its unit
    for header in page.headers:
        if any(w in header for w in ("r.m.s.", "MTVV (", "VDV (", "load", "deflection")):
            assert "(" in header and ")" in header, header


def test_sweep_report_has_the_reading_per_speed_and_the_run_figures(sweep_dir):
    text, page = check_static(sweep_dir)
    record = json.loads((sweep_dir / "command.json").read_text())
    assert record["command"].startswith("ridesim sweep --speeds 30,40")
    for sub in ("v030.0kmh", "v040.0kmh"):
        summary = json.loads((sweep_dir / sub / "summary.json").read_text())
        for point in POINTS:
            assert f"{summary['iso2631'][point]['a_w']:.3f}" in text
        assert any(src.startswith(f"{sub}/plots/") for src in page.images)
    assert any(src.startswith("plots/") for src in page.images)
    assert "30 km/h" in text and "40 km/h" in text


def test_optimisation_report(opt_dir):
    text, page = check_static(opt_dir)
    best = json.loads((opt_dir / "best.json").read_text())
    assert "Pareto set" in text and "Compromise design against the baseline" in text
    assert "nsga2" in text and "ridesim optimize --pop 6 --gens 2" in text
    if best["best"] is not None:
        assert f"{best['best']['factors']['front_spring']:.3f}" in text
    assert {Path(s).name for s in page.images} == {p.name for p in (opt_dir / "plots").glob("*.png")}


def test_missing_plot_is_not_referenced(run_dir, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    (folder / "plots" / "psd.png").unlink()
    (folder / "plots" / "wheels.png").write_bytes(b"")  # an empty file is no image either
    write_report(folder)
    _, page = check_static(folder)
    assert sorted(Path(s).name for s in page.images) == ["accelerations.png", "running_rms.png"]


@pytest.mark.parametrize("kind, remove, named", [
    ("run", "summary.json", "summary.json"),
    ("sweep", "sweep.csv", "sweep.csv"),
    ("sweep", "v040.0kmh/summary.json", "v040.0kmh/summary.json"),
    ("optimisation", "best.json", "best.json"),
    ("optimisation", "history.json", "history.json"),
])
def test_missing_file_is_exit_2_naming_it_and_nothing_is_written(kind, remove, named, tmp_path_factory, tmp_path):
    source = result_folder(tmp_path_factory, kind)
    folder = tmp_path / kind
    shutil.copytree(source, folder)
    (folder / REPORT_FILE).write_text("the old report")
    (folder / remove).unlink()
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    done = cli("report", str(folder))
    assert done.returncode == 2
    assert named in done.stderr and "missing" in done.stderr and "Traceback" not in done.stderr
    assert (folder / REPORT_FILE).read_text() == "the old report"
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before


def test_not_a_result_folder(tmp_path):
    (tmp_path / "rig").mkdir()
    (tmp_path / "rig" / "comparison.csv").write_text("a,b\n1,2\n")  # the tyre rig's: not an optimisation
    for folder in (tmp_path / "rig", tmp_path / "absent"):
        done = cli("report", str(folder))
        assert done.returncode == 2 and str(folder) in done.stderr and "Traceback" not in done.stderr
        assert not (folder / REPORT_FILE).exists()


def test_corrupt_csv_is_exit_2(sweep_dir, tmp_path):
    folder = tmp_path / "sweep"
    shutil.copytree(sweep_dir, folder)
    text = (folder / "sweep.csv").read_text()
    (folder / "sweep.csv").write_text(text[: len(text) // 2])
    done = cli("report", str(folder))
    assert done.returncode == 2 and "sweep.csv" in done.stderr and "Traceback" not in done.stderr


def test_registry_detects_each_kind(run_dir, sweep_dir, opt_dir):
    assert [k.name for k in registered_kinds()] == ["study", "optimisation", "sweep", "dyno", "run"]
    assert detect(run_dir).name == "run" and detect(sweep_dir).name == "sweep"
    assert detect(opt_dir).name == "optimisation"
    assert detect(sweep_dir / "v030.0kmh").name == "run"


def test_several_folders_render_what_they_can(run_dir, sweep_dir, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(sweep_dir, broken)
    (broken / "sweep.csv").unlink()
    good = tmp_path / "good"
    shutil.copytree(run_dir, good)
    outcomes = write_reports([good, broken])
    assert outcomes[0].ok and outcomes[0].path == good / REPORT_FILE and outcomes[0].path.is_file()
    assert not outcomes[1].ok and "sweep.csv" in outcomes[1].error and outcomes[1].path is None
    subs = sub_reports([good, broken])
    assert subs[0].kind == "run" and subs[0].context["kind"] == "run" and subs[0].error is None
    assert subs[1].context is None and "sweep.csv" in subs[1].error
    with pytest.raises(InputError, match="sweep.csv"):
        write_report(broken)


def test_old_summary_without_the_block_gets_the_same_reading(run_dir, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    summary = json.loads((folder / "summary.json").read_text())
    old = copy.deepcopy(summary)
    del old["iso2631"]
    assert rows(old, folder) == rows(summary, folder)
    (folder / "summary.json").write_text(json.dumps(old))
    (folder / "manifest.json").unlink()  # an old run folder has no manifest either
    assert f"{summary['iso2631']['front_floor']['a_w']:.3f}" in render_report(folder)


def test_a_folder_holding_a_run_is_not_a_sweep(run_dir, tmp_path):
    shutil.copytree(run_dir, tmp_path / "holder" / "paper_optimum")
    with pytest.raises(InputError, match="not a ridesim result folder"):
        detect(tmp_path / "holder")


def test_command_line_is_rebuilt_from_the_options_given():
    from typer.testing import CliRunner

    from ridesim.cli.support import command_argv as _command_argv

    app = typer.Typer()

    @app.command()
    def cmd(ctx: typer.Context, folder: Path = typer.Argument(...),
            set_: list[str] | None = typer.Option(None, "--set"),
            plots: bool = typer.Option(True, "--plots/--no-plots"),
            rerun: bool = typer.Option(False, "--rerun"),
            speed: float = typer.Option(30.0, "--speed"),
            out: Path = typer.Option(..., "--out")):
        typer.echo(json.dumps(_command_argv(ctx)))

    done = CliRunner().invoke(app, ["--out", "a b", "--set", "x=1", "--no-plots", "--set", "y=2", "--rerun", "DIR"])
    assert done.exit_code == 0, done.output
    argv = json.loads(done.output)
    assert argv[1:] == ["DIR", "--set", "x=1", "--set", "y=2", "--no-plots", "--rerun", "--out", "a b"]


def test_failed_run_reports_the_reason(run_dir, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    summary = json.loads((folder / "summary.json").read_text())
    summary.update(ok=False, error="a tyre lifted off for 0.4 s", points=None, axles=None, objectives=None,
                   constraints=None, iso2631=None)
    (folder / "summary.json").write_text(json.dumps(summary))
    shutil.rmtree(folder / "plots")
    write_manifest(folder)  # as a failed run writes it
    write_report(folder)
    text, page = check_static(folder)
    assert "Run failed" in text and "a tyre lifted off for 0.4 s" in text and page.images == []
