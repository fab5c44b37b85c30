"""The machine's answers as input errors: output locations checked before any work, write
failures worded, input files read only from regular files within a size bound, and paths kept
inside their result folder.

Everything here raises ``ridesim.errors.InputError`` (exit 2) naming the path and the reason.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

from ridesim.errors import InputError

NAME_MAX_BYTES = 255  # one path component (ext4, xfs, btrfs, tmpfs: NAME_MAX)
PATH_MAX_BYTES = 4095  # a whole path (PATH_MAX less its NUL)


def os_error(path: Path | str, exc: OSError, doing: str = "cannot write") -> InputError:
    """An OSError of the machine (full disk, read-only file system, no permission, ...) as an
    InputError naming the path and the reason in words."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    hint = {errno.ENOSPC: " (the disk is full)", errno.EDQUOT: " (the disk quota is used up)",
            errno.EROFS: " (a read-only file system)"}.get(exc.errno or 0, "")
    return InputError(f"{path}: {doing}: {reason}{hint}")


def check_name_lengths(path: Path | str, what: str = "--out") -> None:
    """Refuse a path with a component over 255 bytes or a whole path over 4095 bytes."""
    raw = os.fsencode(str(path))
    if len(os.fsencode(os.path.abspath(path))) > PATH_MAX_BYTES:
        raise InputError(f"{what} {path}: the path is longer than {PATH_MAX_BYTES} bytes")
    for part in raw.split(b"/"):
        if len(part) > NAME_MAX_BYTES:
            shown = part[:40].decode(errors="replace") + "..."
            raise InputError(f"{what} {path}: the name {shown!r} is {len(part)} bytes long; the file system "
                             f"allows {NAME_MAX_BYTES} bytes per name")


def check_output_dir(path: Path | str, what: str = "--out") -> Path:
    """Check an output folder before any work: its names fit the file system, it is a folder or can
    be made (every existing parent is a folder), and it is writable (probed by creating and removing
    a file, which also catches a read-only file system and root on a read-only mount). Makes
    nothing; returns the path. InputError naming the path and the reason."""
    path = Path(path)
    check_name_lengths(path, what)
    probe = path
    while True:
        try:
            st = probe.stat()
        except FileNotFoundError:
            if probe.is_symlink():  # a dangling link: mkdir would fail on it
                raise InputError(f"{what} {path}: {probe} is a symlink to nothing") from None
            if probe.parent == probe:
                raise InputError(f"{what} {path}: no existing folder above it") from None
            probe = probe.parent
            continue
        except NotADirectoryError:
            probe = probe.parent
            continue
        except OSError as exc:
            raise os_error(path, exc, f"{what}: cannot inspect {probe}") from None
        if not stat.S_ISDIR(st.st_mode):
            where = "is a file" if probe == path else f"sits under {probe}, which is not a folder"
            raise InputError(f"{what} {path}: {where}; expected a folder")
        break
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".ridesim-probe.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        made = "" if probe == path else f" (its folder {probe} cannot take it)"
        raise os_error(path, exc, f"{what}: not writable{made}") from None
    return path


def check_output_file(path: Path | str, what: str = "--save") -> Path:
    """Check an output file before any work: not a folder, and its folder passes
    ``check_output_dir``. Returns the path."""
    path = Path(path)
    check_name_lengths(path, what)
    if path.is_dir():
        raise InputError(f"{what} {path}: is a folder; expected a file name")
    check_output_dir(path.parent, what)
    return path


def read_regular(path: Path | str, what: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``: a FIFO, a device (/dev/zero), a socket
    or a folder is refused without being read, and so is a larger file. InputError naming the file
    and the bound."""
    path = Path(path)
    try:
        # O_NONBLOCK: a FIFO swapped in after the check must not hang the open
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise os_error(path, exc, f"cannot read this {what}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = {stat.S_IFIFO: "a FIFO", stat.S_IFCHR: "a device", stat.S_IFBLK: "a device",
                    stat.S_IFSOCK: "a socket", stat.S_IFDIR: "a folder"}.get(stat.S_IFMT(st.st_mode), "not a file")
            raise InputError(f"{what} {path}: cannot read it: it is {kind}, not a regular file (only regular "
                             "files are read; nothing was read)")
        if st.st_size > max_bytes:
            raise InputError(f"{what} {path}: is {st.st_size} bytes, over the bound of {max_bytes} bytes")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(max_bytes + 1)  # a file growing while read stays bounded too
    except OSError as exc:
        raise os_error(path, exc, f"cannot read this {what}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise InputError(f"{what} {path}: is over the bound of {max_bytes} bytes")
    return data


def inside(folder: Path | str, path: Path | str, what: str = "result") -> Path:
    """``path`` if it stays inside ``folder`` once symlinks are followed; InputError otherwise (a
    symlink that leaves a result folder is neither read nor written through)."""
    folder, path = Path(folder), Path(path)
    real_folder = os.path.realpath(folder)
    real = os.path.realpath(path)
    if real != real_folder and not real.startswith(real_folder.rstrip("/") + "/"):
        raise InputError(f"{path}: a symlink out of the {what} folder {folder} (to {real}); refused")
    return path


# what each command writes, by a file that only it writes (the most specific first)
RESULT_MARKERS = (
    ("paper_comparison.json", "study"),
    ("study.json", "optimisation"),
    ("sweep.csv", "sweep"),
    ("comparison.json", "tyre rig"),
    ("dyno.json", "dyno"),
    ("summary.json", "run"),
    ("signals.parquet", "run"),
    ("vehicle.json", "model"),
    ("road.npz", "road"),
    ("linear.json", "linear model"),
)


def result_kind(folder: Path | str) -> tuple[str, str] | None:
    """(kind, marker file) of the result a folder holds, or None for a folder without one."""
    folder = Path(folder)
    for marker, kind in RESULT_MARKERS:
        if (folder / marker).exists():
            return kind, marker
    return None


def check_result_kind(folder: Path | str, kind: str, what: str = "--out") -> None:
    """Refuse a folder that holds another kind of result than ``kind`` (a run written into an
    optimisation's folder, a model into a run's): exit 2 naming what is there."""
    held = result_kind(folder)
    if held is not None and held[0] != kind:
        def article(word: str) -> str:
            return "an" if word[0] in "aeiou" else "a"

        raise InputError(f"{what} {folder}: holds {article(held[0])} {held[0]} result ({held[1]}), not "
                         f"{article(kind)} {kind}; choose another folder")
