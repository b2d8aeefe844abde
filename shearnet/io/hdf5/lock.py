"""One writer per run file: the lock file ``RUN.h5.lock`` (docs/format.md, *Lock file*)."""
from __future__ import annotations

import os
import socket
import time
from pathlib import Path

from ...errors import OutputError


def _proc_start(pid: int) -> str | None:
    """Start time of ``pid`` (clock ticks since boot) on Linux, to detect PID reuse."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            data = fh.read()
        return data[data.rindex(b")") + 2 :].split()[19].decode()
    except (OSError, IndexError, ValueError):
        return None


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunLock:
    """``RUN.h5.lock`` next to the run file: ``pid host start-time``, one line.

    Acquired with ``O_CREAT | O_EXCL``. An existing lock is *stale* when it was written on
    this host by a process that no longer exists (or whose PID has been reused, detected
    through the process start time); a stale lock is taken over. A lock from another host
    is never taken over automatically (delete it by hand if you know that run is dead).
    """

    def __init__(self, run_path: Path):
        self.path = Path(str(run_path) + ".lock")
        self.held = False
        self._token = f"{os.getpid()} {socket.gethostname()} {_proc_start(os.getpid()) or '-'}\n"

    def _read(self) -> tuple[int, str, str] | None:
        try:
            parts = self.path.read_text().split()
            return int(parts[0]), parts[1], parts[2] if len(parts) > 2 else "-"
        except (OSError, ValueError, IndexError):
            return None

    def _stale(self, info: tuple[int, str, str] | None) -> bool:
        if info is None:  # unreadable/half-written lock: treat as stale only if old
            try:
                return time.time() - self.path.stat().st_mtime > 10.0
            except OSError:
                return True
        pid, host, start = info
        if host != socket.gethostname():
            return False
        if not _pid_alive(pid):
            return True
        now = _proc_start(pid)
        return start != "-" and now is not None and now != start

    def holder(self) -> tuple[int, str, bool] | None:
        """``(pid, host, alive)`` of the process named in the lock file, or None if there is
        none; ``alive`` is False for a stale lock (a dead process on this host)."""
        if not self.path.exists():
            return None
        info = self._read()
        if info is None:
            return None
        return info[0], info[1], not self._stale(info)

    def acquire(self, run_path: Path) -> None:
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                info = self._read()
                if self._stale(info):
                    try:
                        self.path.unlink()
                    except FileNotFoundError:
                        pass
                    continue
                who = f"process {info[0]} on {info[1]}" if info else "another process"
                raise OutputError(
                    f"{run_path} is already being written by {who} (lock file {self.path}); "
                    "a run file takes one writer at a time. If that run is dead, delete the "
                    "lock file and try again."
                ) from None
            except OSError as exc:  # no space for the lock file, read-only directory, ...
                raise OutputError(f"cannot create the lock file {self.path}: {exc.strerror}") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(self._token)
            self.held = True
            return
        raise OutputError(f"could not acquire the lock file {self.path} (contended)")

    def release(self) -> None:
        if not self.held:
            return
        self.held = False
        try:
            if self.path.read_text() == self._token:
                self.path.unlink()
        except OSError:
            pass

