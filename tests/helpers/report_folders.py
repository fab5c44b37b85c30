"""Real result folders for the report tests, made once per test session by the command line and
shared by the test modules (tests copy a folder before changing it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

# kind -> (command-line arguments before --out, the file that marks the folder complete)
COMMANDS = {
    "run": (("run", "--no-report"), "summary.json"),  # no report: the tests write it with `ridesim report`
    "sweep": (("sweep", "--speeds", "30,40", "--jobs", "2"), "report.html"),
    "optimisation": (("optimize", "--pop", "6", "--gens", "2", "--workers", "2"), "report.html"),
}


def cli(*args: str) -> subprocess.CompletedProcess:
    """``python -m ridesim ARGS`` in a subprocess, output captured as text."""
    return subprocess.run([sys.executable, "-m", "ridesim", *args], capture_output=True, text=True)


def result_folder(tmp_path_factory, kind: str) -> Path:
    """The session's folder of this kind (``run``, ``sweep``, ``optimisation``), made on first use."""
    args, marker = COMMANDS[kind]
    folder = tmp_path_factory.getbasetemp() / "report-folders" / kind
    if not (folder / marker).is_file():
        folder.parent.mkdir(parents=True, exist_ok=True)
        done = cli(*args, "--out", str(folder))
        assert done.returncode == 0, done.stderr[-3000:]
    return folder
