"""What a simulator publishes when it plays a rig: the standard sensor messages ``sensor_bridge``
reads (``output: sensors`` on ``network_sim`` and ``walker_sim``).

Parameters (:data:`SENSOR_OUTPUT_PARAMS`): ``output`` (``sample_block`` or ``sensors``),
``sensor_rate`` (Hz), ``sensor_jitter`` (fraction of the period, uniform), ``sensor_drop``
(probability a message is lost), ``displacement_type`` (``joint_state`` or ``point``).
Topics: ``force`` (``geometry_msgs/WrenchStamped``, ``wrench.force.x``) and ``displacement``
(``sensor_msgs/JointState`` with the one joint ``drive``, or ``geometry_msgs/PointStamped``,
``point.x``), reliable with a writer history deep enough for a whole block's messages, which a
simulator publishes at once.
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fracmon_ros.core.simulation.sensors import SensorMessages

from ..ros.params import Param
from ..ros.sensors import DISPLACEMENT_TYPES, displacement_message, force_message

__all__ = ["SENSOR_OUTPUT_PARAMS", "SENSOR_QOS", "SensorPublisher", "FORCE_TOPIC",
           "DISPLACEMENT_TOPIC", "JOINT"]

FORCE_TOPIC = "force"
DISPLACEMENT_TOPIC = "displacement"
JOINT = "drive"

SENSOR_OUTPUT_PARAMS = (
    Param("output", "sample_block", "Publish response SampleBlocks, or what a rig's sensors "
          "would (WrenchStamped on force, displacement_type on displacement).",
          choices=("sample_block", "sensors")),
    Param("sensor_rate", 200.0, "Sensor output: message rate of each sensor (Hz).", low=1e-3,
          high=1e6),
    Param("sensor_jitter", 0.0, "Sensor output: timing jitter, uniform, as a fraction of the "
          "period.", low=0.0, high=0.49),
    Param("sensor_drop", 0.0, "Sensor output: probability that a message is lost.", low=0.0,
          high=0.99),
    Param("displacement_type", "joint_state", "Sensor output: message of the displacement "
          "sensor.", choices=tuple(t for t in DISPLACEMENT_TYPES if t != "pose")),
)

SENSOR_QOS = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class SensorPublisher:
    """The two sensor publishers of a simulator; :meth:`publish` sends a block's messages in
    stamp order (as they would arrive from two sensors)."""

    def __init__(self, node: Node, displacement_type: str, frame: str) -> None:
        self.kind = displacement_type
        self.frame = frame
        self.force_pub = node.create_publisher(type(force_message(0.0, 0.0)), FORCE_TOPIC,
                                               SENSOR_QOS)
        self.disp_pub = node.create_publisher(
            type(displacement_message(displacement_type, 0.0, 0.0)), DISPLACEMENT_TOPIC,
            SENSOR_QOS)
        self.sent = 0

    def publish(self, m: SensorMessages) -> None:
        events = sorted([(t, 0, v) for t, v in zip(m.force_stamps, m.force, strict=True)]
                        + [(t, 1, v) for t, v in zip(m.displacement_stamps, m.displacement,
                                                     strict=True)])
        for stamp, which, value in events:
            if which == 0:
                self.force_pub.publish(force_message(stamp, value, "force.x", self.frame))
            else:
                self.disp_pub.publish(displacement_message(self.kind, stamp, value, "x", JOINT,
                                                           self.frame))
        self.sent += len(events)
