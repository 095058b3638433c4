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
