"""The node's alarm state file: where it goes (parameter ``state_file``), the lock that keeps
it to one node, restoring it at start and writing it on every change (atomically, with an
HMAC, by the alarm manager).

- The default path includes the node's namespace: ``$ROS_HOME/seal_monitor/<ns>/<seal_id>.json``
  (the root namespace: ``$ROS_HOME/seal_monitor/<seal_id>.json``). A ``state_file`` naming a
  folder (an existing one, or a value ending in ``/``) means ``<folder>/<seal_id>.json``.
- ``<file>.lock``: an exclusive, non-blocking ``flock`` held for the node's life, with the
  holder's pid and node name written in it; a second node on the same file refuses to start,
  naming the first.
- ``<file>.key``: the HMAC key (32 random bytes as hex, mode 0600), created at the first
  start. A state file without an HMAC (written before keys) is accepted only on the start
  that creates the key, and re-written with one at once; once a key exists, a file without
  a valid HMAC is treated as edited.
- Only a regular file is ever opened (without blocking: a FIFO never hangs start-up). A file
  that is not a state file this node could have written (no format marker: somebody's other
  file, a FIFO, a device) is never renamed or overwritten: the node refuses to start. A state
  file that cannot be trusted (corrupt, edited, another seal's, a field out of range) is kept
  aside as ``<file>.bad-<time>``; the node starts fresh and raises
  ``MODEL_FAULT.ALERT.state_file`` (standing until acknowledged), and /diagnostics shows the
  reason in ``state_file_error`` meanwhile.
- A file that cannot be written is logged once and reported in /diagnostics.
"""

from __future__ import annotations

import fcntl
import os
import stat
import tempfile
import time
from pathlib import Path
from typing import Any

from ..twin.alarms import AlarmEvent, AlarmKind, AlarmLevel, AlarmManager, StateFileError
from ..twin.alarms.store import is_state_file, load_or_create_key
from .errors import StartupError

__all__ = ["default_state_dir", "resolve_state_file", "AlarmStateFile", "StateFileLock",
           "STATE_LOST_ID"]

#: The alarm raised when the saved state could not be used (it stands until acknowledged).
STATE_LOST_ID = "MODEL_FAULT.ALERT.state_file"
_LOST = (AlarmKind.MODEL_FAULT, AlarmLevel.ALERT, "state_file")


def default_state_dir() -> Path:
    """Where state files go by default: $ROS_HOME/seal_monitor (ROS_HOME defaulting to
    ~/.ros), or a folder in the temp dir when that is not writable."""
    base = os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")
    for cand in (Path(base) / "seal_monitor",
                 Path(tempfile.gettempdir()) / f"seal_monitor-{os.getuid()}"):
        try:
            cand.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(cand, os.W_OK | os.X_OK):
            return cand
    raise StartupError("no writable folder for the state file (set state_file)")


def resolve_state_file(value: str, seal_id: str, namespace: str = "/") -> str:
    """The state file path of parameter ``state_file`` ("" default, "none" off -> ""), for
    a node in ``namespace`` (ROS namespace tokens are letters, digits and _: safe as path
    components)."""
    if value.strip().lower() == "none":
        return ""
    if value:
        path = os.path.expanduser(value)
        if path.endswith(os.sep) or os.path.isdir(path):
            path = os.path.join(path, f"{seal_id}.json")
        return os.path.abspath(path)
    parts = [p for p in namespace.split("/") if p and p not in (".", "..")]
    return str(default_state_dir().joinpath(*parts, f"{seal_id}.json"))


class StateFileLock:
    """An exclusive ``flock`` on ``<path>.lock`` held while the node runs; ``owner`` (pid and
    node name) is written into the lock file for whoever finds it taken."""

    def __init__(self, path: str, owner: str) -> None:
        self.path = f"{path}.lock"
        self._fd: int | None = None
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise StartupError(f"state_file: {self.path} is not a regular file")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 512, 0).decode("utf-8", "replace").strip()
                raise StartupError(
                    f"state_file: {path} is in use by another node ({holder or 'unknown'}); "
                    "give each node its own seal_id, namespace or state_file") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()} node {owner}\n".encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd

    def release(self) -> None:
        """Give the lock up (also done by the OS when the process ends, SIGKILL included)."""
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None


class AlarmStateFile:
    """The state file of one node's alarm manager (``path`` "" for none).

    ``error`` holds the problem to show in /diagnostics ("" when fine): the last failure to
    write, or why the saved state was not used while its alarm stands; ``logger`` is the
    node's; ``owner`` names the node in the lock file. Raises :class:`StartupError` when the
    file is another node's or not a state file at all.
    """

    def __init__(self, path: str, alarms: AlarmManager, logger: Any, owner: str = "") -> None:
        self.path = path
        self.write_error = ""
        self.lost = ""  # why the saved state was not used ("" when it was, or none)
        self._alarms = alarms
        self._log = logger
        self._lock: StateFileLock | None = None
        self._key: bytes | None = None
        self._key_created = False
        self.saved_version = alarms.version
        if not path:
            return
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
        except OSError as exc:
            self.write_error = f"cannot create the state file's folder: {exc}"
            self._log.error(self.write_error)
            return
        try:
            self._lock = StateFileLock(path, owner)
        except OSError as exc:
            self.write_error = f"cannot lock the state file: {exc}"
            self._log.error(self.write_error)
        try:
            self._key, self._key_created = load_or_create_key(f"{path}.key")
        except StateFileError as exc:
            self.release()
            raise StartupError(f"state_file: {exc}") from None
        except OSError as exc:  # a folder that cannot be written: logged, shown, go on
            self.write_error = f"cannot create the state file's key: {exc}"
            self._log.error(self.write_error)

    @property
    def error(self) -> str:
        """What /diagnostics shows as ``state_file_error``."""
        if self.write_error:
            return self.write_error
        if self.lost and STATE_LOST_ID in {a.alarm_id for a in self._alarms.standing().alarms}:
            return self.lost
        return ""

    def restore(self, t_s: float) -> list[AlarmEvent]:
        """Load the standing alarms from the file, if there is one; the restored state counts
        as saved. A state file that cannot be trusted is kept aside and
        ``MODEL_FAULT.ALERT.state_file`` raised at ``t_s`` [s, node clock]: its events are
        returned. StartupError for a path that is not a regular file or not a state file."""
        path = self.path
        events: list[AlarmEvent] = []
        if not path:
            return events
        try:
            st = os.stat(path)
        except FileNotFoundError:
            self.saved_version = self._alarms.version
            return events
        except OSError as exc:
            raise StartupError(f"state_file: {path}: {exc}") from None
        if not stat.S_ISREG(st.st_mode):
            raise StartupError(f"state_file: {path} is not a regular file: not touched; "
                               "point state_file at a file or a folder")
        try:
            restored = self._alarms.load_state(path, self._key,
                                               accept_unkeyed=self._key_created)
            self._log.info(f"alarm state restored from {path}: "
                           f"{len(restored.alarms)} standing alarms")
            self.saved_version = self._alarms.version
            if self._key_created:
                self.save()  # a file from before keys: re-written with its HMAC now
            return events
        except (StateFileError, OSError, ValueError) as exc:
            reason = str(exc)
        if not is_state_file(path):
            raise StartupError(f"state_file: {path} is not a seal_monitor state file "
                               f"({reason}): not touched; point state_file elsewhere")
        keep = f"{path}.bad-{int(time.time())}"
        try:
            os.replace(path, keep)
        except OSError:
            keep = path
        self.lost = f"saved alarm state not used ({reason}); kept as {keep}"
        self._log.error(f"state file {path}: {self.lost}; starting with no standing alarms")
        kind, level, channel = _LOST
        events = self._alarms.raise_notice(
            kind, level, channel, t_s,
            f"saved alarm state lost ({reason}); latched alarms may be missing: check the "
            f"seal, then acknowledge; file kept as {keep}")
        self.saved_version = -1  # write the fresh state (with the notice) at once
        return events

    def save(self) -> bool:
        """Write the state file (atomic); False (logged once) when it cannot be written."""
        if not self.path:
            return True
        try:
            self._alarms.save_state(self.path, self._key)
            self.saved_version = self._alarms.version
            self.write_error = ""
            return True
        except (OSError, ValueError) as exc:
            if not self.write_error:
                self._log.error(f"cannot write state file {self.path}: {exc}")
            self.write_error = f"cannot write state file: {exc}"
            return False

    def release(self) -> None:
        """Give the lock up (at shutdown)."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None
