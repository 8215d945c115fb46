"""Session-wide test set-up: an isolated DDS environment and the project's markers.

Before any test runs, this process's environment (inherited by every process a test starts)
gets a ROS domain id no other seal_monitor run on this machine holds, localhost-only discovery,
a temporary ROS_LOG_DIR, the shipped Fast DDS profile, and a writable HOME if it had none.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

from seal_monitor.ros.env import DomainClaim, claim_domain_id, isolated_dds_env

REPO_ROOT = Path(__file__).resolve().parent.parent
#: The venv's bin/ (this interpreter's folder; not resolved, so it stays the venv's).
VENV_BIN = Path(sys.executable).parent
VENV = VENV_BIN.parent

_claim: DomainClaim | None = None
_tmp_root: Path | None = None


def pytest_configure(config: pytest.Config) -> None:
    """Register markers; isolate DDS for the whole session."""
    config.addinivalue_line("markers", "ros: starts ROS 2 processes (DDS isolated by conftest)")
    config.addinivalue_line("markers", "slow: takes more than ~10 s (e.g. a colcon build)")
    global _claim, _tmp_root
    if _claim is not None:
        return
    _tmp_root = Path(tempfile.mkdtemp(prefix="seal_monitor-pytest-"))
    _claim = claim_domain_id()
    env = isolated_dds_env(_claim.domain_id, _tmp_root / "ros_log")
    # nodes started without a state_file keep their alarm state under $ROS_HOME: the session's
    env["ROS_HOME"] = str(_tmp_root / "ros_home")
    for name in list(os.environ):
        if name not in env:
            del os.environ[name]
    os.environ.update(env)


def pytest_unconfigure(config: pytest.Config) -> None:
    """Release the domain id and remove the session's temporary folder."""
    global _claim, _tmp_root
    if _claim is not None:
        _claim.release()
        _claim = None
    if _tmp_root is not None:
        shutil.rmtree(_tmp_root, ignore_errors=True)
        _tmp_root = None


def pytest_report_header(config: pytest.Config) -> list[str]:
    """Show the DDS isolation in pytest's header."""
    return [
        f"seal_monitor: ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')} "
        f"ROS_LOG_DIR={os.environ.get('ROS_LOG_DIR')}"
    ]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def venv_bin() -> Path:
    """The bin/ folder of the venv running the tests (console scripts live there)."""
    return VENV_BIN


@pytest.fixture
def ros_env() -> dict[str, str]:
    """A copy of the session's isolated environment, for subprocesses."""
    return dict(os.environ)


# Property-based tests: random exploration on developer machines, a fixed (derandomised)
# example sequence in CI so a submission's result does not depend on the draw.
try:
    from hypothesis import settings as _hyp_settings

    _hyp_settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
    _hyp_settings.register_profile("dev", deadline=None, print_blob=True)
    _hyp_settings.load_profile("ci" if os.environ.get("CI") else "dev")
except ImportError:  # pragma: no cover - hypothesis is in requirements.txt
    pass
