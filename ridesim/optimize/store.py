"""Crash-safe evaluation store: one SQLite file in WAL mode, one row per design.

Every evaluation is committed as soon as it comes back, keyed by the design vector and
everything else that changes its result, so an optimisation killed at any point resumes
without losing or repeating a simulation. Each invocation logs how many simulations it ran.
"""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ridesim.errors import InputError
from ridesim.names import CONSTRAINT_NAMES

COLUMNS = {"evaluations": ["key", "x", "ok", "error", "objectives", "constraints", "wall_s", "created"],
           "sessions": ["id", "started", "finished", "simulations"]}


@dataclass
class Evaluation:
    """One design's result: objectives and constraints, or the reason it failed."""

    key: str
    x: list[float]
    ok: bool
    error: str | None
    objectives: dict[str, float]
    constraints: dict[str, float]
    wall_s: float = 0.0

    @property
    def feasible(self) -> bool:
        """Simulated and within both travel constraints."""
        return self.ok and all(self.constraints[c] <= 0 for c in CONSTRAINT_NAMES)


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _table_of_numbers(v) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and (x is None or _number(x)) for k, x in v.items())


class EvalStore:
    """The evaluation store of one optimisation folder (an existing file is checked first)."""

    def __init__(self, path: Path, must_exist: bool = False):
        self.path = Path(path)
        existed = self.path.exists() and self.path.stat().st_size > 0
        if must_exist and not existed:
            raise InputError(f"{self.path}: missing or empty (the evaluation store of the run to resume)")
        self.session = None
        try:
            self.db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            if existed:
                self._check()
            self._open()
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{self.path}: not a readable ridesim evaluation store ({exc})") from None

    def _check(self) -> None:
        """A truncated, corrupted or foreign database is refused before anything is written."""
        ok = self.db.execute("PRAGMA quick_check").fetchone()[0]
        if ok != "ok":
            raise InputError(f"{self.path}: the evaluation store is corrupted ({ok})")
        for table, cols in COLUMNS.items():
            found = [r[1] for r in self.db.execute(f"PRAGMA table_info({table})").fetchall()]
            if found != cols:
                raise InputError(f"{self.path}: not a ridesim evaluation store (table {table}: {found})")
        rows = self.db.execute("SELECT key, x, ok, error, objectives, constraints, wall_s FROM evaluations")
        for key, x, ok, error, obj, con, wall in rows:
            try:
                x, obj, con = json.loads(x), json.loads(obj), json.loads(con)
            except (TypeError, json.JSONDecodeError, RecursionError):
                raise InputError(f"{self.path}: the evaluation store holds corrupted rows (row {key!r})") from None
            # well-formed JSON of the wrong types (objectives as a string) is refused too, before any write
            bad = [name for name, good in (
                ("key", isinstance(key, str)), ("x", isinstance(x, list) and all(_number(v) for v in x)),
                ("ok", ok in (0, 1)), ("error", error is None or isinstance(error, str)),
                ("objectives", _table_of_numbers(obj)), ("constraints", _table_of_numbers(con)),
                ("wall_s", wall is None or _number(wall))) if not good]
            if bad:
                raise InputError(f"{self.path}: the evaluation store holds a row of the wrong types (row {key!r}: "
                                 f"{', '.join(bad)})")

    def _open(self) -> None:
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS evaluations (key TEXT PRIMARY KEY, x TEXT, ok INTEGER, error TEXT, "
            "objectives TEXT, constraints TEXT, wall_s REAL, created REAL)"
        )
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS sessions (id INTEGER PRIMARY KEY AUTOINCREMENT, started REAL, "
            "finished REAL, simulations INTEGER DEFAULT 0)"
        )

    def begin_session(self) -> None:
        """Count this invocation's simulations from now on (called once the inputs are checked)."""
        self.session = self.db.execute("INSERT INTO sessions (started) VALUES (?)", (time.time(),)).lastrowid

    def get_many(self, keys: list[str]) -> dict[str, Evaluation]:
        """The stored evaluations among ``keys``."""
        out = {}
        for i in range(0, len(keys), 500):
            chunk = keys[i : i + 500]
            rows = self.db.execute(
                f"SELECT key, x, ok, error, objectives, constraints, wall_s FROM evaluations "
                f"WHERE key IN ({','.join('?' * len(chunk))})", chunk).fetchall()
            for key, x, ok, error, obj, con, wall in rows:
                out[key] = Evaluation(key, json.loads(x), bool(ok), error, json.loads(obj), json.loads(con), wall)
        return out

    def put(self, evaluation: Evaluation) -> bool:
        """Store one evaluation (and count it as this session's simulation); False if known."""
        if self.session is None:
            self.begin_session()
        e = asdict(evaluation)
        with self.db:
            cur = self.db.execute(
                "INSERT OR IGNORE INTO evaluations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (e["key"], json.dumps(e["x"]), int(e["ok"]), e["error"], json.dumps(e["objectives"]),
                 json.dumps(e["constraints"]), e["wall_s"], time.time()))
            if cur.rowcount:
                self.db.execute("UPDATE sessions SET simulations = simulations + 1 WHERE id = ?", (self.session,))
        return bool(cur.rowcount)

    def count(self) -> int:
        """Number of stored evaluations."""
        return self.db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]

    def sessions(self) -> list[tuple[int, int]]:
        """(session id, simulations run in it) for every invocation."""
        return self.db.execute("SELECT id, simulations FROM sessions ORDER BY id").fetchall()

    def all(self) -> list[Evaluation]:
        """Every stored evaluation, oldest first."""
        rows = self.db.execute("SELECT key FROM evaluations ORDER BY created").fetchall()
        found = self.get_many([r[0] for r in rows])
        return [found[r[0]] for r in rows]

    def close(self) -> None:
        """Mark this session finished and close the database."""
        if self.session is not None:
            self.db.execute("UPDATE sessions SET finished = ? WHERE id = ?", (time.time(), self.session))
        self.db.close()
