"""The one exception of :mod:`fracmon_ros.bagio`."""

from __future__ import annotations

from fracmon_ros.core.errors import InputDataError

__all__ = ["BagError"]


class BagError(InputDataError):
    """A bag (or a message type) that cannot be used; the text names the path and the problem.

    Unusable input data (a ``ValueError`` too), so the ``fracmon`` command line reports it in one
    line with exit status 2.
    """
