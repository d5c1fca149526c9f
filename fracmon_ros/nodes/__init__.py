"""ROS 2 executables: thin adapters between parameters/messages and :mod:`fracmon_ros.core`.

Importing this package (which every node entry point does before numpy) makes BLAS
single-threaded unless the caller chose otherwise (:mod:`fracmon_ros.blas`, which says why).
"""

import fracmon_ros.blas  # noqa: F401  (before numpy: sets the BLAS thread variables)
