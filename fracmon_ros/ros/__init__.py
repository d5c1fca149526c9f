"""rclpy helpers of the nodes (commands may use them too): every node's base class
(``node.py``: no default QoS-event handlers), declared parameters (``params.py``),
topic names, QoS profiles and message conversions (``topics.py``), ``/diagnostics``
(``diagnostics.py``) and its fleet summary (``fleet.py``), sensor outputs (``sensors.py``), and
what a running process needs (``runtime.py``: message types, QoS of recorded topics, spinning,
stop signals)."""
