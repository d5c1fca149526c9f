"""Standard sensor messages → one stamped number (what ``sensor_bridge`` reads).

* force: ``geometry_msgs/WrenchStamped`` — one component of ``wrench.force`` or
  ``wrench.torque`` (``"force.x"`` … ``"torque.z"``);
* displacement: ``sensor_msgs/JointState`` (the ``position`` of one named joint),
  ``geometry_msgs/PointStamped`` (``point.<axis>``) or ``geometry_msgs/PoseStamped``
  (``pose.position.<axis>``).

Each reader returns ``(stamp, value, frame_id)`` or raises :class:`SensorMessageError` naming
what is missing; the stamp is ``header.stamp`` in seconds (0 when the publisher left it unset).
:func:`force_message` and :func:`displacement_message` build the same messages (the simulators'
sensor output), so one module defines where the number sits in each message.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState

from fracmon_ros.core.errors import ConfigurationError, InputDataError

from .topics import from_time, to_time

__all__ = ["FORCE_COMPONENTS", "DISPLACEMENT_TYPES", "AXES", "SensorMessageError",
           "force_reader", "displacement_reader", "force_message", "displacement_message"]

FORCE_COMPONENTS = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
DISPLACEMENT_TYPES = {"joint_state": JointState, "point": PointStamped, "pose": PoseStamped}
AXES = ("x", "y", "z")

Reading = tuple[float, float, str]


class SensorMessageError(InputDataError):
    """A sensor message that does not hold the configured quantity (e.g. no such joint)."""


def _component(component: str) -> tuple[str, str]:
    """``("force", "x")`` of ``"force.x"``, or the refusal naming the choices."""
    if component not in FORCE_COMPONENTS:
        raise ConfigurationError(f"force component must be one of {FORCE_COMPONENTS}, got "
                                 f"{component!r}")
    part, axis = component.split(".")
    return part, axis


def _check_displacement(kind: str, axis: str) -> None:
    if kind not in DISPLACEMENT_TYPES:
        raise ConfigurationError(f"displacement type must be one of "
                                 f"{tuple(DISPLACEMENT_TYPES)}, got {kind!r}")
    if axis not in AXES:
        raise ConfigurationError(f"axis must be one of {AXES}, got {axis!r}")


def force_reader(component: str) -> Callable[[WrenchStamped], Reading]:
    """Reader of ``wrench.<component>`` of a WrenchStamped."""
    part, axis = _component(component)

    def read(msg: WrenchStamped) -> Reading:
        return (from_time(msg.header.stamp), float(getattr(getattr(msg.wrench, part), axis)),
                msg.header.frame_id)

    return read


def displacement_reader(kind: str, axis: str = "x", joint: str = ""
                        ) -> tuple[type, Callable[[Any], Reading]]:
    """Message type and reader of the displacement: a joint's position, or one axis of a point
    or pose.  ``joint`` empty: the first joint of each JointState."""
    _check_displacement(kind, axis)
    if kind == "joint_state":
        def read_joint(msg: JointState) -> Reading:
            if joint:
                try:
                    i = list(msg.name).index(joint)
                except ValueError:
                    raise SensorMessageError(f"joint {joint!r} not in JointState.name "
                                             f"{list(msg.name)[:8]}") from None
            else:
                i = 0
            if i >= len(msg.position):
                raise SensorMessageError(f"JointState has no position for joint "
                                         f"{joint or '#0'!r} ({len(msg.position)} positions)")
            return from_time(msg.header.stamp), float(msg.position[i]), msg.header.frame_id

        return JointState, read_joint
    if kind == "point":
        return PointStamped, lambda msg: (from_time(msg.header.stamp),
                                          float(getattr(msg.point, axis)), msg.header.frame_id)
    return PoseStamped, lambda msg: (from_time(msg.header.stamp),
                                     float(getattr(msg.pose.position, axis)),
                                     msg.header.frame_id)


def force_message(stamp: float, value: float, component: str = "force.x",
                  frame: str = "") -> WrenchStamped:
    """A WrenchStamped holding ``value`` in ``wrench.<component>``."""
    part, axis = _component(component)
    msg = WrenchStamped()
    msg.header.stamp = to_time(stamp)
    msg.header.frame_id = frame
    setattr(getattr(msg.wrench, part), axis, float(value))
    return msg


def displacement_message(kind: str, stamp: float, value: float, axis: str = "x",
                         joint: str = "", frame: str = ""):
    """A JointState (one joint ``joint`` at ``value``), PointStamped or PoseStamped (``value`` on
    ``axis``) — the inverse of :func:`displacement_reader`."""
    _check_displacement(kind, axis)
    msg = DISPLACEMENT_TYPES[kind]()
    msg.header.stamp = to_time(stamp)
    msg.header.frame_id = frame
    if kind == "joint_state":
        msg.name = [joint]
        msg.position = [float(value)]
    elif kind == "point":
        setattr(msg.point, axis, float(value))
    else:
        setattr(msg.pose.position, axis, float(value))
    return msg
