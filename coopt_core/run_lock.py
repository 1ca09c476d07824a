"""One process at a time per run directory.

A run (fresh or resumed) holds an exclusive lock on ``<run>/.coopt.lock`` while it writes there, so
a second ``coopt run``, ``coopt resume`` or ``coopt bench`` process aimed at the same directory (two
shells, two overlapping ``--only`` selections, a requeued cluster job whose first copy still runs)
is refused before it touches anything, instead of interleaving checkpoints with the first. The lock
is the operating system's (``flock``), so it ends with the process however the process ends, and
the file left behind means nothing by itself. Where ``fcntl`` is missing (Windows) runs are not
locked.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from coopt_core.errors import CooptError

LOCK_FILE = ".coopt.lock"
"""The lock file's name in a run directory."""


class RunInUseError(CooptError):
    """Another process holds the run directory."""


_HELD: dict[str, int] = {}
"""Run directories this process holds, by real path, with how deeply :func:`run_lock` is nested."""


def _holder(path: Path) -> str:
    try:
        text = path.read_text().strip()
    except OSError:
        return "another process"
    pid, _, host = text.partition(" ")
    return f"process {pid} on {host}" if pid.isdigit() and host else "another process"


def _in_use(run_dir: str | Path) -> RunInUseError:
    path = Path(run_dir) / LOCK_FILE
    return RunInUseError(
        f"The run directory '{run_dir}' is in use: {_holder(path)} is running it now. Two processes must not "
        f"write one run; wait for that one to end (or stop it, then 'coopt resume {run_dir}'), or choose another "
        "directory. Nothing of the run was changed."
    )


def check_not_in_use(run_dir: str | Path) -> None:
    """Refuse ``run_dir`` when another process holds its lock (before anything is written there).

    Raises:
        RunInUseError: Naming that process.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - no flock on this platform
        return
    path = Path(run_dir) / LOCK_FILE
    if os.path.realpath(run_dir) in _HELD or not path.is_file():
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _in_use(run_dir) from None
    finally:
        os.close(fd)


@contextlib.contextmanager
def run_lock(run_dir: str | Path) -> Iterator[None]:
    """Hold ``run_dir``'s lock for the duration of the block (``run_dir`` must exist). Nested blocks of
    one process on one directory share the lock.

    Raises:
        RunInUseError: When another process holds it, naming that process.
    """
    key = os.path.realpath(run_dir)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    try:
        import fcntl
    except ImportError:  # pragma: no cover - no flock on this platform
        yield
        return
    path = Path(run_dir) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:  # a read-only directory, or one that is not there: the run's own writes say why
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _in_use(run_dir) from None
        with contextlib.suppress(OSError):  # who holds it is for the message only
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        _HELD[key] = 1
        try:
            yield
        finally:
            del _HELD[key]
    finally:
        os.close(fd)  # releases the lock
