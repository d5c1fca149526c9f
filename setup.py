"""Packaging of fracmon_ros (ament_python).

Works both with ``pip install -e .`` into a venv holding the ROS 2 PyPI wheels (see the
Makefile) and with ``colcon build`` on a ROS 2 install. rclpy and the message packages
are deliberately not in ``install_requires``: they come from the ROS install or the
``ros-*`` wheels, whose distribution names differ.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = "fracmon_ros"


def _version() -> str:
    """Read ``__version__`` from the package without importing it."""
    with open(f"{PACKAGE_NAME}/__init__.py", encoding="utf-8") as handle:
        for line in handle:
            if line.startswith("__version__"):
                return line.split("=", 1)[1].strip().strip("\"'")
    raise RuntimeError(f"no __version__ in {PACKAGE_NAME}/__init__.py")


NODES = (
    "network_sim",
    "sweep_excitation",
    "identifier",
    "recorder",
    "bag_player",
    "walker_sim",
    "sensor_bridge",
)

setup(
    name=PACKAGE_NAME,
    version=_version(),
    description="Health monitoring of mechanical networks by tracking fractional order (ROS 2).",
    license="Apache-2.0",
    python_requires=">=3.11",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE_NAME}"]),
        (f"share/{PACKAGE_NAME}", ["package.xml"]),
        (f"share/{PACKAGE_NAME}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE_NAME}/launch", sorted(glob("launch/*.launch.xml"))),
    ],
    install_requires=[
        "numpy",
        "scipy",
        "matplotlib",
        "mcap",
        "mcap-ros2-support",
        "rosbags",
        "pyyaml",
    ],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    entry_points={
        "console_scripts": [
            f"fracmon = {PACKAGE_NAME}.cli:main",
            *(f"{node} = {PACKAGE_NAME}.nodes.{node}:main" for node in NODES),
        ],
    },
)
