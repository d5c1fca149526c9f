"""The ros2cli-like sub-commands: ``fracmon topic``, ``param``, ``node``, ``interface``, ``bag``."""
