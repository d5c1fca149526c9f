"""setuptools entry point of the ament_python package fracmon_ros, for colcon.

colcon's ament_python build runs this file (``setup.py egg_info build install``) in the
repository root; ``pip install -e .`` goes through ``pyproject.toml``'s build backend, which
runs it too. Everything — name, version, dependencies, console scripts and the ROS data files
(``package.xml``, the ament index marker ``resource/fracmon_ros``, ``config/``, ``launch/``) —
is written once, in ``pyproject.toml``; ``setup.cfg`` puts the executables into
``lib/fracmon_ros``, where ``ros2 run`` and launch_ros look for them, when colcon installs.

The one exception is ``python_requires``: colcon reads the arguments of ``setup()`` back with
``ast.literal_eval``, and from a ``[project] requires-python`` setuptools makes a ``SpecifierSet``
object that cannot be read that way; given here as a string (``dynamic`` in ``pyproject.toml``), it
stays one.
"""

from setuptools import setup

setup(python_requires=">=3.11")
