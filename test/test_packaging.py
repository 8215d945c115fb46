"""Packaging for the apt/colcon route: licence, run dependencies, installed parameter files and
the launch file (PyPI has no ``launch`` wheels: the launch file is imported against a stub of
``launch``/``launch_ros`` that records what it builds, and checked against what exists)."""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.executable).parent.parent


def _exec_depends(package_xml: Path) -> set[str]:
    return {e.text.strip() for e in ET.parse(package_xml).getroot().iter("exec_depend")}


def test_project_is_licensed_apache_2():
    assert "Apache License" in (ROOT / "LICENSE").read_text()
    assert "Version 2.0" in (ROOT / "LICENSE").read_text()
    for pkg in (ROOT / "package.xml", ROOT / "msg" / "package.xml"):
        assert ET.parse(pkg).getroot().findtext("license") == "Apache-2.0", pkg
    assert 'license="Apache-2.0"' in (ROOT / "setup.py").read_text()


def test_package_xml_declares_every_run_dependency():
    deps = _exec_depends(ROOT / "package.xml")
    # what seal_monitor imports at run time, by rosdep key
    for key in ("rclpy", "std_msgs", "diagnostic_msgs", "rosgraph_msgs", "seal_monitor_msgs",
                "ament_index_python", "python3-numpy", "python3-scipy", "python3-numba",
                "python3-yaml", "python3-matplotlib", "python3-rosbags-pip", "python3-mcap-pip",
                "python3-tqdm", "python3-dask", "python3-distributed", "python3-asyncua-pip",
                "launch", "launch_ros"):
        assert key in deps, key
    # and every top-level requirement of the venv route has a key
    reqs = [re.split(r"[\[=<> ]", line.strip())[0].lower()
            for line in (ROOT / "requirements.txt").read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    runtime = [r for r in reqs if r in {"numpy", "scipy", "numba", "matplotlib", "pyyaml",
                                        "rosbags", "mcap", "mcap-ros2-support", "tqdm",
                                        "dask", "pyarrow", "asyncua"}]
    assert len(runtime) == 12
    for r in runtime:
        name = {"pyyaml": "yaml"}.get(r, r)
        assert any(d in (f"python3-{name}", f"python3-{name}-pip") for d in deps), r


def test_parameter_files_are_installed_where_ament_finds_them():
    setup = (ROOT / "setup.py").read_text()
    assert 'f"share/{PACKAGE}/params"' in setup and 'f"share/{PACKAGE}/launch"' in setup
    from ament_index_python.packages import get_package_share_directory

    os.environ.setdefault("AMENT_PREFIX_PATH", str(VENV))
    share = Path(get_package_share_directory("seal_monitor"))
    shipped = sorted(p.name for p in (ROOT / "seal_monitor" / "params").glob("*.yaml"))
    assert shipped and sorted(p.name for p in (share / "params").glob("*.yaml")) == shipped
    assert (share / "launch" / "seal_monitor.launch.py").is_file()


class _Rec:
    """A stand-in for a launch entity: remembers its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


@pytest.fixture
def launch_stub(monkeypatch):
    """``launch``, ``launch.actions``, ``launch.substitutions`` and ``launch_ros.actions`` as
    recording stubs (PyPI has no launch wheels)."""
    mods = {}
    for name in ("launch", "launch.actions", "launch.substitutions", "launch_ros",
                 "launch_ros.actions"):
        mods[name] = types.ModuleType(name)
        monkeypatch.setitem(sys.modules, name, mods[name])

    class LaunchDescription(_Rec):
        pass

    mods["launch"].LaunchDescription = LaunchDescription
    mods["launch.actions"].DeclareLaunchArgument = type("DeclareLaunchArgument", (_Rec,), {})
    mods["launch.substitutions"].LaunchConfiguration = type("LaunchConfiguration", (_Rec,), {})
    mods["launch.substitutions"].PythonExpression = type("PythonExpression", (_Rec,), {})
    mods["launch_ros.actions"].Node = type("Node", (_Rec,), {})
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(VENV))
    return mods


def test_launch_file_names_only_what_exists(launch_stub):
    path = ROOT / "launch" / "seal_monitor.launch.py"
    spec = importlib.util.spec_from_file_location("seal_monitor_launch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    desc = mod.generate_launch_description()
    entities = desc.args[0]
    declared = {e.args[0]: e.kwargs for e in entities
                if type(e).__name__ == "DeclareLaunchArgument"}
    assert set(declared) == {"preset", "namespace", "params_file"}
    (node,) = [e for e in entities if type(e).__name__ == "Node"]
    assert node.kwargs["package"] == "seal_monitor"
    # the executable is a console script of this package, installed into lib/seal_monitor
    assert f'{node.kwargs["executable"]} = seal_monitor.cli:node_main' in (
        ROOT / "setup.py").read_text()
    assert (VENV / "lib" / "seal_monitor" / node.kwargs["executable"]).exists()
    # the default preset is shipped, and its params file is where the default expression points
    preset = declared["preset"]["default_value"]
    from seal_monitor.physics.presets import list_presets

    assert preset in list_presets()
    expr = declared["params_file"]["default_value"].args[0]
    params_dir = expr[1]
    assert Path(params_dir, f"{preset}.yaml").is_file()
    # the substitutions refer only to declared arguments
    used = {e.args[0] for e in node.kwargs["parameters"][1].values()} | {
        node.kwargs["namespace"].args[0], node.kwargs["parameters"][0].args[0]}
    assert used <= set(declared)
