"""The fracmon_msgs interface package: generated types, CDR round trip and type hashes.

Checks that the five message types import, keep their constants, survive rclpy's CDR
serialisation with arrays intact, and that rosbags (which the recorder uses to write bags
from the ``.msg`` text) computes the same RIHS01 type hash as the ROS build generated.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from fracmon_msgs.msg import DamageAlert, ExcitationPlan, GaitMetrics, OrderEstimate, SampleBlock
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
MESSAGE_TYPES = {
    "SampleBlock": SampleBlock,
    "ExcitationPlan": ExcitationPlan,
    "OrderEstimate": OrderEstimate,
    "DamageAlert": DamageAlert,
    "GaitMetrics": GaitMetrics,
}


def _installed_share_dir() -> Path:
    """Return the installed ``share/fracmon_msgs`` directory.

    Looks in ``AMENT_PREFIX_PATH`` (colcon/ROS installs) and then in ``sys.prefix``
    (the venv root, where the pip-built wheel installs).
    """
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / "fracmon_msgs"
        if (candidate / "package.xml").is_file():
            return candidate
    raise FileNotFoundError(f"share/fracmon_msgs not found under any of {prefixes}")


def _rosbags_hash(name: str) -> str:
    """RIHS01 hash rosbags computes for ``fracmon_msgs/msg/<name>`` from the source .msg."""
    typestore = get_typestore(Stores.ROS2_KILTED)
    typename = f"fracmon_msgs/msg/{name}"
    text = (MSG_DIR / f"{name}.msg").read_text(encoding="utf-8")
    typestore.register(get_types_from_msg(text, typename))
    return typestore.hash_rihs01(typename)


def test_all_types_construct() -> None:
    """Every message type constructs with defaults and reports its ROS type name."""
    for name, cls in MESSAGE_TYPES.items():
        msg = cls()
        assert type(msg).__name__ == name
        assert cls.__module__.startswith("fracmon_msgs.msg")


def test_constants() -> None:
    """Enumeration constants have the documented values."""
    assert ExcitationPlan.KIND_MULTISINE == 0
    assert ExcitationPlan.KIND_STEPPED_SINE == 1
    assert ExcitationPlan.KIND_CHIRP == 2
    assert (DamageAlert.OK, DamageAlert.WARN, DamageAlert.ERROR) == (0, 1, 2)
    assert DamageAlert.KIND_UNKNOWN == 0
    assert DamageAlert.KIND_STIFFNESS_LOSS == 1
    assert DamageAlert.KIND_DAMPING_LOSS == 2
    assert DamageAlert.KIND_STIFFENING == 3
    assert DamageAlert.KIND_DAMPING_INCREASE == 4


def test_sample_block_round_trip() -> None:
    """A SampleBlock survives CDR serialisation bit for bit, arrays included."""
    rng = np.random.default_rng(20180101)
    force = rng.standard_normal(1000)
    displacement = np.cumsum(rng.standard_normal(1000)) * 1e-3

    msg = SampleBlock()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 340_000_000
    msg.header.frame_id = "tree7"
    msg.sample_period = 0.01
    msg.sequence = 2**40 + 3
    msg.first_sample_index = 123_456_789_012
    msg.force = force.tolist()
    msg.displacement = displacement.tolist()
    msg.force_name = "F_in"
    msg.force_unit = "N"
    msg.displacement_name = "x_in"
    msg.displacement_unit = "m"
    msg.source = "network_sim"

    data = serialize_message(msg)
    assert isinstance(data, bytes)
    assert len(data) > 16 * 1000
    back = deserialize_message(data, SampleBlock)

    assert back == msg
    np.testing.assert_array_equal(np.asarray(back.force), force)
    np.testing.assert_array_equal(np.asarray(back.displacement), displacement)
    assert back.header.frame_id == "tree7"
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (12, 340_000_000)
    assert back.sequence == 2**40 + 3
    assert back.first_sample_index == 123_456_789_012
    assert back.source == "network_sim"


def test_order_estimate_nan_and_strings_round_trip() -> None:
    """NaN confidence bounds and string arrays survive serialisation."""
    est = OrderEstimate()
    est.orders = [k / 6 for k in range(14)]
    est.coefficients = [0.0] * 14
    est.dominant_order = 0.5
    est.dominant_order_ci_low = math.nan
    est.model = "562 / (s^(11/6) + 11 s^(2/3) + 776 s^(1/2) + 10)"
    back = deserialize_message(serialize_message(est), OrderEstimate)
    assert math.isnan(back.dominant_order_ci_low)
    assert list(back.orders) == list(est.orders)
    assert back.model == est.model

    alert = DamageAlert(level=DamageAlert.WARN, kind=DamageAlert.KIND_STIFFNESS_LOSS)
    alert.suspected_components = ["spring:1:1", "spring:2:1"]
    alert.likelihoods = [0.7, 0.2]
    back_alert = deserialize_message(serialize_message(alert), DamageAlert)
    assert back_alert.suspected_components == ["spring:1:1", "spring:2:1"]
    assert back_alert.kind == DamageAlert.KIND_STIFFNESS_LOSS


@pytest.mark.parametrize("name", sorted(MESSAGE_TYPES))
def test_rosbags_type_hash_matches_ros_build(name: str) -> None:
    """rosbags' RIHS01 hash of the .msg text equals the hash the rosidl build generated."""
    description = json.loads(
        (_installed_share_dir() / "msg" / f"{name}.json").read_text(encoding="utf-8")
    )
    hashes = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    assert _rosbags_hash(name) == hashes[f"fracmon_msgs/msg/{name}"]


def test_installed_msg_text_matches_source() -> None:
    """The installed .msg files are the ones in msg_defs/ (the venv is not stale)."""
    share = _installed_share_dir()
    for name in MESSAGE_TYPES:
        installed = (share / "msg" / f"{name}.msg").read_text(encoding="utf-8")
        assert installed == (MSG_DIR / f"{name}.msg").read_text(encoding="utf-8"), name
