"""rclpy helpers of the command-line tools (not used by nodes): graph queries and the command's
own node (``graph.py``), the parameter-service client (``param_client.py``), message
introspection for ``fracmon topic echo/hz`` (``introspection.py``)."""
