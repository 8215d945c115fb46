"""The colcon route: `colcon build` builds both packages; the installed node starts and stops.

This is the README's route for a machine with ROS 2 Jazzy from apt, checked here with colcon
and ROS 2 from the venv's PyPI wheels: plain ``colcon build`` in a copy of the repository (the
root's colcon_defaults.yaml names both base paths), ``source install/setup.bash``, and the
installed ``lib/seal_monitor/seal_monitor_node`` found through the ament index as
``ros2 run seal_monitor seal_monitor_node`` would find it.
"""

from __future__ import annotations

import shlex
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

import node_helpers

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Top-level entries not copied into the build workspace.
_SKIP_TOP = {".venv", ".git", "build", "install", "log", "bags", "out", "_build_msgs"}
_SKIP_ANY = shutil.ignore_patterns(
    "__pycache__", "*.pyc", "*.egg-info", ".pytest_cache", ".ruff_cache", ".hypothesis"
)


def _ignore(src: str, names: list[str]) -> set[str]:
    skip = set(_SKIP_ANY(src, names))
    if Path(src) == _ROOT:
        skip |= _SKIP_TOP & set(names)
    return skip


_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory, venv_bin: Path) -> Path:
    """A copy of the repository, built with plain `colcon build` against the venv."""
    ws = tmp_path_factory.mktemp("colcon") / "seal_monitor"
    shutil.copytree(_ROOT, ws, ignore=_ignore, symlinks=True)
    env = _base_env(venv_bin, ws.parent / "colcon_home")
    res = subprocess.run(
        [str(venv_bin / "colcon"), "build"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    if res.returncode != 0:
        logs = "".join(
            f"\n--- {p}\n{p.read_text(errors='replace')[-4000:]}"
            for p in sorted((ws / "log" / "latest_build").glob("*/stdout_stderr.log"))
        )
        pytest.fail(f"colcon build failed ({res.returncode}):\n{res.stdout}\n{res.stderr}{logs}")
    _share_numba_cache(ws)
    # as a deployment's set-up does: compile the installed copy's numba kernels into its cache
    # (here mostly loaded from the shared cache; numba recompiles whatever does not match)
    warm = subprocess.run(
        _sourced(ws, venv_bin, "python -m seal_monitor.twin.warmup"),
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    if warm.returncode != 0:
        pytest.fail(f"engine warm-up of the colcon install failed:\n{warm.stderr}")
    return ws


def _share_numba_cache(ws: Path) -> None:
    """Seed the install's numba cache with the repository's (the set-up compiled it already).

    numba's cache index is keyed on the source file's modification time and size, not its path,
    and colcon's install keeps both (copytree and build_py preserve times), so a match is loaded
    and anything else is recompiled as before. Saves the suite a full compile (2-5 minutes).
    """
    site = next((ws / "install/seal_monitor/lib").glob("python3*/site-packages")) / "seal_monitor"
    for cache in (_ROOT / "seal_monitor").rglob("__pycache__"):
        files = [f for f in cache.iterdir()
                 if f.suffix in (".nbi", ".nbc") or f.name == "numba-sources.sha256"]
        if not files:
            continue
        dest = site / cache.relative_to(_ROOT / "seal_monitor")
        dest.mkdir(parents=True, exist_ok=True)
        for f in files:
            shutil.copy2(f, dest / f.name)


def _base_env(venv_bin: Path, colcon_home: Path) -> dict[str, str]:
    import os

    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(venv_bin.parent)  # install/setup.bash does not chain the venv
    env["PATH"] = f"{venv_bin}{os.pathsep}{env.get('PATH', '')}"
    env["COLCON_HOME"] = str(colcon_home)  # no user-wide colcon defaults
    env.pop("CMAKE_PREFIX_PATH", None)
    env.pop("COLCON_PREFIX_PATH", None)
    env.pop("PYTHONPATH", None)
    return env


def _sourced(ws: Path, venv_bin: Path, command: str) -> list[str]:
    """bash running ``command`` after `source install/setup.bash` (which fails under set -u).

    ``command`` runs from the filesystem root, so nothing is imported from the source tree.
    """
    script = f"cd {shlex.quote(str(ws))} && source install/setup.bash && cd / && {command}"
    return ["bash", "-c", script]


def test_colcon_builds_both_packages(workspace: Path) -> None:
    for pkg in ("seal_monitor_msgs", "seal_monitor"):
        assert (workspace / "install" / pkg / "share" / pkg / "package.xml").is_file(), pkg
    exe = workspace / "install/seal_monitor/lib/seal_monitor/seal_monitor_node"
    assert exe.is_file(), "seal_monitor_node not installed in lib/seal_monitor/"
    assert (workspace / "install/seal_monitor/lib/seal_monitor/seal-monitor").is_file()
    # Package data went along: the presets and the Fast DDS profile.
    site = next((workspace / "install/seal_monitor/lib").glob("python3*/site-packages"))
    presets = sorted(p.name for p in (site / "seal_monitor/presets").glob("*.yaml"))
    assert presets == sorted(p.name for p in (_ROOT / "seal_monitor/presets").glob("*.yaml"))
    assert (site / "seal_monitor/ros/fastdds_profile.xml").is_file()


def test_sourced_workspace_uses_its_own_install(
    workspace: Path, venv_bin: Path, ros_env: dict[str, str]
) -> None:
    """After sourcing, both packages resolve to the workspace's install/, not the venv."""
    code = (
        "import seal_monitor, seal_monitor_msgs.msg;"
        "from ament_index_python.packages import get_package_prefix as p;"
        "print(seal_monitor.__file__); print(seal_monitor_msgs.__file__);"
        "print(p('seal_monitor')); print(p('seal_monitor_msgs'))"
    )
    env = _base_env(venv_bin, workspace.parent / "colcon_home") | {
        k: ros_env[k] for k in ("ROS_DOMAIN_ID", "ROS_LOG_DIR")
    }
    res = subprocess.run(
        _sourced(workspace, venv_bin, f"python -c {shlex.quote(code)}"),
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    install = (workspace / "install").resolve()
    for line in res.stdout.strip().splitlines():
        assert Path(line).resolve().is_relative_to(install), line


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_installed_node_starts_and_stops(
    workspace: Path, venv_bin: Path, ros_env: dict[str, str], sig: signal.Signals
) -> None:
    """`ros2 run seal_monitor seal_monitor_node`, emulated: the ament index finds the package
    prefix, the node joins the graph as /seal_monitor and exits 0 on SIGINT or SIGTERM."""
    env = ros_env | {
        k: v
        for k, v in _base_env(venv_bin, workspace.parent / "colcon_home").items()
        if k in ("AMENT_PREFIX_PATH", "PATH", "COLCON_HOME")
    }
    env.pop("PYTHONPATH", None)
    run = (
        'exec "$(python -c "from ament_index_python.packages import get_package_prefix;'
        "print(get_package_prefix('seal_monitor'))\")/lib/seal_monitor/seal_monitor_node\""
    )
    node_helpers.check_node_starts_and_stops(
        _sourced(workspace, venv_bin, run), env, ros_env, sig
    )
