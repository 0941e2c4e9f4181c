"""Atomic file writes: a temporary file in the target folder, renamed over the target when complete,
so no input and no interruption leaves a half-written file behind.

Only a regular file is ever replaced. A symbolic link is written through: the file it points to is
replaced atomically and the link kept (what ``open(path, "w")`` would write, without its half-written
states). Anything else that exists at the path (a folder, a FIFO, a device, a socket) is refused:
renaming over it would destroy it, and a FIFO or a device is never a place to store a result.

A process killed during a write (SIGKILL, a power cut) cannot remove its temporary file. Their
names carry the writer's host and process id, ``.<name>.umdms-<host>-<pid>-<random>.tmp``, so that
the next write into the same folder removes those of writers that are gone, never a live one's.
"""
from __future__ import annotations

import json
import os
import re
import socket
import stat
import tempfile
import zlib
from pathlib import Path
from typing import Any, BinaryIO, Callable

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))

# The temporary files' names: the target's name (shortened, so that the whole stays within the
# 255 bytes a file name may have), this host, this process.
_NAME_KEPT = 64
_TMP_NAME = re.compile(r"\A\..*\.umdms-(?P<host>[0-9a-f]{8})-(?P<pid>[0-9]{1,10})-[a-z0-9_]+\.tmp\Z")


def _host() -> str:
    """This machine, as 8 hex digits: process ids of another host sharing the folder say nothing here."""
    return f"{zlib.crc32(socket.gethostname().encode()):08x}"


def _kind(mode: int) -> str:
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def _target(path: Path) -> Path:
    """``path``, once it is a regular file or nothing yet; ValueError naming it otherwise. A symbolic
    link is refused, not followed: renaming a file over its target would bypass the kernel's
    protection of links in shared folders (fs.protected_symlinks), so a link planted in /tmp could
    make a save replace another file of the user's."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    except OSError as exc:  # a folder we may not look into
        raise ValueError(f"cannot write {path}: {exc.strerror}") from None
    if stat.S_ISLNK(mode):
        raise ValueError(f"cannot write {path}: it is a symbolic link (to {os.readlink(path)}); "
                         "name the file itself")
    if not stat.S_ISREG(mode):
        raise ValueError(f"cannot write {path}: it is {_kind(mode)}, not a regular file")
    return path


def check_writable(path: str | os.PathLike) -> Path:
    """``path``, once its folder exists and is writable and the file is a regular one (not a symbolic
    link) or does not exist yet; ValueError otherwise, naming the path the caller gave (not the
    temporary file)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    target = _target(path)
    if not target.parent.is_dir():
        raise ValueError(f"cannot write {path}: the folder {target.parent} does not exist")
    if not os.access(target.parent, os.W_OK):
        raise ValueError(f"cannot write {path}: the folder {target.parent} is not writable")
    return target


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this host (another user's counts: it is not ours to judge)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (OSError, OverflowError, ValueError):  # PermissionError: it exists; anything else: do not guess
        return True
    return True


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Removes the temporary files of atomic_write in ``folder`` whose writer, on this host, is gone;
    returns them. Files of a live process, of this one, of another host or of other naming stay."""
    host, me, removed = _host(), os.getpid(), []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _TMP_NAME.match(entry.name)
        if m is None or m["host"] != host or int(m["pid"]) == me or _alive(int(m["pid"])):
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:  # removed meanwhile by another writer, or not ours to remove
            pass
    return removed


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Calls ``write`` on a temporary file beside the target (see check_writable) and renames it over
    the target once complete; returns ``path`` as given. A replaced file keeps its permissions, a new
    one gets the usual ones (0666 less the umask). Raises ValueError for a path that cannot be a file
    and OSError naming ``path`` where the system refuses (permissions, a full disk, a read-only file
    system)."""
    target = check_writable(path)
    path = Path(path)
    remove_stale_temporaries(target.parent)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    prefix = f".{target.name[:_NAME_KEPT]}.umdms-{_host()}-{os.getpid()}-"
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=prefix, suffix=".tmp")
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write {path}: {exc.strerror}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)  # mkstemp makes 0600
        os.replace(tmp, target)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OSError(exc.errno, f"cannot write {path}: {exc.strerror}") from exc
        raise
    return path


def write_json(path: str | os.PathLike, data: Any, allow_nan: bool = False) -> Path:
    """``data`` as indented JSON, atomically (atomic_write); numpy scalars as floats. ``allow_nan``:
    NaN and ±inf written as Python's JSON reads them back (not standard JSON); else ValueError."""
    text = json.dumps(data, indent=2, default=float, allow_nan=allow_nan) + "\n"
    return atomic_write(path, lambda fh: fh.write(text.encode()))
