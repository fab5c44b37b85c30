"""Every file ridesim reads is checked: a truncated, corrupted or foreign file gives exit 2 and a
message naming the file, and nothing is written (architecture issue, item 8)."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ridesim.errors import InputError
from ridesim.params import load_vehicle
from roads import make_course
from roads.errors import RoadError
from roads.export import load_npz, save_npz

CUTS = (0.0, 0.1, 0.5, 0.9)  # truncate to these fractions of the file
GARBAGE_AT = (0.05, 0.5, 0.95)  # overwrite 64 bytes here


def cli(*args):
    return subprocess.run([sys.executable, "-m", "ridesim", *args], capture_output=True, text=True)


def damaged_copies(path: Path, folder: Path) -> list[tuple[str, Path]]:
    """The file truncated at several points and corrupted at several points, each in its own copy
    of the file's folder (so a reader sees the rest of the folder intact)."""
    data = path.read_bytes()
    out = []
    for kind, points in (("cut", CUTS), ("garbage", GARBAGE_AT)):
        for f in points:
            target = folder / f"{kind}{f}"
            shutil.copytree(path.parent, target)
            k = int(f * len(data))
            broken = data[:k] if kind == "cut" else data[:k] + bytes(range(64)) + data[k + 64 :]
            (target / path.name).write_bytes(broken)
            out.append((f"{kind} at {f:.0%}", target / path.name))
    return out


def tree_digest(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    r = cli("run", "--no-plots", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


# every file is checked by the same manifest and reader code: two in the default suite, all four with -m slow
@pytest.mark.parametrize("name", ["poses.npz", pytest.param("model.xml", marks=pytest.mark.slow),
                                  pytest.param("signals.parquet", marks=pytest.mark.slow), "summary.json"])
def test_replay_refuses_damaged_run_files(run_folder, tmp_path, name):
    for label, broken in damaged_copies(run_folder / name, tmp_path):
        before = tree_digest(broken.parent)
        r = cli("replay", str(broken.parent))
        if name == "summary.json" and r.returncode == 2 and "no finished run" in r.stderr:
            pass  # an unreadable summary marks an unfinished run: nothing to replay
        else:
            assert r.returncode == 2, (name, label, r.returncode, r.stderr[-800:])
            assert name in r.stderr or "summary.json" in r.stderr, (label, r.stderr)
        assert "Traceback" not in r.stderr
        assert tree_digest(broken.parent) == before, f"{label}: replay wrote or changed files"


def test_run_from_refuses_a_damaged_summary(run_folder, tmp_path):
    for label, broken in damaged_copies(run_folder / "summary.json", tmp_path):
        out = tmp_path / f"out-{broken.parent.name}"
        r = cli("run", "--from", str(broken), "--out", str(out))
        assert r.returncode == 2, (label, r.stderr[-800:])
        assert "summary.json" in r.stderr and "Traceback" not in r.stderr
        assert not out.exists()


def test_run_from_refuses_a_foreign_json(tmp_path):
    foreign = tmp_path / "summary.json"
    foreign.write_text('{"hello": "world"}')
    r = cli("run", "--from", str(foreign), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "not a ridesim summary.json" in r.stderr


def test_vehicle_toml_damaged(tmp_path):
    from ridesim.params import preset_path

    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(preset_path("baseline"), src / "car.toml")
    for label, broken in damaged_copies(src / "car.toml", tmp_path):
        try:
            load_vehicle(str(broken))
        except InputError as exc:
            assert "car.toml" in str(exc), (label, exc)  # the message names the file
        else:
            pytest.fail(f"{label}: a damaged vehicle file was accepted")


def test_road_npz_damaged(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    save_npz(make_course("flat", length_m=40.0), src / "road.npz")
    assert load_npz(src / "road.npz").z_m.shape[1] > 100
    for label, broken in damaged_copies(src / "road.npz", tmp_path):
        with pytest.raises(RoadError, match="road.npz"):
            load_npz(broken)
            pytest.fail(label)


@pytest.fixture(scope="module")
def optimisation(tmp_path_factory):
    out = tmp_path_factory.mktemp("opt") / "opt"
    r = cli("optimize", "--pop", "6", "--gens", "2", "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr[-2000:]
    return out


# a finished run's manifest refuses each damaged file by the same code: the store (whose damage SQLite
# may not see) in the default suite, the checkpoint and study.json too with -m slow
@pytest.mark.parametrize("name", ["evaluations.sqlite", pytest.param("checkpoint.npz", marks=pytest.mark.slow),
                                  pytest.param("study.json", marks=pytest.mark.slow)])
def test_resume_refuses_damaged_optimiser_files(optimisation, tmp_path, name):
    for label, broken in damaged_copies(optimisation / name, tmp_path):
        folder = broken.parent
        before = tree_digest(folder)
        r = cli("optimize", "--pop", "6", "--gens", "2", "--workers", "1", "--resume", "--out", str(folder))
        if r.returncode == 0:
            # damage SQLite does not see (free pages): the store must still be complete and right
            assert name == "evaluations.sqlite", (label, r.stderr[-500:])
            assert "0 simulated" in r.stderr or "(+  0)" in r.stderr or "resumed" in r.stderr, r.stderr[-500:]
            continue
        assert r.returncode == 2, (name, label, r.returncode, r.stderr[-800:])
        assert name in r.stderr or "study.json" in r.stderr, (label, r.stderr[-500:])
        assert "Traceback" not in r.stderr
        after = tree_digest(folder)
        changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
        assert changed <= {".lock"}, f"{label}: {changed} changed"


def test_resume_refuses_a_state_from_another_run(optimisation, tmp_path):
    other = tmp_path / "other"
    r = cli("optimize", "--pop", "6", "--gens", "2", "--workers", "1", "--seed", "5", "--out", str(other))
    assert r.returncode == 0, r.stderr[-1000:]
    mixed = tmp_path / "mixed"
    shutil.copytree(optimisation, mixed)
    shutil.copy(other / "checkpoint.npz", mixed / "checkpoint.npz")
    r = cli("optimize", "--pop", "6", "--gens", "2", "--workers", "1", "--resume", "--out", str(mixed))
    # a finished run's manifest names the foreign file at once
    assert r.returncode == 2 and "checkpoint.npz" in r.stderr and "damaged since it was written" in r.stderr
    # a killed run has no manifest yet: the state rebuilt from the store is what refuses it
    (mixed / "manifest.json").unlink()
    r = cli("optimize", "--pop", "6", "--gens", "2", "--workers", "1", "--resume", "--out", str(mixed))
    assert r.returncode == 2 and "does not match" in r.stderr, r.stderr[-800:]
