"""colcon / ament_python build of fracmon_ros (``colcon build`` in a workspace holding the
repository; ``pip install -e .`` at the repository root uses ``pyproject.toml`` instead).

The package lives in this directory, not at the repository root, so that colcon's discovery,
which stops at the first package directory it meets, also finds ``msg_defs/`` (fracmon_msgs)
beside it. ``fracmon_ros``, ``config`` and ``launch`` here link to the repository's; the name,
version, dependencies and console scripts are read from the root ``pyproject.toml``, the one
place they are written. setup.cfg puts the node executables into ``lib/fracmon_ros``, where
``ros2 run`` and launch_ros look for them.
"""

import ast
import tomllib
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PROJECT = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text(
    encoding="utf-8"))["project"]
NAME = PROJECT["name"]


def _version() -> str:
    """``__version__`` of the package, read without importing it."""
    tree = ast.parse(Path(NAME, "__init__.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "__version__":
            return ast.literal_eval(node.value)
    raise RuntimeError(f"no __version__ in {NAME}/__init__.py")


setup(
    name=NAME,
    version=_version(),
    description=PROJECT["description"],
    license=PROJECT["license"],
    python_requires=PROJECT["requires-python"],
    packages=find_packages(include=[NAME, f"{NAME}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{NAME}"]),
        (f"share/{NAME}", ["package.xml"]),
        (f"share/{NAME}/config", sorted(glob("config/*.yaml"))),
        (f"share/{NAME}/launch", sorted(glob("launch/*.launch.xml"))),
    ],
    install_requires=PROJECT["dependencies"],
    zip_safe=True,
    entry_points={"console_scripts": [f"{name} = {target}"
                                      for name, target in PROJECT["scripts"].items()]},
)
