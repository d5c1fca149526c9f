"""The command line's edges: negative and huge numbers for ``param set``, demo run directories
created at once by many processes, DDS security asked of a middleware without it."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType as P

from fracmon_ros.cli import build_parser
from fracmon_ros.ros_cli.param_client import ValueNotSendable, parse_value


@pytest.mark.parametrize("text", ["-1e308", "-1E-5", "-2.5", "-.5", "-7", "-.inf"])
def test_param_set_takes_negative_numbers_as_values(text: str) -> None:
    args = build_parser("param").parse_args(["param", "set", "/x/identifier", "n_sigma", text])
    assert args.value == text


def test_exponent_numbers_are_doubles_for_a_double_parameter() -> None:
    assert parse_value("1e308", P.PARAMETER_DOUBLE) == pytest.approx(1e308, rel=1e-15)
    assert parse_value("-1e308", P.PARAMETER_DOUBLE) == pytest.approx(-1e308, rel=1e-15)
    assert parse_value("1E-3", P.PARAMETER_DOUBLE) == pytest.approx(1e-3, rel=1e-15)
    with pytest.raises(ValueNotSendable, match="1e309 is out of range of a double"):
        parse_value("1e309", P.PARAMETER_DOUBLE)
    assert parse_value("1e3", P.PARAMETER_STRING) == "1e3"  # a string stays text


def _make_run_dir(out: str) -> str:
    from fracmon_ros.commands.demos.processes import new_run_dir

    return str(new_run_dir(Path(out)))


def test_run_directories_created_at_once_are_distinct(tmp_path: Path) -> None:
    with ProcessPoolExecutor(8) as pool:
        dirs = list(pool.map(_make_run_dir, [str(tmp_path)] * 16))
    assert len(set(dirs)) == 16
    assert all((Path(d) / "logs").is_dir() for d in dirs)


def test_security_requested_without_plugins_is_one_line(tmp_path: Path) -> None:
    env = {**os.environ, "ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce",
           "ROS_SECURITY_KEYSTORE": str(tmp_path / "no-keystore")}
    done = subprocess.run([sys.executable, "-m", "fracmon_ros.cli", "topic", "list"],
                          env=env, capture_output=True, text=True, timeout=60)
    lines = [x for x in done.stderr.splitlines() if x.strip()]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and "cannot provide DDS security" in lines[0], done.stderr
    assert "docs/security.md" in lines[0]
