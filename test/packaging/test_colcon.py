"""The README's ``colcon build`` command, run in a workspace holding this repository as
``src/fracmon_ros``, builds both packages — fracmon_ros (the repository root, ament_python) and
fracmon_msgs (``msg_defs/``, ament_cmake, found through the command's second base path) — and the
install space is what ``ros2 run`` and launch_ros look in:
``install/fracmon_ros/lib/fracmon_ros/<exe>``, the ament index markers, ``share/<pkg>/package.xml``,
the launch and params files; an executable started from there, with only ``install/setup.sh``
sourced, runs the installed package.

colcon comes from PyPI (``requirements/colcon.txt``) into a scratch directory on ``PYTHONPATH``,
run on the venv's interpreter (whose ROS wheels the CMake build finds through
``CMAKE_PREFIX_PATH``); nothing is installed into the venv. A build takes about a minute."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
PREFIX = Path(sys.prefix)
README_COMMAND = re.compile(r"^colcon build\b.*$", re.MULTILINE)
SCRIPTS = list(tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))[
    "project"]["scripts"])


@pytest.fixture(scope="module")
def colcon_env(tmp_path_factory) -> dict[str, str]:
    target = tmp_path_factory.mktemp("colcon")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--disable-pip-version-check", "--target", str(target),
                    "-r", str(REPO / "requirements" / "colcon.txt")],
                   check=True, timeout=600)
    env = {key: value for key, value in os.environ.items()
           if key not in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "PYTHONPATH", "COLCON_HOME")}
    return {**env, "PYTHONPATH": str(target), "AMENT_PREFIX_PATH": str(PREFIX),
            "CMAKE_PREFIX_PATH": str(PREFIX), "PATH": f"{PREFIX / 'bin'}:{env['PATH']}",
            "COLCON_HOME": str(target / "home"), "OPENBLAS_NUM_THREADS": "1"}


def readme_command() -> list[str]:
    """The one ``colcon build …`` line of README.md, as arguments after ``colcon``."""
    found = README_COMMAND.findall((REPO / "README.md").read_text(encoding="utf-8"))
    assert len(found) == 1, f"README.md has {len(found)} 'colcon build' lines: {found}"
    return shlex.split(found[0])[1:]


def test_readme_command_names_both_packages(colcon_env, tmp_path: Path):
    """The README's command line, with ``list`` for ``build``, finds exactly the two packages
    (a workspace clone named as the README says); without its base paths colcon stops at the
    repository root and misses fracmon_msgs."""
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "fracmon_ros").symlink_to(REPO)
    args = readme_command()
    assert args[0] == "build"
    listed = _colcon(colcon_env, tmp_path, "list", *args[1:])
    assert sorted(listed.splitlines()) == [
        "fracmon_msgs\tsrc/fracmon_ros/msg_defs\t(ros.ament_cmake)",
        "fracmon_ros\tsrc/fracmon_ros\t(ros.ament_python)"]
    assert _colcon(colcon_env, tmp_path, "list").splitlines() == [
        "fracmon_ros\tsrc/fracmon_ros\t(ros.ament_python)"]


@pytest.fixture(scope="module")
def workspace(colcon_env, tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("ws")
    (ws / "src").mkdir()
    (ws / "src" / "fracmon_ros").symlink_to(REPO)
    _colcon(colcon_env, ws, *readme_command(), "--event-handlers", "console_cohesion+")
    return ws


def _colcon(env: dict[str, str], cwd: Path, *args: str) -> str:
    done = subprocess.run([sys.executable, "-m", "colcon", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return done.stdout


def test_install_space_layout(workspace: Path):
    ros, msgs = workspace / "install" / "fracmon_ros", workspace / "install" / "fracmon_msgs"
    for name in SCRIPTS:
        exe = ros / "lib" / "fracmon_ros" / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    index = "share/ament_index/resource_index/packages"
    assert (ros / index / "fracmon_ros").is_file() and (msgs / index / "fracmon_msgs").is_file()
    assert (ros / "share" / "fracmon_ros" / "package.xml").read_bytes() == (
        REPO / "package.xml").read_bytes()
    for pattern in ("config/*.yaml", "launch/*.launch.xml"):
        assert sorted(p.name for p in (ros / "share" / "fracmon_ros").glob(pattern)) == sorted(
            p.name for p in REPO.glob(pattern))
    for msg in (REPO / "msg_defs" / "msg").glob("*.msg"):
        assert (msgs / "share" / "fracmon_msgs" / "msg" / msg.name).is_file()


def test_sourced_install_runs_the_nodes(workspace: Path):
    """``. install/setup.sh`` puts both packages on the ament prefix path and their Python
    packages on ``PYTHONPATH``; the identifier in ``lib/fracmon_ros`` (what ``ros2 run
    fracmon_ros identifier`` runs) starts and refuses an invalid parameter with exit status 2.
    (Which copy it imports is not checked here: the venv's editable install of fracmon_ros takes
    precedence over ``PYTHONPATH``; on a ROS install there is only the installed one.)"""
    script = (f'. "{workspace}/install/setup.sh" && echo "$AMENT_PREFIX_PATH" && '
              'echo "$PYTHONPATH" && '
              f'"{workspace}/install/fracmon_ros/lib/fracmon_ros/identifier" --ros-args '
              '-p hops:=0')
    env = {"PATH": "/usr/bin:/bin", "HOME": str(workspace), "ROS_DOMAIN_ID": "0",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "AMENT_PREFIX_PATH": str(PREFIX)}
    done = subprocess.run(["sh", "-c", script], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    install = workspace / "install"
    ament, python = done.stdout.splitlines()[:2]
    assert ament.split(":")[:2] == [str(install / p) for p in ("fracmon_ros", "fracmon_msgs")]
    site = install / "fracmon_ros" / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    assert str(site / "site-packages") in python.split(":")
    assert (site / "site-packages" / "fracmon_ros" / "nodes" / "identifier.py").is_file()
    assert "hops" in done.stderr and "Traceback" not in done.stderr
