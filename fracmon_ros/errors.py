"""Exceptions shared by the command line and the nodes.

:class:`UsageError` is the command line's own: an argument or file the user has to fix.  With
the core's :class:`~fracmon_ros.core.errors.FracmonError` family (bad input data, bad
configuration, numerical failure) it makes the one family ``fracmon`` reports in one line with
exit status 2; any other exception is a bug and shows its traceback.
"""

from fracmon_ros.core.errors import FracmonError

__all__ = ["ToolAnswer", "UsageError"]


class UsageError(FracmonError):
    """An input the user has to fix; the message says what and how."""


class ToolAnswer(FracmonError):
    """An outcome the ``ros2`` tools report with their message alone on stderr and exit status 1
    (``Node not found``, ``Unknown topic '/x'``); the stand-ins answer the same way."""
