"""``walker_sim``'s topics and messages: joint states, gait metrics and response blocks.

The conversions of :mod:`fracmon_ros.core.walker.sim`'s blocks to ROS messages, every stamp in
sample time (s since the start of the run; a block's stamp is that of its first sample).
"""

from __future__ import annotations

from fracmon_msgs.msg import GaitMetrics, SampleBlock
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from fracmon_ros.core.walker.probe import ProbeBlock, force_label
from fracmon_ros.core.walker.sim import controller_name, response_force_values
from fracmon_ros.core.walker.simulate import StepRecord
from fracmon_ros.core.walker.stream import StreamBlock

from .topics import block_msg, to_time

__all__ = ["FRAME", "GAIT_QOS", "GAIT_TOPIC", "JOINT_QOS", "JOINT_TOPIC", "gait_metrics_msg",
           "joint_state_msgs", "probe_response_msg", "response_msg"]

JOINT_TOPIC = "joint_states"
GAIT_TOPIC = "gait_metrics"
JOINT_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
GAIT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
FRAME = "walker"


def joint_state_msgs(block: StreamBlock, every: int = 1) -> list[JointState]:
    """One ``JointState`` per ``every``-th sample (global index multiple of ``every``)."""
    out = []
    start = (-block.first_index) % every
    for i in range(start, block.count, every):
        msg = JointState()
        msg.header.stamp = to_time(float(block.t[i]))
        msg.header.frame_id = FRAME
        msg.name = ["theta1", "theta2"]
        msg.position = [float(block.theta1[i]), float(block.theta2[i])]
        msg.velocity = [float(block.dtheta1[i]), float(block.dtheta2[i])]
        msg.effort = [float(block.u[i]), 0.0]
        out.append(msg)
    return out


def gait_metrics_msg(step: StepRecord, q: float) -> GaitMetrics:
    """The ``GaitMetrics`` of one step, stamped with the sample time of its heel strike."""
    msg = GaitMetrics()
    msg.header.stamp = to_time(step.t_end)
    msg.header.frame_id = FRAME
    msg.step_index = int(step.index)
    msg.step_time = float(step.duration)
    msg.step_length = float(step.length)
    msg.speed = float(step.speed)
    msg.int_abs_h = float(step.int_abs_h)
    msg.int_abs_u = float(step.int_abs_u)
    msg.peak_abs_u = float(step.peak_abs_u)
    msg.q = float(q)
    msg.controller = controller_name(q)
    return msg


def response_msg(block: StreamBlock, sequence: int, force: str = "minus_v",
                 gains: tuple[float, float] | None = None) -> SampleBlock:
    """The block as a ``SampleBlock``: force = ``−v`` (``minus_v`` or ``auto``), hip torque
    (``torque``) or the controller's ``D^q h`` estimate ``(−v − K_P h)/K_D`` (``derivative``,
    needs ``gains = (K_P, K_D)``); displacement = ``h``."""
    values, name, unit = response_force_values(block, force, gains)
    msg = block_msg(block.first_index, block.sample_period, 0.0, values, block.h, sequence,
                    FRAME, "walker_sim")
    msg.force_name, msg.force_unit = name, unit
    msg.displacement_name, msg.displacement_unit = "h", "rad"
    return msg


def probe_response_msg(block: ProbeBlock, sequence: int, force: str = "derivative"
                       ) -> SampleBlock:
    """A controller-probe block as a ``SampleBlock`` stamped with the sample time of its first
    sample: force = the controller's ``D^q h`` estimate (``derivative``) or ``−v``
    (``minus_v``), displacement = the probe signal ``h``."""
    msg = block_msg(block.first_index, block.sample_period, 0.0, block.force(force), block.h,
                    sequence, FRAME, "walker_sim")
    msg.force_name, msg.force_unit = force_label(force)
    msg.displacement_name, msg.displacement_unit = "h", "rad"
    return msg
