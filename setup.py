"""Build script of the seal_monitor ament_python package (colcon) and Python package (pip).

Two routes install it:
- colcon (``colcon build``): ``setup.py install`` honours setup.cfg, so the console scripts land
  in ``lib/seal_monitor/`` where ``ros2 run seal_monitor seal_monitor_node`` looks, and the
  data_files (package.xml, ament index marker) in ``share/``.
- pip (``scripts/dev.sh``): an editable wheel; pip writes the console scripts to the venv's
  ``bin/`` (setup.cfg's [install] options do not apply to wheels). pip skips data_files for
  editable installs; dev.sh installs those two files into the venv itself.
"""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "seal_monitor"
HERE = Path(__file__).resolve().parent


def _version() -> str:
    """The version from package.xml (the one source of truth; __init__.py repeats it)."""
    text = (HERE / "package.xml").read_text(encoding="utf-8")
    match = re.search(r"<version>\s*([^<\s]+)\s*</version>", text)
    if match is None:
        raise RuntimeError("no <version> in package.xml")
    return match.group(1)


setup(
    name=PACKAGE,
    version=_version(),
    description="Digital twin of a turbomachinery mechanical seal as a ROS 2 node",
    license="Apache-2.0",
    license_files=["LICENSE"],
    python_requires=">=3.11",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={
        PACKAGE: ["presets/*.yaml", "params/*.yaml"],
        f"{PACKAGE}.ros": ["*.xml"],
    },
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # ROS parameter files and the launch file, where get_package_share_directory looks
        (f"share/{PACKAGE}/params", sorted(str(p.relative_to(HERE))
                                           for p in (HERE / PACKAGE / "params").glob("*.yaml"))),
        (f"share/{PACKAGE}/launch", ["launch/seal_monitor.launch.py"]),
    ],
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "seal-monitor = seal_monitor.cli:main",
            "seal_monitor_node = seal_monitor.cli:node_main",
        ],
    },
)
