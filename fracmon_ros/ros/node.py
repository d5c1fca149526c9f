"""The base class of every fracmon node: rclpy's ``Node`` without its default event handlers.

rclpy gives every publisher and subscription two QoS-event handlers unless told otherwise (a
log line when an endpoint of incompatible QoS or type is discovered).  Each is a *waitable*,
and rclpy 9's ``SingleThreadedExecutor`` rebuilds its wait set in Python at every wait: it
enters every waitable's context, adds it, and then looks each waitable of every node up in the
list of all of them (``wt in waitables``), so the cost of a wait grows with the square of their
number.  A formation host of 25 formations has 800 such handlers (about 5 publishers and
subscriptions per node, with ``/parameter_events`` and ``/diagnostics``); without them a wait
costs less than half (``benchmarks/bench_host_wait.py``; BENCHMARKS.md, "Formation host:
executor waits").

What is given up is one warning line on *our* side of an incompatible connection.  The other
side keeps its own (rclcpp and rclpy nodes, ``ros2 topic echo`` among them, log "offering /
requesting incompatible QoS" by default), the recorder checks the QoS of what it records
itself, and the identifier's ``/diagnostics`` lists the publishers of its inputs.  A node that
wants an event passes its own ``event_callbacks``; they are used as given.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

__all__ = ["FracmonNode"]


class FracmonNode(Node):
    """``rclpy.node.Node`` whose publishers and subscriptions have no default event handlers
    (``/parameter_events`` included: ``Node.__init__`` creates it through
    :meth:`create_publisher`)."""

    def create_publisher(self, *args: Any, event_callbacks: PublisherEventCallbacks | None = None,
                         **kwargs: Any):  # noqa: ANN201 - rclpy's Publisher
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(*args, event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, *args: Any,
                            event_callbacks: SubscriptionEventCallbacks | None = None,
                            **kwargs: Any):  # noqa: ANN201 - rclpy's Subscription
        if event_callbacks is None:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(*args, event_callbacks=event_callbacks, **kwargs)
