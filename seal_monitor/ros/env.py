"""An isolated DDS environment for tests and the demo (no rclpy import here).

A process started with :func:`isolated_dds_env` talks DDS only on this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), on a ROS domain no other seal_monitor run on this
machine holds (:func:`claim_domain_id`), logs to a writable folder (``ROS_LOG_DIR``: ``rclpy.init``
fails when ``HOME`` is unset or read-only) and uses the shipped Fast DDS profile with fast
discovery announcements.
"""

from __future__ import annotations

import errno
import fcntl
import os
import random
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

#: Domain ids handed out by :func:`claim_domain_id`. 0 (everyone's default) is left out; ids up
#: to 101 keep Fast DDS's ports (7400 + 250 * id + ...) below the Linux ephemeral port range.
DOMAIN_ID_RANGE = range(1, 102)

#: Variables that would widen or redirect discovery, removed from an isolated environment.
_DISCOVERY_OVERRIDES = (
    "ROS_LOCALHOST_ONLY",
    "ROS_STATIC_PEERS",
    "ROS_DISCOVERY_SERVER",
    "FASTDDS_DEFAULT_PROFILES_FILE",
    "ROS_SUPER_CLIENT",
)


def fastdds_profile_path() -> Path:
    """Path of the shipped Fast DDS profile XML (fast discovery announcements)."""
    path = Path(str(resources.files("seal_monitor.ros").joinpath("fastdds_profile.xml")))
    if not path.is_file():
        raise FileNotFoundError(f"Fast DDS profile missing from the package: {path}")
    return path


@dataclass
class DomainClaim:
    """A ROS domain id held for this process's lifetime (an flock on a file in the temp dir).

    Keep the object alive as long as the domain is in use; :meth:`release` (or process exit)
    frees it for other runs.
    """

    domain_id: int
    lock_path: Path
    _fd: int | None

    def release(self) -> None:
        """Give the domain id back (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def claim_domain_id(lock_dir: str | os.PathLike[str] | None = None) -> DomainClaim:
    """Claim a ROS domain id that no other seal_monitor test or demo run here holds.

    Ids are tried in random order; each is held by a non-blocking ``flock`` on
    ``<lock_dir>/seal_monitor-ros-domain-<id>.lock`` (``lock_dir`` defaults to the temp dir).
    Raises ``RuntimeError`` when every id in :data:`DOMAIN_ID_RANGE` is taken.
    """
    directory = Path(lock_dir) if lock_dir is not None else Path(tempfile.gettempdir())
    candidates = list(DOMAIN_ID_RANGE)
    random.SystemRandom().shuffle(candidates)
    for domain_id in candidates:
        path = directory / f"seal_monitor-ros-domain-{domain_id}.lock"
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                continue
            raise
        return DomainClaim(domain_id=domain_id, lock_path=path, _fd=fd)
    raise RuntimeError(f"no free ROS domain id in {DOMAIN_ID_RANGE} (locks in {directory})")


def home_is_writable(home: str | None) -> bool:
    """True when ``home`` names an existing directory this process can write to."""
    return bool(home and os.path.isdir(home) and os.access(home, os.W_OK | os.X_OK))


def isolated_dds_env(
    domain_id: int,
    log_dir: str | os.PathLike[str],
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Environment for a process that must talk DDS only to its own test or demo peers.

    ``domain_id``: the ROS domain (see :func:`claim_domain_id`); ``log_dir``: a writable folder
    for ROS logs (created if missing); ``base``: the environment to start from (default: this
    process's). When ``HOME`` is unset or not writable, ``HOME`` and ``ROS_HOME`` are pointed at
    ``<log_dir>/home``. Returns a new dict; ``base`` is not changed.
    """
    env = dict(os.environ if base is None else base)
    for name in _DISCOVERY_OVERRIDES:
        env.pop(name, None)
    log_path = Path(log_dir)
    log_path.mkdir(parents=True, exist_ok=True)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(log_path)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"  # the only RMW the PyPI wheels ship
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(fastdds_profile_path())
    env["PYTHONUNBUFFERED"] = "1"
    if not home_is_writable(env.get("HOME")):
        home = log_path / "home"
        home.mkdir(exist_ok=True)
        env["HOME"] = str(home)
        env["ROS_HOME"] = str(home / ".ros")
    return env
