"""Atomic file writes and folder locks (a killed writer never leaves a complete-looking half file)."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ridesim.errors import InputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()  # read once, at import: os.umask is process-wide, not safe to toggle in threads


def _atomic(path: Path, write: Callable[[Path], None]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # keep the real suffix last: writers such as matplotlib pick the format from it
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        write(Path(tmp))
        # mkstemp makes the file 0600; give it the mode a plain open() would (reports are shared)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)  # atomic on POSIX within one file system
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class folder_lock:
    """Exclusive lock on an output folder: a second job on the same folder is refused."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".lock"

    def __enter__(self):
        import fcntl

        self.fh = open(self.path, "w")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.close()
            raise InputError(f"--out {self.path.parent}: another ridesim job is using this folder") from None
        return self

    def __exit__(self, *exc):
        import fcntl

        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


def remove_stale_temporaries(folder: Path) -> None:
    """Remove the temporary files of a writer that was killed."""
    for stale in Path(folder).glob(".*.tmp*"):
        stale.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str) -> None:
    """Write a text file atomically."""
    _atomic(path, lambda p: p.write_text(text))


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON (numpy values converted) atomically."""
    _atomic(path, lambda p: p.write_text(json.dumps(data, indent=2, default=_json_default) + "\n"))


def write_bytes_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Atomic write through a callback that writes a file at the given temporary path."""
    _atomic(path, write)


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_npz_atomic(path: Path, arrays: dict) -> None:
    """A compressed .npz of named arrays."""
    import numpy as np

    _atomic(path, lambda p: np.savez_compressed(p, **arrays))
