"""The node's alarm state file: where it goes (parameter ``state_file``), restoring it at
start and writing it on every change (atomically, by the alarm manager).

A file that cannot be trusted is kept aside as ``<file>.bad-<time>`` and the node starts
fresh; a file that cannot be written is logged once and reported in /diagnostics.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from ..twin.alarms import AlarmManager, StateFileError
from .errors import StartupError

__all__ = ["default_state_dir", "resolve_state_file", "AlarmStateFile"]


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


def resolve_state_file(value: str, seal_id: str) -> str:
    """The state file path of parameter ``state_file`` ("" default, "none" off -> "")."""
    if value.strip().lower() == "none":
        return ""
    if value:
        return os.path.abspath(os.path.expanduser(value))
    return str(default_state_dir() / f"{seal_id}.json")


class AlarmStateFile:
    """The state file of one node's alarm manager (``path`` "" for none).

    ``error`` holds the last problem writing it ("" when fine); ``logger`` is the node's.
    """

    def __init__(self, path: str, alarms: AlarmManager, logger: Any) -> None:
        self.path = path
        self.error = ""
        self._alarms = alarms
        self._log = logger
        self.saved_version = alarms.version
        if path:
            try:
                os.makedirs(os.path.dirname(path), exist_ok=True)
            except OSError as exc:
                self.error = f"cannot create the state file's folder: {exc}"
                self._log.error(self.error)

    def restore(self) -> None:
        """Load the standing alarms from the file, if there is one (a bad one is kept
        aside); the restored state counts as saved."""
        path = self.path
        if path and os.path.exists(path):
            try:
                st = self._alarms.load_state(path)
                self._log.info(f"alarm state restored from {path}: "
                               f"{len(st.alarms)} standing alarms")
            except (StateFileError, OSError, ValueError) as exc:
                keep = f"{path}.bad-{int(time.time())}"
                try:
                    os.replace(path, keep)
                except OSError:
                    keep = path
                self._log.error(f"state file {path} not used ({exc}); kept as {keep}")
        self.saved_version = self._alarms.version

    def save(self) -> bool:
        """Write the state file (atomic); False (logged once) when it cannot be written."""
        if not self.path:
            return True
        try:
            self._alarms.save_state(self.path)
            self.saved_version = self._alarms.version
            self.error = ""
            return True
        except (OSError, ValueError) as exc:
            if not self.error:
                self._log.error(f"cannot write state file {self.path}: {exc}")
            self.error = f"cannot write state file: {exc}"
            return False
