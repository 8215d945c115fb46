"""The console scripts: ``seal-monitor --help`` and every subcommand's ``--help`` exit 0.

Run through the venv's installed console scripts, as a user would. Also: the cheap-import
contract (no rclpy for --help or offline commands), ROS argument splitting, the installed
package metadata, and the ``seal_monitor_node`` executable starting and stopping cleanly.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import node_helpers
from seal_monitor import __version__, cli

COMMANDS = list(cli.COMMANDS)
#: Commands that must work without ROS: importing their module must not import rclpy.
OFFLINE = ["simulate", "analyze", "presets", "validate", "envelope"]


def _run(args: list[str], **kwargs) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, capture_output=True, text=True, timeout=60, **kwargs)


def _script(venv_bin: Path, name: str) -> str:
    path = venv_bin / name
    assert path.is_file(), f"{path} missing: run `bash scripts/dev.sh setup`"
    return str(path)


def test_help_lists_every_command(venv_bin: Path) -> None:
    res = _run([_script(venv_bin, "seal-monitor"), "--help"])
    assert res.returncode == 0, res.stderr
    for name in COMMANDS:
        assert re.search(rf"^\s+{name}\s", res.stdout, flags=re.M), f"{name} not in --help"


def test_version(venv_bin: Path) -> None:
    res = _run([_script(venv_bin, "seal-monitor"), "--version"])
    assert res.returncode == 0
    assert res.stdout.strip() == f"seal-monitor {__version__}"


def test_no_command_prints_usage(venv_bin: Path) -> None:
    res = _run([_script(venv_bin, "seal-monitor")])
    assert res.returncode == 2
    assert "usage: seal-monitor" in res.stdout


@pytest.mark.parametrize("name", COMMANDS)
def test_subcommand_help(venv_bin: Path, name: str) -> None:
    res = _run([_script(venv_bin, "seal-monitor"), name, "--help"])
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f"usage: seal-monitor {name}")


def _last_line_printed(code: str) -> str:
    """Run ``code`` in a fresh interpreter (it must succeed); the last line it printed."""
    res = _run([sys.executable, "-c", code])
    assert res.returncode == 0, res.stderr
    return res.stdout.strip().splitlines()[-1]


def test_help_does_not_import_ros_or_numpy() -> None:
    code = (
        "import sys\n"
        "from seal_monitor import cli\n"
        "try:\n"
        "    cli.main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(sorted(m for m in ('rclpy', 'numpy', 'scipy') if m in sys.modules))\n"
    )
    assert _last_line_printed(code) == "[]"


@pytest.mark.parametrize("name", OFFLINE)
def test_offline_command_module_does_not_import_rclpy(name: str) -> None:
    if cli.load_command(name) is None:
        pytest.skip(f"seal_monitor.commands.{name} is not in this build yet")
    code = (
        "import sys\n"
        f"import seal_monitor.commands.{name}\n"
        "print('rclpy' in sys.modules)\n"
    )
    assert _last_line_printed(code) == "False"


@pytest.mark.parametrize("name", COMMANDS)
def test_command_module_contract(name: str) -> None:
    module = cli.load_command(name)
    if module is None:
        pytest.skip(f"seal_monitor.commands.{name} is not in this build yet")
    assert isinstance(module.HELP, str) and module.HELP.strip()
    assert callable(module.add_arguments) and callable(module.run)


def test_split_ros_args() -> None:
    own, ros = cli.split_ros_args(["node", "--ros-args", "-r", "__ns:=/a", "--", "-v"])
    assert own == ["node", "-v"]
    assert ros == ["--ros-args", "-r", "__ns:=/a", "--"]
    assert cli.split_ros_args(["replay", "x.mcap"]) == (["replay", "x.mcap"], [])
    own, ros = cli.split_ros_args(["node", "--ros-args", "-p", "seal_id:=a"])
    assert own == ["node"] and ros == ["--ros-args", "-p", "seal_id:=a"]


def test_package_metadata(repo_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Versions agree; the venv's ament index has both packages (as seal-monitor sees it)."""
    text = (repo_root / "package.xml").read_text(encoding="utf-8")
    assert re.search(rf"<version>{re.escape(__version__)}</version>", text)
    from ament_index_python.packages import get_package_share_directory

    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    cli.default_ament_prefix_path()  # what seal-monitor does first
    assert os.environ["AMENT_PREFIX_PATH"] == sys.prefix

    share = Path(get_package_share_directory("seal_monitor"))
    assert (share / "package.xml").is_file()
    assert Path(get_package_share_directory("seal_monitor_msgs"), "msg", "Waveform.msg").is_file()


def test_package_data_found() -> None:
    from seal_monitor.ros.env import fastdds_profile_path

    assert fastdds_profile_path().is_file()
    presets = resources.files("seal_monitor") / "presets"
    assert presets.is_dir()


@pytest.mark.ros
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_node_executable_starts_and_stops(
    venv_bin: Path, ros_env: dict[str, str], sig: signal.Signals
) -> None:
    """The venv's seal_monitor_node joins the graph as /seal_monitor and exits 0 on a signal."""
    node_helpers.check_node_starts_and_stops(
        [_script(venv_bin, "seal_monitor_node")], ros_env, ros_env, sig
    )


_STOP_IN_CALLBACK = r'''
import ctypes, os, signal, sys
import rclpy
from rclpy.node import Node
import seal_monitor.ros.node as sn

class Stub(Node):
    def __init__(self):
        # a signal while C code calls back into Python (as llvmlite does when it loads the
        # cached engine): the handler's exception cannot leave the callback
        cb = ctypes.CFUNCTYPE(None)(lambda: (os.kill(os.getpid(), signal.SIGTERM),
                                             sum(range(1000))))
        cb()
        super().__init__("seal_monitor")
    def shutdown(self):
        print("shutdown called", file=sys.stderr)

sn.SealMonitorNode = Stub
sys.exit(sn.main([]))
'''


def test_signal_inside_a_c_callback_during_start_up_stops_cleanly(ros_env) -> None:
    """SIGTERM landing inside a C -> Python callback while the node starts (found in a
    loaded CI run: llvmlite loading the engine): no 'Exception ignored' traceback, and the
    node still stops at once after start-up, exit 0, through its normal shutdown."""
    r = subprocess.run([sys.executable, "-c", _STOP_IN_CALLBACK], env=ros_env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
    assert "shutdown called" in r.stderr
