"""Atomic file writes: a crash never leaves a half-written file where a complete one was.

:func:`atomic_write` writes to a temporary file in the target's directory, syncs it and renames
it over the target, so readers see either the old file or the complete new one. The temporary
file is named ``.<name>.<host>.<pid>.<random>.tmp<suffix>`` (``<name>`` the target's file name,
``<suffix>`` its suffix, ``<pid>`` the writing process): the leading dot keeps it out of
``glob("*<suffix>")`` and the suffix tells tools what it holds. A process killed mid-write
(SIGKILL, SIGTERM) leaves it behind; the next write to the same target on the same host removes
those of processes no longer alive.
"""

from __future__ import annotations

import os
import re
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


@contextmanager
def atomic_write(path: str | os.PathLike[str], mode: int = 0o644) -> Iterator[BinaryIO]:
    """A binary file to write ``path``'s new contents to; on a clean exit of the ``with`` block
    it is synced and renamed over ``path``, on an exception removed (``path`` is untouched).

    Args:
        path: Target file; parent directories are created.
        mode: Permission bits of the written file (``mkstemp`` makes files private; what this
            package writes is shared data).

    Example::

        with atomic_write("results.json") as f:
            f.write(json.dumps(results).encode())
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temp_files(path)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f"{_temp_prefix(path)}{os.getpid()}.", suffix=_temp_suffix(path)
    )
    try:
        with os.fdopen(fd, "wb") as f:
            os.chmod(tmp, mode)
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _temp_prefix(path: Path) -> str:
    """How the names of temporary files for ``path`` written on this host start (the writer's
    pid follows)."""
    return f".{path.name}.{socket.gethostname()}."


def _temp_suffix(path: Path) -> str:
    return f".tmp{path.suffix}"


def _pid_alive(pid: int) -> bool:
    if os.name != "posix":
        return True  # no signal 0 to ask with: never take another process's file
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):
        return False
    except PermissionError:  # alive, another user's
        pass
    return True


def _remove_stale_temp_files(path: Path) -> None:
    """Remove the temporary files of writes to ``path`` from processes of this host that died
    mid-write (SIGKILL and SIGTERM run no cleanup); a live writer's file is left alone."""
    # mkstemp's random part has no dot, so another target's name cannot pass for this one's.
    pattern = re.compile(
        rf"{re.escape(_temp_prefix(path))}(\d+)\.\w+{re.escape(_temp_suffix(path))}"
    )
    for entry in os.scandir(path.parent):
        match = pattern.fullmatch(entry.name)
        if match and not _pid_alive(int(match[1])):
            Path(entry.path).unlink(missing_ok=True)
