"""Pure helpers behind ``fracmon topic echo`` and ``fracmon topic hz`` (no rclpy import).

* :func:`message_to_data` turns a generated ROS message (anything with
  ``get_fields_and_field_types()``) into plain Python data — dicts in field order, lists, numbers,
  strings — optionally truncating long arrays and strings, or abbreviating them (``--no-arr``,
  ``--no-str``), like ``ros2 topic echo`` does; :func:`format_yaml` and :func:`format_json` render
  it, :func:`message_to_csv` gives ``ros2 topic echo --csv``'s line and :func:`select_field`
  its ``--field`` selection.
* :class:`RateWindow` keeps the arrival times of the last ``window`` messages and gives the
  statistics ``ros2 topic hz`` prints: average rate and the min / max / standard deviation of
  the intervals.
"""

from __future__ import annotations

import array
import json
import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import yaml

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["HzStats", "RateWindow", "format_hz", "format_json", "format_yaml", "message_to_csv",
           "message_to_data", "select_field"]

TRUNCATED = "..."


@dataclass(frozen=True)
class _Options:
    limit: int | None = None
    no_arr: bool = False
    no_str: bool = False


def _is_array(value: Any) -> bool:
    return isinstance(value, (list, tuple, bytes, bytearray, array.array)) or hasattr(
        value, "tolist") and not isinstance(value, (bool, int, float))


def array_info(value: Any, field_type: str) -> str:
    """``ros2 topic echo --no-arr``'s stand-in for an array field of type ``field_type`` (as
    ``get_fields_and_field_types()`` names it): ``<array type: double[3]>``, ``<sequence type:
    double, length: 300>``, ``<sequence type: double[10], length: 4>``."""
    if field_type.startswith("sequence<"):
        inner, _, bound = field_type[len("sequence<"):-1].partition(",")
        element = f"{inner.strip()}[{bound.strip()}]" if bound else inner.strip()
        return f"<sequence type: {element}, length: {len(value)}>"
    return f"<array type: {field_type}>"


def _plain(value: Any, opts: _Options, field_type: str | None = None) -> Any:
    if hasattr(value, "get_fields_and_field_types"):
        return _message(value, opts)
    if _is_array(value) and opts.no_arr and field_type is not None:
        return array_info(value, field_type)
    if isinstance(value, (bytes, bytearray)):
        value = list(value)
    elif isinstance(value, array.array) or hasattr(value, "tolist"):
        value = value.tolist()
    limit = opts.limit
    if isinstance(value, (list, tuple)):
        items = [_plain(v, opts) for v in (value if limit is None else value[:limit])]
        if limit is not None and len(value) > limit:
            items.append(TRUNCATED)
        return items
    if isinstance(value, str) and opts.no_str:
        return f"<string length: <{len(value)}>>"
    if isinstance(value, str) and limit is not None and len(value) > limit:
        return value[:limit] + TRUNCATED
    return value


def _message(msg: Any, opts: _Options) -> dict[str, Any]:
    return {name: _plain(getattr(msg, name), opts, ftype)
            for name, ftype in msg.get_fields_and_field_types().items()}


def message_to_data(msg: Any, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False) -> dict[str, Any]:
    """Fields of ``msg`` as a dict in declaration order (nested messages as dicts, arrays as
    lists). Arrays longer than ``truncate_length`` keep their first elements and end in
    ``'...'``; strings are cut the same way. None keeps everything. ``no_arr`` replaces every
    array field by :func:`array_info`, ``no_str`` every string by ``<string length: <n>>``."""
    return _message(msg, _Options(truncate_length, no_arr, no_str))


def _csv_text(value: Any) -> str:
    if isinstance(value, dict):
        return ",".join(_csv_text(v) for v in value.values())
    if isinstance(value, list):
        return ",".join(_csv_text(v) for v in value)
    return str(value)


def message_to_csv(msg: Any, truncate_length: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """``ros2 topic echo --csv``'s line: every field, nested ones flattened, comma-separated
    (Python's ``str`` of each number and string), truncation and abbreviation as in
    :func:`message_to_data`."""
    return _csv_text(message_to_data(msg, truncate_length, no_arr, no_str))


def select_field(msg: Any, path: str) -> Any:
    """``ros2 topic echo --field a.b``: the sub-field ``msg.a.b``; ConfigurationError naming it
    when the message has no such field."""
    parts = [p for p in path.split(".") if p]
    if not parts:
        raise ConfigurationError(f"invalid field {path!r}")
    value = msg
    for part in parts:
        fields = getattr(value, "get_fields_and_field_types", None)
        if fields is None or part not in fields():
            raise ConfigurationError(f"invalid field {path!r}: "
                                     f"{type(value).__name__} has no field {part!r}")
        value = getattr(value, part)
    return value


def plain_field_text(value: Any, as_json: bool = False) -> str:
    """What ``ros2 topic echo --field`` prints for a selected field that is not a message:
    ``print(value, end='\\n---\\n')`` (ros2topic/verb/echo.py), i.e. Python's ``str`` of the
    value as rclpy holds it — ``array('d', [0.5, 1.0])`` for a ``float64[]`` sequence (an
    ``array.array``), numpy's ``[0.5 1. ]`` for a ``float64[2]`` array, the repr of each
    message for a message sequence, never truncated; without the final newline. ``as_json``:
    one line of JSON instead (:func:`format_json`; arrays as lists, messages as objects),
    fracmon's ``--json``."""
    if not as_json:
        return f"{value}\n---"
    return format_json(_plain(value, _Options()))


class _Dumper(yaml.SafeDumper):
    """Block-style YAML like ``ros2 topic echo``, floats with full precision."""


def _represent_float(dumper: yaml.SafeDumper, value: float) -> yaml.Node:
    if math.isnan(value):
        text = ".nan"
    elif math.isinf(value):
        text = ".inf" if value > 0 else "-.inf"
    else:
        text = repr(value)
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


_Dumper.add_representer(float, _represent_float)


def format_yaml(data: dict[str, Any]) -> str:
    """``data`` as block YAML, keys in field order, ending in a newline."""
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True, width=100)


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def format_json(data: Any) -> str:
    """``data`` as one line of strict JSON (non-finite floats become the strings ``"NaN"``,
    ``"Infinity"``, ``"-Infinity"``)."""
    return json.dumps(_json_safe(data), separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class HzStats:
    """Rate statistics over a window of arrivals."""

    rate: float
    """Messages per second: 1 / mean interval."""
    min_interval: float
    max_interval: float
    std_interval: float
    """Population standard deviation of the intervals (s)."""
    window: int
    """Number of arrivals the statistics are computed from."""


class RateWindow:
    """Arrival times (s) of the last ``window`` messages (``None``: all)."""

    def __init__(self, window: int | None = 10000) -> None:
        if window is not None and window < 2:
            raise ConfigurationError(f"window must be at least 2 messages, got {window}")
        self._times: deque[float] = deque(maxlen=window)

    def add(self, t: float) -> None:
        """Record one arrival at time ``t`` (s, any monotonic origin)."""
        self._times.append(float(t))

    def extend(self, times: Iterable[float]) -> None:
        """Record several arrivals."""
        for t in times:
            self.add(t)

    def __len__(self) -> int:
        return len(self._times)

    def stats(self) -> HzStats | None:
        """Statistics of the window; None with fewer than two arrivals."""
        if len(self._times) < 2:
            return None
        times = list(self._times)
        intervals = [b - a for a, b in zip(times, times[1:], strict=False)]
        mean = sum(intervals) / len(intervals)
        var = sum((d - mean) ** 2 for d in intervals) / len(intervals)
        return HzStats(
            rate=1.0 / mean if mean > 0 else math.inf,
            min_interval=min(intervals), max_interval=max(intervals),
            std_interval=math.sqrt(var), window=len(times))


def format_hz(stats: HzStats) -> str:
    """The two lines ``ros2 topic hz`` prints."""
    return (f"average rate: {stats.rate:.3f}\n"
            f"\tmin: {stats.min_interval:.3f}s max: {stats.max_interval:.3f}s "
            f"std dev: {stats.std_interval:.5f}s window: {stats.window}")
