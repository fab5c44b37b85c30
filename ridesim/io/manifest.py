"""manifest.json: every file of a result folder with its size and sha256, written last and atomically.

Format (``MANIFEST_FORMAT`` 1)::

    {"format": "ridesim-manifest", "version": 1,
     "files": {"summary.json": {"size": 5120, "sha256": "..."},
               "plots/psd.png": {...}, ...}}

Paths are relative, with ``/``, sorted. Left out: the manifest itself, the folder's ``.lock``,
hidden files (temporaries, a run's moved-aside outputs), symlinks, sub-folders that hold a
manifest of their own (a sweep's run folders), and ``command.json`` (UNLISTED: the command line
writes it after the job, so a re-run with other options rewrites it after the manifest). A file
written into the folder after the manifest (``report.html``, ``replay.rrd``) is not listed and so
not checked.

``verify_file`` checks one file against the manifest of its result folder: a file that is listed
but differs in size or sha256 is an InputError naming the file (silent damage: a flipped digit, a
CSV cut at a row end).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from ridesim.errors import InputError

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "ridesim-manifest"
MANIFEST_VERSION = 1
MANIFEST_MAX_BYTES = 16 * 2**20  # a listing, not data
UNLISTED = frozenset({"command.json"})  # top-level files the command line writes after the job
_SEARCH_UP = 2  # a listed file sits at most this many folders below its manifest (plots/metrics/x.png)


def sha256_file(path: Path) -> tuple[int, str]:
    """Size (bytes) and sha256 (hex) of a file, read in 1 MiB blocks."""
    digest, size = hashlib.sha256(), 0
    with open(path, "rb") as fh:
        while block := fh.read(2**20):
            digest.update(block)
            size += len(block)
    return size, digest.hexdigest()


def _listed(folder: Path) -> list[Path]:
    out = []
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        # hidden folders (moved-aside runs) and folders with their own manifest are not this folder's
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not (here / d).is_symlink()
                         and not (here / d / MANIFEST).exists())
        for name in sorted(files):
            path = here / name
            if name.startswith(".") or path.is_symlink() or (here == folder and (name == MANIFEST or name in UNLISTED)):
                continue
            out.append(path)
    return out


def write_manifest(folder: Path) -> dict:
    """Write ``folder``/manifest.json (see the module), last and atomically; returns its content."""
    from ridesim.io.atomic import write_json_atomic

    folder = Path(folder)
    files = {}
    for path in _listed(folder):
        size, sha = sha256_file(path)
        files[path.relative_to(folder).as_posix()] = {"size": size, "sha256": sha}
    manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "files": files}
    write_json_atomic(folder / MANIFEST, manifest)
    return manifest


def read_manifest(folder: Path) -> dict[str, dict] | None:
    """The ``files`` table of ``folder``/manifest.json, or None where the folder has none. InputError
    naming the manifest when it is not a valid one."""
    from ridesim.io.files import read_regular

    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(read_regular(path, "ridesim manifest.json", MANIFEST_MAX_BYTES).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a valid ridesim manifest.json (truncated or corrupted JSON: {exc})") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not (isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT and isinstance(files, dict)
            and data.get("version") == MANIFEST_VERSION):
        raise InputError(f"{path}: not a ridesim manifest.json (format {MANIFEST_FORMAT!r} "
                         f"version {MANIFEST_VERSION} with a files table)")
    for name, entry in files.items():
        if name.startswith("/") or ".." in name.split("/"):
            raise InputError(f"{path}: entry {name!r} leaves the folder (corrupted)")
        if not (isinstance(entry, dict) and type(entry.get("size")) is int and isinstance(entry.get("sha256"), str)):
            raise InputError(f"{path}: entry {name!r} is not {{size: int, sha256: str}} (corrupted)")
    return files


def verify_file(path: Path) -> None:
    """Check ``path`` against the manifest of its result folder (its own folder or one of the two
    above it); a listed file whose size or sha256 differs is an InputError naming it. Nothing is
    checked where no manifest lists the file."""
    path = Path(path)
    folder = path.parent
    for _ in range(_SEARCH_UP + 1):
        files = read_manifest(folder)
        if files is not None:
            entry = files.get(path.relative_to(folder).as_posix())
            if entry is None:
                return
            size, sha = sha256_file(path)
            if size != entry["size"]:
                raise InputError(f"{path}: {size} bytes, but {folder / MANIFEST} lists {entry['size']}: "
                                 "damaged since it was written")
            if sha != entry["sha256"]:
                raise InputError(f"{path}: its sha256 differs from the one in {folder / MANIFEST}: "
                                 "damaged since it was written")
            return
        if folder.parent == folder:
            return
        folder = folder.parent


def verify_folder(folder: Path) -> None:
    """Check every file listed in ``folder``'s manifest (present, same size and sha256). InputError
    naming the first file that is missing or differs; nothing is checked without a manifest."""
    folder = Path(folder)
    files = read_manifest(folder)
    for name, entry in (files or {}).items():
        path = folder / name
        if not path.is_file() or path.is_symlink():
            raise InputError(f"{path}: listed in {folder / MANIFEST} but missing")
        size, sha = sha256_file(path)
        if (size, sha) != (entry["size"], entry["sha256"]):
            raise InputError(f"{path}: differs from {folder / MANIFEST} (size or sha256): damaged since it was "
                             "written")
