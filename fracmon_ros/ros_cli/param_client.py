"""Client side of the standard parameter services (``/NODE/get_parameters``, ``set_parameters``,
``list_parameters``, ``describe_parameters``), synchronous, for ``fracmon param`` and for any
tool that changes a running node (e.g. injecting damage into ``network_sim``).

>>> client = ParameterClient(node, "/coverage/network_sim", timeout=5.0)   # doctest: +SKIP
>>> client.set("damage", "spring:1:1=0.1")                                  # doctest: +SKIP
SetOutcome(name='damage', value='spring:1:1=0.1', successful=True, reason='')

Values typed on a command line are parsed as YAML, like ``ros2 param set`` does (``true``, ``3``,
``2.5``, ``[1, 2]``, ``[a, b]``, anything else a string).  A parameter with ``dynamic_typing``
gets exactly the type ``ros2 param set`` would send (so ``"[spring:1:1=0.1]"`` is a string list,
``"spring:1:1=0.1"`` a string).  For a statically typed parameter the value is converted to the
declared type where that is lossless (``3`` for a double becomes ``3.0``, ``5`` for a string
parameter stays the text ``5``, a scalar for a string array becomes a one-element list); a YAML
list for a string parameter is refused (``ros2 param set`` would send a string array, which the
node refuses as the wrong type) with the hint to quote it.  Integers outside 64 bits and numbers
beyond the range of a double are refused here, with one line naming the value: the service
message cannot carry them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import yaml
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name

from ..ros.runtime import spin_until
from .graph import resolve_node_name

__all__ = [
    "ParameterClient",
    "ParameterServiceError",
    "SetOutcome",
    "ValueNotSendable",
    "format_value",
    "name_error_reason",
    "parse_value",
]

_TYPE_NAMES = {
    ParameterType.PARAMETER_NOT_SET: "not set",
    ParameterType.PARAMETER_BOOL: "boolean",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "boolean array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
}


class ParameterServiceError(ValueError):
    """The node or parameter does not exist, or a service call did not answer."""


class NodeNotFound(ParameterServiceError):
    """The target node's parameter services did not appear in time."""


class ParameterNotDeclared(ParameterServiceError):
    """The target node has no parameter of that name."""


@dataclass(frozen=True)
class SetOutcome:
    """Result of one set request (``SetParametersResult`` plus what was sent)."""

    name: str
    value: Any
    successful: bool
    reason: str


def type_name(ptype: int) -> str:
    """``ParameterType`` value -> ``double``, ``string array``, ... (the words of ``ros2 param``)"""
    return _TYPE_NAMES.get(ptype, f"type {ptype}")


_INT64 = (-(2**63), 2**63 - 1)


class ValueNotSendable(ValueError):
    """A command-line value that cannot be sent as the parameter's type (the text says why)."""


def _checked_int(value: int) -> int:
    if not _INT64[0] <= value <= _INT64[1]:
        raise ValueNotSendable(f"{value} is out of range of a 64-bit integer "
                               f"({_INT64[0]} … {_INT64[1]})")
    return value


def _checked_float(value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:
        raise ValueNotSendable(f"{value} is out of range of a double "
                               "(about ±1.8e308)") from None


_EXPONENT_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")
"""A number in exponent form without a dot (``1e308``, ``-1E-5``): YAML 1.1 (PyYAML, ``ros2
param set``) reads it as text, YAML 1.2 and every other reader as a number; for a parameter
declared double it is the number (a dynamically typed one gets what ``ros2 param set`` sends)."""


def _exponent_float(text: str) -> float | None:
    """The double of ``text`` in :data:`_EXPONENT_FLOAT` form (else None); one beyond a
    double's range is refused rather than sent as infinity."""
    if not _EXPONENT_FLOAT.fullmatch(text.strip()):
        return None
    value = float(text)
    if math.isinf(value):
        raise ValueNotSendable(f"{text.strip()} is out of range of a double (about ±1.8e308)")
    return value


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _yaml_scalar_text(value: Any) -> str:
    return value if isinstance(value, str) else \
        yaml.safe_dump(value).strip().removesuffix("\n...").strip()


def _ros2_value(value: Any, text: str) -> Any:
    """What ``ros2 param set`` sends for YAML ``value`` parsed from ``text`` (see
    ``rclpy.parameter.get_parameter_value``): bool, int, float, a homogeneous list, else text."""
    if isinstance(value, (bool, int, float)):
        return value
    if isinstance(value, list):
        for kind in (bool, int, float, str):
            if all(isinstance(v, kind) and (kind is bool or not isinstance(v, bool))
                   for v in value):
                return list(value)
        return text
    return value if isinstance(value, str) else text


def parse_value(text: str, declared: int = ParameterType.PARAMETER_NOT_SET,
                dynamic_typing: bool = False) -> Any:
    """The Python value of command-line ``text`` for a parameter of type ``declared``
    (``dynamic_typing``: any type, as ``ros2 param set`` reads it).

    Raises :class:`ValueNotSendable` when ``text`` cannot be sent as that type (an integer
    beyond 64 bits, a number beyond a double, a YAML list for a string parameter)."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if value is None:
        value = text
    if isinstance(value, str) and not dynamic_typing and \
            declared == ParameterType.PARAMETER_DOUBLE:  # a double parameter: 1e308 is a number
        number = _exponent_float(value)
        value = value if number is None else number
    if dynamic_typing or declared == ParameterType.PARAMETER_NOT_SET:
        value = _ros2_value(value, text)
    elif declared == ParameterType.PARAMETER_STRING:
        if isinstance(value, list):
            raise ValueNotSendable(
                f"{text!r} is a YAML list (ros2 param set would send a string array) and the "
                f"parameter is a string; quote it to send the text: \"'{text}'\"")
        value = value if isinstance(value, str) else text
    elif declared == ParameterType.PARAMETER_DOUBLE and _is_int(value):
        value = _checked_float(value)
    elif declared == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        value = [_checked_float(v) for v in value]
    elif declared == ParameterType.PARAMETER_STRING_ARRAY:
        value = [_yaml_scalar_text(v) for v in value] if isinstance(value, list) else (
            [value] if isinstance(value, str) else [text])
    elif isinstance(value, dict):
        value = text
    return _check_sendable(value)


def _check_sendable(value: Any) -> Any:
    """``value`` unchanged if the parameter message can carry it (64-bit integers)."""
    if _is_int(value):
        _checked_int(value)
    elif isinstance(value, (list, tuple)):
        for v in value:
            if _is_int(v):
                _checked_int(v)
    return value


def format_value(value: Any) -> str:
    """A parameter value as typed on a command line / in a params file."""
    if value is None:
        return "(not set)"
    if isinstance(value, str):
        return value
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix(
        "\n...").strip()


class ParameterClient:
    """Synchronous access to the parameters of node ``target`` (``/ns/name``).

    Raises :class:`ParameterServiceError` when the node's services do not appear within
    ``timeout`` seconds or a call does not answer in time.
    """

    def __init__(self, node: Node, target: str, timeout: float = 5.0) -> None:
        self.node = node
        self.target = _valid_node_name(target)
        if not (math.isfinite(timeout) and timeout > 0):
            raise ParameterServiceError(f"timeout {timeout:g} s: must be a positive number of "
                                        "seconds")
        self.timeout = timeout
        self._client = AsyncParameterClient(node, self.target)
        if not spin_until(node, self._client.services_are_ready, timeout):
            raise NodeNotFound(
                f"no node {self.target} on the graph (its parameter services did not appear "
                f"within {timeout:g} s)")

    def _wait(self, future: Future, what: str) -> Any:
        if not spin_until(self.node, future.done, self.timeout):
            raise ParameterServiceError(f"{self.target}/{what} did not answer within "
                                        f"{self.timeout:g} s")
        return future.result()

    def list(self) -> list[str]:
        """Names of all declared parameters, sorted."""
        return sorted(self._wait(self._client.list_parameters(), "list_parameters").result.names)

    def describe(self, name: str) -> ParameterDescriptor:
        """The descriptor of ``name`` (type, ranges, read-only, ...)."""
        self._require(name)
        reply = self._wait(self._client.describe_parameters([name]), "describe_parameters")
        return reply.descriptors[0]

    def describe_many(self, names: list[str]) -> list[ParameterDescriptor]:
        """The descriptors of ``names``, in that order."""
        return list(self._wait(self._client.describe_parameters(list(names)),
                               "describe_parameters").descriptors)

    def _require(self, name: str) -> None:
        if name not in self.list():
            raise ParameterServiceError(f"node {self.target} has no parameter {name!r}")

    def get(self, name: str) -> Any:
        """Current value of ``name`` (None when declared but not set)."""
        return self.get_many([name])[name]

    def get_many(self, names: list[str]) -> dict[str, Any]:
        """{name: value} for ``names`` (each must be declared)."""
        return {n: None if v is None else parameter_value_to_python(v)
                for n, v in self.get_messages(names).items()}

    def get_messages(self, names: list[str]) -> dict[str, ParameterValue | None]:
        """{name: ``ParameterValue`` message, None when not set} for ``names`` (each must be
        declared)."""
        declared = set(self.list())
        if missing := [n for n in names if n not in declared]:
            raise ParameterNotDeclared(
                f"node {self.target} has no parameter {', '.join(map(repr, missing))}")
        reply = self._wait(self._client.get_parameters(list(names)), "get_parameters")
        if len(reply.values) == len(names):
            return dict(zip(names, reply.values, strict=True))
        # rclpy answers a request naming a declared parameter without a value (a statically
        # typed parameter declared without default, e.g. the recorder's ``topics``) with no
        # values at all; ask one by one: an empty answer means "not set"
        values: dict[str, ParameterValue | None] = {}
        for n in names:
            single = self._wait(self._client.get_parameters([n]), "get_parameters")
            values[n] = single.values[0] if single.values else None
        return values

    def load_file(self, path: str, use_wildcard: bool = True) -> list[SetOutcome]:
        """``ros2 param load``: this node's parameters in the params file ``path`` (and those
        under ``/**`` when ``use_wildcard``) sent in one ``set_parameters`` request, as rclpy's
        ``AsyncParameterClient.load_parameter_file`` (what ``ros2 param load`` calls) sends them;
        the node's outcome per parameter, in the file's order. A file that is not a params file,
        or has no parameters for the node, raises :class:`ParameterServiceError` saying so (the
        caller checks the file's size first: rclpy reads it whole)."""
        from rclpy.parameter import parameter_dict_from_yaml_file

        try:
            params = parameter_dict_from_yaml_file(path, use_wildcard, [self.target])
        except (RuntimeError, AttributeError, TypeError, KeyError) as exc:
            raise ParameterServiceError(f"{path}: {exc}") from None
        if not params:
            raise ParameterServiceError(f"{path}: no parameters for {self.target}")
        reply = self._wait(self._client.set_parameters(list(params.values())),
                           "set_parameters")
        return [SetOutcome(name, parameter_value_to_python(msg.value), bool(r.successful),
                           r.reason) for (name, msg), r in zip(params.items(), reply.results,
                                                               strict=True)]

    def set(self, name: str, value: Any) -> SetOutcome:
        """Ask the node to set ``name``; ``value`` a Python value or command-line text (parsed
        with :func:`parse_value` against the declared type). The outcome carries the node's
        reason when it refuses, or ours when the value cannot be sent at all."""
        descriptor = self.describe(name)
        dynamic = bool(descriptor.dynamic_typing)
        try:
            value = parse_value(value, descriptor.type, dynamic) if isinstance(value, str) \
                else _check_sendable(value)
        except ValueNotSendable as exc:
            return SetOutcome(name, value, False, f"{name}: {exc}")
        param = _parameter(name, value, None if dynamic else descriptor.type)
        reply = self._wait(self._client.set_parameters([param]), "set_parameters")
        result = reply.results[0]
        reason = result.reason
        sent = param.type_.value
        if not result.successful and sent != descriptor.type and "type" in reason.lower():
            reason = (f"{reason} ({name} is {type_name(descriptor.type)}, "
                      f"{format_value(value)!r} is {type_name(sent)})")
        return SetOutcome(name, value, bool(result.successful), reason)


def _parameter(name: str, value: Any, declared: int | None) -> Parameter:
    """The request's parameter: of type ``declared`` if ``value`` fits it, else of the type
    ``value`` has (the node then says what is wrong); None = dynamically typed (an empty list
    is sent as a string list, which rclpy would otherwise guess as a byte array)."""
    if declared is not None and declared != ParameterType.PARAMETER_NOT_SET:
        try:
            return Parameter(name, Parameter.Type(declared), value)
        except (TypeError, ValueError):
            pass
    if isinstance(value, (list, tuple)) and not value:
        return Parameter(name, Parameter.Type.STRING_ARRAY, [])
    try:
        return Parameter(name, value=value)
    except (TypeError, ValueError):  # e.g. a list mixing numbers and text
        return Parameter(name, Parameter.Type.STRING, format_value(value))


def _valid_node_name(target: str) -> str:
    """``target`` as an absolute node name; :class:`ParameterServiceError` naming it if it is
    not a valid ROS node name (rclpy would raise a multi-line exception when building the
    service names)."""
    try:
        full = resolve_node_name(target)
        validate_namespace(full)  # the whole name obeys the namespace rules (no "//", ...)
        validate_node_name(full.rpartition("/")[2])
    except (ValueError, NameValidationException) as exc:
        raise ParameterServiceError(f"{target!r} is not a valid node name: "
                                    f"{name_error_reason(exc)}") from None
    return full


def name_error_reason(exc: Exception) -> str:
    """The reason of an rclpy name-validation exception in one line (its text spans three:
    the reason after "Invalid node name: ", the name, a caret under the bad character)."""
    first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return (first.partition(": ")[2] or first).rstrip(":")
