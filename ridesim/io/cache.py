"""A per-user cache of deterministic precomputations that cost seconds (the ring's force map of
an obstacle): one .npz per key, shared by every process of a sweep or an optimisation.

Where: ``$RIDESIM_CACHE_DIR``, else ``$XDG_CACHE_HOME/ridesim``, else ``~/.cache/ridesim``;
``RIDESIM_CACHE_DIR=off`` turns it off. The file holds its full key, so a hash collision or a
stale entry is recomputed, never used; a process that finds the entry being computed waits for
it (a lock per entry); a cache that cannot be read or written is skipped silently (the
computation is the same without it).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

CACHE_ENV = "RIDESIM_CACHE_DIR"
KEY_FIELD = "__key__"


def cache_dir() -> Path | None:
    """The cache folder, or None when it is off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in ("", "off", "none", "0") else Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ridesim"


def _load(path: Path, key: str) -> dict | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            if KEY_FIELD not in z.files or str(z[KEY_FIELD]) != key:
                return None
            return {name: z[name] for name in z.files if name != KEY_FIELD}
    except (OSError, ValueError, KeyError):
        return None


def cached(kind: str, key: str, compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """``compute()`` (a dict of arrays), or its stored result under ``key`` (a string that names
    everything the result depends on)."""
    folder = cache_dir()
    if folder is None:
        return compute()
    path = folder / kind / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz"
    found = _load(path, key)
    if found is not None:
        return found
    try:
        import fcntl

        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path.with_suffix(".lock"), "a+")
    except OSError:
        return compute()
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another process computing it: wait, then read its result
        found = _load(path, key)
        if found is not None:
            return found
        result = compute()
        tmp = None
        try:
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp.npz")
            os.close(fd)
            np.savez_compressed(tmp, **result, **{KEY_FIELD: np.array(key)})
            os.replace(tmp, path)
        except OSError:  # a full or read-only disk: the result stands without the cache
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
        return result
