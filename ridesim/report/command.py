"""command.json: the command line that wrote a result folder, and the versions it ran with.

Only the command line knows its argv, so ``ridesim run``, ``sweep`` and ``optimize`` call
``record_command`` when they finish; reports read it back with ``read_command``. The record holds
``command`` (the line as typed, shell-quoted), ``argv`` (list), ``cwd`` (relative paths in the
command are relative to it) and ``versions`` (ridesim and the libraries that change its numbers).
"""

from __future__ import annotations

import os
import shlex
from pathlib import Path

from ridesim.io.atomic import write_json_atomic
from ridesim.io.readers import read_json

COMMAND_FILE = "command.json"


def record_command(folder: Path, argv: list[str]) -> Path:
    """Write ``folder/command.json`` for the command ``ridesim argv...``; returns its path."""
    from ridesim.summary import versions

    argv = [str(a) for a in argv]
    path = Path(folder) / COMMAND_FILE
    write_json_atomic(path, {"command": shlex.join(["ridesim", *argv]), "argv": argv, "cwd": os.getcwd(),
                             "versions": versions()})
    return path


def read_command(folder: Path) -> dict | None:
    """The folder's command record, or None where none was written (folders from before it was
    recorded, or made through the Python API); a present but broken file is an InputError."""
    path = Path(folder) / COMMAND_FILE
    if not path.exists():
        return None
    return read_json(path, f"ridesim {COMMAND_FILE}", ("command", "argv"))
