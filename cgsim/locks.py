"""One writer per output file: an exclusive lock held while a log or a results file is written.

The lock is ``flock`` on an open ``<file>.lock``, so the operating system drops it when the
holder exits or dies (SIGKILL, a crash): a lock file left behind by a killed run never blocks
the next one. A clean release removes the lock file. Locks are advisory and local: processes
on one machine (and one file system that supports ``flock``) see each other's.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from cgsim.errors import FileBusyError


def lock_path_for(path: str | os.PathLike) -> Path:
    """``flight.mcap`` -> ``flight.mcap.lock`` (beside the file it guards)."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


class WriterLock:
    """An exclusive, non-blocking lock on ``path`` for one writer (``path`` is the guarded file;
    the lock itself is ``<path>.lock``). ``acquire`` fails at once if another process holds it."""

    def __init__(self, path: str | os.PathLike, what: str = "file"):
        self.path = Path(path)
        self.lock_path = lock_path_for(self.path)
        self.what = what
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> WriterLock:
        if self._fd is not None:
            return self
        self.lock_path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                by = f"process {holder}" if holder else "another process"
                raise FileBusyError(
                    f"{self.what} {self.path} is being written by {by} (it holds "
                    f"{self.lock_path}); wait for it to finish or choose another path"
                ) from None
            except BaseException:
                os.close(fd)
                raise
            # a holder releasing at this moment unlinks the file it locked: make sure the lock
            # we got is on the file the path names now, else take the new one
            if _same_file(fd, self.lock_path):
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock and remove the lock file (safe to call twice)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        # unlink before unlocking: whoever opens the path afterwards gets a fresh file
        with contextlib.suppress(FileNotFoundError):
            if _same_file(fd, self.lock_path):
                self.lock_path.unlink()
        os.close(fd)

    def __enter__(self) -> WriterLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:  # an owner dropped without release (an exception on the way)
        with contextlib.suppress(Exception):
            self.release()


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError, UnicodeDecodeError):
        return None
