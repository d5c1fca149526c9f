"""Bag input/output without rclpy: rosbag2 directories with MCAP storage, via rosbags and mcap.

* :mod:`.typedefs` — message definitions (``.msg`` text, RIHS01 hashes) for embedding;
* :mod:`.writer` — :class:`BagWriter`, the recorder's growing, regularly flushed bag;
* :mod:`.reader` — :func:`inspect_bag` (integrity check and summary), :class:`BagReader`;
* :mod:`.recover` — :func:`recover_bag`, rebuilding a bag whose recorder was killed;
* :mod:`.qos` — QoS policy choices for recording and replay;
* :mod:`.playback` — :class:`PlaybackClock`, replay timing;
* :mod:`.select` — :class:`TopicFilter`, topic selection.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .errors import BagError
    from .playback import PlaybackClock
    from .reader import BagReader, BagSummary, TopicSummary, inspect_bag, scan_mcap
    from .recover import RecoveryReport, recover_bag
    from .select import TopicFilter
    from .typedefs import MessageDefinition, TypeDefinitions, normalize_typename
    from .writer import BagWriter, default_output_path

_HOME = {
    "BagError": "errors", "PlaybackClock": "playback", "BagReader": "reader",
    "BagSummary": "reader", "TopicSummary": "reader", "inspect_bag": "reader",
    "scan_mcap": "reader", "RecoveryReport": "recover", "recover_bag": "recover",
    "TopicFilter": "select", "MessageDefinition": "typedefs", "TypeDefinitions": "typedefs",
    "normalize_typename": "typedefs", "BagWriter": "writer", "default_output_path": "writer",
}
"""Public name → submodule defining it."""

__all__ = [
    "BagError",
    "BagReader",
    "BagSummary",
    "BagWriter",
    "MessageDefinition",
    "PlaybackClock",
    "RecoveryReport",
    "TopicFilter",
    "TopicSummary",
    "TypeDefinitions",
    "default_output_path",
    "inspect_bag",
    "normalize_typename",
    "recover_bag",
    "scan_mcap",
]


def __getattr__(name: str) -> Any:
    """The public names, imported from their submodule on first use (PEP 562): every node
    imports :mod:`.qos` through this package, and must not pay for mcap and the rosbags reader
    and writer (~0.1 s CPU) unless it reads or writes bags."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    globals()[name] = value
    return value
