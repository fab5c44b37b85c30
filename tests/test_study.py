"""ridesim study: the paper's table read as documented, conclusions checked, one command end to end."""

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ridesim.cli import app
from ridesim.study import compare, paper


def _objectives(scale=1.0, **over):
    base = {f"f{i}": scale * v for i, v in enumerate([2.6, 5.6, 2.1, 4.4, 4.2, 6.9, 3.3, 5.4], 1)}
    base.update(f9=0.24, f10=0.35, f11=0.010, f12=0.013)
    base.update(over)
    return base


def test_table3_reading_by_location():
    """Printed rows 1-8 go to f1, f3, f2, f4, f5, f7, f6, f8 (local then global by location)."""
    read = {name: row[1:] for name, row in zip(paper.TABLE3_READING, paper.TABLE3_PRINTED)}
    assert read["f1"][:2] == (0.094, 0.081)
    assert read["f3"][:2] == (0.071, 0.068)
    assert read["f2"][:2] == (0.167, 0.141)
    assert read["f8"][:2] == (0.183, 0.167)
    # the reading makes the paper's own text true: local > global and rear > front at every point
    for local, glob in compare.LOCAL_GLOBAL:
        assert read[local][0] > read[glob][0]
    for rear, front in compare.REAR_FRONT:
        assert read[rear][0] > read[front][0]
    factors = paper.paper_optimum_factors()
    assert factors["front_damper"] == pytest.approx(1 - 0.3642, abs=1e-3)


def test_table3_units_and_ratios():
    """Comfort rows in g with a ratio, loads as ratios with kN beside, deflections without a ratio."""
    rows = compare.table3(_objectives(), _objectives(0.9), {"front": 3000.0, "rear": 2000.0})
    assert [r["objective"] for r in rows] == paper.TABLE3_READING
    f1 = rows[0]
    assert f1["ours_before"] == pytest.approx(2.6 / paper.G0)
    assert f1["ratio_before"] == pytest.approx(2.6 / paper.G0 / 0.094)
    assert f1["ours_change_percent"] == pytest.approx(-10.0)
    f9 = rows[8]
    assert f9["ratio_before"] == pytest.approx(0.24 / 0.248) and f9["ours_before_kn"] == pytest.approx(0.72)
    assert rows[10]["ratio_before"] is None and rows[10]["kind"] == "deflection"


def test_conclusion_checks():
    """Verdicts count the comparisons that hold; a mechanism is kept only where one fails."""
    rising = {30.0: _objectives(1.0), 40.0: _objectives(1.1), 50.0: _objectives(1.2), 60.0: _objectives(1.3)}
    verdict = compare.speed_trend(rising, "mechanism")
    assert verdict["reproduced"] and verdict["holds"] == verdict["of"] == 24 and verdict["mechanism"] is None
    falling = dict(rising)
    falling[60.0] = _objectives(1.1)
    verdict = compare.speed_trend(falling, "shorter pulse")
    assert not verdict["reproduced"] and verdict["holds"] == 16 and verdict["mechanism"] == "shorter pulse"
    assert compare.local_vs_global(_objectives())["reproduced"]
    assert not compare.rear_vs_front(_objectives(f1=9.0))["reproduced"]
    base = _objectives()
    factors = {"front_damper": {2.0: _objectives(1.2)}, "rear_damper": {2.0: _objectives(0.9)}}
    verdict = compare.factor_effect("damper", base, factors, ["front_damper", "rear_damper"], False, False, "m")
    assert verdict["holds"] == 8 and verdict["of"] == 16 and not verdict["reproduced"]
    best = {"best": {"change_percent": {**{f"f{i}": -10.0 for i in range(1, 9)}, "f9": 7.0, "f10": 20.0},
                     "factors": {"front_spring": 0.8, "rear_spring": 0.9, "front_damper": 0.6, "rear_damper": 1.1}}}
    comfort, loads, params = compare.optimum_checks(best)
    assert comfort["reproduced"] and (loads["holds"], loads["of"]) == (1, 2) and params["holds"] == 3
    assert all(not c["reproduced"] for c in compare.optimum_checks(None))


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "study"
    result = CliRunner().invoke(app, ["study", "--quick", "--jobs", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_study_quick_end_to_end(quick_study):
    """One command runs the whole study at the quick scale: paper_comparison.json, report.md, report.html."""
    out = quick_study
    record = json.loads((out / "paper_comparison.json").read_text())
    assert record["quick"] and record["optimisation"]["population"] == 20
    assert [c["key"] for c in record["conclusions"]] == list(paper.CONCLUSIONS)
    assert len(record["table3"]) == 12 and all(r["ours_before"] is not None for r in record["table3"])
    for c in record["conclusions"]:
        assert c["reproduced"] or c["mechanism"], c  # a disagreement names its mechanism
    md = (out / "report.md").read_text()
    assert "not a printed fact" in md and "f (g)" in md
    assert (out / "plots" / "factors_rear_seat_rail.png").stat().st_size > 10_000
    assert (out / "plots" / "running_rms_30kmh.png").stat().st_size > 10_000
    html = (out / "report.html").read_text()
    assert "reproduced" in html and "Table 3 side by side" in html and 'href="optimisation/report.html"' in html
    for part in ("speeds", "optimisation", "paper_optimum", "factors/rear_damper", "tyre_models/point"):
        assert (out / part / "report.html").exists(), part
    command = json.loads((out / "command.json").read_text())
    assert command["argv"][:2] == ["study", "--quick"]


def test_study_report_names_a_missing_file_and_renders_the_rest(quick_study, tmp_path):
    """A study that lost one run's summary.json: exit 2 naming it; the other parts' reports are written."""
    out = tmp_path / "copy"
    shutil.copytree(quick_study, out)
    (out / "speeds" / "v040.0kmh" / "summary.json").unlink()
    for html in out.rglob("report.html"):
        html.unlink()
    result = CliRunner().invoke(app, ["report", str(out)])
    assert result.exit_code == 2
    assert "v040.0kmh/summary.json" in result.output and "Traceback" not in result.output
    assert (out / "optimisation" / "report.html").exists()
    assert (out / "factors" / "front_spring" / "report.html").exists()
    assert not (out / "report.html").exists() and not (out / "speeds" / "report.html").exists()


def test_study_with_a_variant_sets_the_conclusions_side_by_side(quick_study, tmp_path):
    """--variant runs the same study of a second car into variant/ (here the same preset, its
    runs and optimisation already there: reused) and sets the conclusions side by side."""
    out = tmp_path / "with_variant"
    shutil.copytree(quick_study, out)
    shutil.copytree(quick_study, out / "variant")
    result = CliRunner().invoke(app, ["study", "--quick", "--jobs", "2", "--variant", "baseline", "--out", str(out)])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "paper_comparison.json").read_text())
    variant = record["variant"]
    assert variant["vehicle"] == "baseline" and variant["folder"] == record["folders"]["variant"] == "variant"
    assert [c["key"] for c in variant["conclusions"]] == list(paper.CONCLUSIONS)
    mine = {c["key"]: c for c in record["conclusions"]}
    theirs = {c["key"]: c for c in json.loads((out / "variant" / "paper_comparison.json").read_text())["conclusions"]}
    for c in variant["conclusions"]:
        for side, source in (("this", mine), ("variant", theirs)):
            assert c[side] == {k: source[c["key"]][k] for k in ("reproduced", "holds", "of", "numbers")}
    assert variant["best_factors"] == record["optimisation"]["best_factors"]  # the same car, the same optimum
    md = (out / "report.md").read_text()
    assert "## The variant `baseline` beside it" in md and "`baseline` (variant/)" in md
    html = (out / "report.html").read_text()
    assert 'id="variant"' in html and 'href="variant/report.html"' in html
    assert (out / "variant" / "report.html").exists()
    bad = CliRunner().invoke(app, ["study", "--quick", "--variant", "nosuch", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "--variant nosuch" in bad.output and not (tmp_path / "bad").exists()


@pytest.mark.browser
def test_study_report_opens_cleanly_in_chromium(quick_study, tmp_path):
    """The study page in headless chromium: no console error, every figure decoded; the screenshot
    is kept as tests/artifacts/report_study.png."""
    from helpers.browser import chromium, chromium_or_skip, open_page

    executable = chromium_or_skip()
    with chromium(executable) as browser:
        page = open_page(browser, (quick_study / "report.html").as_uri())
    artifacts = Path(__file__).resolve().parent / "artifacts"
    artifacts.mkdir(exist_ok=True)
    (artifacts / "report_study.png").write_bytes(page.screenshot_png)
    assert page.console_errors == [] and page.exceptions == [] and page.remote_requests == []
    assert len(page.images) >= 6
    assert [i["src"] for i in page.images if not i["complete"] or i["naturalWidth"] == 0] == []
    assert page.title.startswith("Study:")
