"""Killing an optimisation mid-run for the crash-safety tests: count the evaluations its store
has committed (read-only, while it writes) and SIGKILL its whole process group once enough are in."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import time
from pathlib import Path


def stored_evaluations(db: Path) -> int:
    """Evaluations committed to the store ``db`` (0 while it does not exist or is locked)."""
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def kill_after(cmd: list[str], db: Path, evaluations: int, timeout_s: float = 120.0) -> int:
    """Start ``cmd``, SIGKILL it (and its workers) once ``db`` holds ``evaluations``; returns how
    many were stored when it died."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + timeout_s
    while stored_evaluations(db) < evaluations and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return stored_evaluations(db)
