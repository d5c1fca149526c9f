"""The venv is a ROS 2 install prefix, laid out as ros2run, launch_ros, ros2pkg and
ros2interface expect it (checked without them: ros2cli is not on PyPI): the ament index marker,
``share/<pkg>/package.xml``, ``lib/<pkg>/<exe>`` for every node, the message package's
interfaces, and setup files that put the prefix on ``AMENT_PREFIX_PATH``."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

PREFIX = Path(sys.prefix)
REPO = Path(__file__).resolve().parents[2]
INDEX = PREFIX / "share" / "ament_index" / "resource_index"
SCRIPTS = sorted(ep.name for ep in distribution("fracmon_ros").entry_points
                 if ep.group == "console_scripts")


def test_every_executable_is_in_lib():
    """``ros2 run fracmon_ros X`` and ``Node(package='fracmon_ros', executable='X')`` look in
    ``<prefix>/lib/fracmon_ros``; the executables there are exactly the package's console
    scripts (the nodes and ``fracmon``), as colcon installs them."""
    assert set(SCRIPTS) >= {"fracmon", "network_sim", "sweep_excitation", "identifier",
                            "recorder", "bag_player", "walker_sim"}
    libexec = PREFIX / "lib" / "fracmon_ros"
    assert sorted(p.name for p in libexec.iterdir()) == SCRIPTS
    for name in SCRIPTS:
        exe = libexec / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe


def test_share_directory_and_index():
    assert (INDEX / "packages" / "fracmon_ros").is_file()
    assert (INDEX / "packages" / "fracmon_msgs").is_file()
    share = PREFIX / "share" / "fracmon_ros"
    assert (share / "package.xml").read_bytes() == (
        REPO / "package.xml").read_bytes()
    for pattern, sub in (("config/*.yaml", "config"), ("launch/*.launch.xml", "launch")):
        expected = sorted(p.name for p in REPO.glob(pattern))
        assert expected, pattern
        # real directories (ros2 launch searches share/<pkg> with os.walk, which does not
        # enter linked directories)
        assert not (share / sub).is_symlink() and (share / sub).is_dir()
        assert sorted(p.name for p in (share / sub).iterdir()) == expected, (
            f"{share / sub} is not what the repository has: run make venv")


def test_interfaces_are_indexed():
    """What ``ros2 interface list/show`` read: the rosidl_interfaces index entry and the
    ``.msg`` files in ``share/fracmon_msgs/msg``."""
    entry = (INDEX / "rosidl_interfaces" / "fracmon_msgs").read_text(encoding="utf-8")
    listed = {line for line in entry.splitlines() if line.endswith(".msg")}
    sources = {f"msg/{p.name}" for p in (REPO / "msg_defs" / "msg").glob("*.msg")}
    assert sources and sources <= listed
    for rel in sources:
        assert (PREFIX / "share" / "fracmon_msgs" / rel).is_file()


def _sourced(script: str, shell: str = "sh", **env: str) -> dict[str, str]:
    base = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), **env}
    out = subprocess.run([shell, "-c", f'. "{script}" && env'], env=base, capture_output=True,
                         text=True, check=True, timeout=30).stdout
    return dict(line.split("=", 1) for line in out.splitlines() if "=" in line)


@pytest.mark.parametrize("name", ["setup.sh", "local_setup.sh", "setup.bash"])
def test_setup_files_put_the_prefix_on_the_search_paths(name):
    shell = "bash" if name.endswith(".bash") else "sh"
    env = _sourced(str(PREFIX / name), shell, AMENT_PREFIX_PATH="/opt/ros/other")
    assert env["AMENT_PREFIX_PATH"].split(":") == [str(PREFIX), "/opt/ros/other"]
    assert env["CMAKE_PREFIX_PATH"].split(":")[0] == str(PREFIX)
    assert env["PATH"].split(":")[0] == str(PREFIX / "bin")
    # sourcing twice adds nothing
    twice = subprocess.run([shell, "-c", f'. "{PREFIX / name}"; . "{PREFIX / name}"; '
                            'echo "$AMENT_PREFIX_PATH"'], env={"PATH": "/usr/bin:/bin"},
                           capture_output=True, text=True, check=True).stdout.strip()
    assert twice == str(PREFIX)


def test_activate_sets_and_deactivate_restores():
    script = (f'. "{PREFIX}/bin/activate" && echo "on=$AMENT_PREFIX_PATH" && deactivate && '
              'echo "off=${AMENT_PREFIX_PATH-unset}"')
    out = subprocess.run(["bash", "-c", script], env={"PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == [f"on={PREFIX}", "off=unset"]
