"""Atomic file writes: write to a temporary file in the same folder, fsync, then rename."""
from __future__ import annotations

import json
import os
import tempfile
from typing import Callable


def atomic_write(path: str | os.PathLike, write: Callable[[object], None], mode: str = "w") -> None:
    """Call write(fh) on a temporary file next to `path`, then rename it over `path`.

    A reader sees either the old file or the whole new one; on any error nothing is left behind.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file ordinary permissions
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": "\n"})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write(path, lambda fh: fh.write(text))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    atomic_write(path, lambda fh: fh.write(data), mode="wb")


def atomic_write_json(path: str | os.PathLike, obj, indent: int | None = 1) -> None:
    """JSON with `indent` (None: one compact line)."""
    seps = (",", ":") if indent is None else (",", ": ")
    atomic_write_text(path, json.dumps(obj, indent=indent, separators=seps) + "\n")


# --------------------------------------------------------------------------- whole folders
def _exchange(a: str, b: str) -> bool:
    """Swap two paths in one step (Linux renameat2 RENAME_EXCHANGE); False where the system has no
    such call, so the caller falls back to two renames."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the file system cannot exchange
        return False
    raise OSError(err, os.strerror(err), b)


def swap_in(staging: str | os.PathLike, folder: str | os.PathLike) -> None:
    """Make the complete folder `staging` become `folder`, replacing what was there as a whole: a
    reader (or a kill at any moment) sees either the old folder or the new one, never a mixture.
    `staging` must be a sibling of `folder`; the old folder is deleted afterwards."""
    import shutil

    staging, folder = os.fspath(staging), os.fspath(folder)
    if not os.path.exists(folder):
        os.rename(staging, folder)
        return
    if _exchange(staging, folder):
        shutil.rmtree(staging)  # now the old folder
        return
    old = staging + ".old"
    shutil.rmtree(old, ignore_errors=True)
    os.rename(folder, old)
    os.rename(staging, folder)
    shutil.rmtree(old)


def carry_over(folder: str | os.PathLike, staging: str | os.PathLike, skip: set[str]) -> None:
    """Hard-link (or copy, across file systems) every entry of `folder` that `staging` lacks and
    `skip` does not name into `staging`, so that replacing the folder loses none of them."""
    import shutil

    folder, staging = os.fspath(folder), os.fspath(staging)
    if not os.path.isdir(folder):
        return
    for name in os.listdir(folder):
        src, dst = os.path.join(folder, name), os.path.join(staging, name)
        if name in skip or os.path.lexists(dst):
            continue
        if os.path.isdir(src) and not os.path.islink(src):
            shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(src, dst)


def _link_or_copy(src: str, dst: str) -> None:
    import shutil

    if os.path.islink(src):
        os.symlink(os.readlink(src), dst)
        return
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


class FolderLock:
    """An exclusive lock on one output folder, held by this process until release() (or its exit):
    the file `path` holds the owner's pid, host and start time, which a refused second process names."""

    def __init__(self, path: str | os.PathLike):
        self.path, self.fh = os.fspath(path), None

    def acquire(self) -> str | None:
        """None when the lock is ours now, else the text naming the process that holds it."""
        import datetime
        import fcntl
        import socket

        while True:
            fh = open(self.path, "a+", encoding="utf-8")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                owner = fh.read().strip() or "another process"
                fh.close()
                return owner
            try:
                same = os.stat(self.path).st_ino == os.fstat(fh.fileno()).st_ino
            except FileNotFoundError:
                same = False
            if same:  # not a file that its last owner unlinked while we waited for it
                break
            fh.close()
        now = datetime.datetime.now().isoformat(timespec="seconds")
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}, started {now}\n")
        fh.flush()
        self.fh = fh
        return None

    def release(self) -> None:
        if self.fh is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            self.fh.close()
            self.fh = None
