"""Client side of the standard parameter services (``/NODE/get_parameters``, ``set_parameters``,
``list_parameters``, ``describe_parameters``), synchronous, for ``fracmon param`` and for any
tool that changes a running node (e.g. injecting damage into ``network_sim``).

>>> client = ParameterClient(node, "/coverage/network_sim", timeout=5.0)   # doctest: +SKIP
>>> client.set("damage", "spring:1:1=0.1")                                  # doctest: +SKIP
SetOutcome(name='damage', value='spring:1:1=0.1', successful=True, reason='')

Values typed on a command line are parsed like ``ros2 param set`` does (YAML: ``true``, ``3``,
``2.5``, ``[1, 2]``, anything else a string) and then converted to the parameter's declared type
where that is lossless (``3`` for a double becomes ``3.0``; any text for a string parameter stays
text), so ``fracmon param set /sim k 3`` works for a double parameter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

from .graph import resolve_node_name, spin_until

__all__ = [
    "ParameterClient",
    "ParameterServiceError",
    "SetOutcome",
    "format_value",
    "parse_value",
]

_TYPE_NAMES = {
    ParameterType.PARAMETER_NOT_SET: "not set",
    ParameterType.PARAMETER_BOOL: "bool",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "bool array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
}


class ParameterServiceError(ValueError):
    """The node or parameter does not exist, or a service call did not answer."""


@dataclass(frozen=True)
class SetOutcome:
    """Result of one set request (``SetParametersResult`` plus what was sent)."""

    name: str
    value: Any
    successful: bool
    reason: str


def type_name(ptype: int) -> str:
    """``ParameterType`` value -> ``double``, ``string array``, ..."""
    return _TYPE_NAMES.get(ptype, f"type {ptype}")


def parse_value(text: str, declared: int = ParameterType.PARAMETER_NOT_SET) -> Any:
    """The Python value of command-line ``text`` for a parameter of type ``declared``."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if value is None:
        value = text
    if declared == ParameterType.PARAMETER_STRING:
        return text
    if declared == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) \
            and not isinstance(value, bool):
        return float(value)
    if declared == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    if declared == ParameterType.PARAMETER_STRING_ARRAY and isinstance(value, list):
        return [v if isinstance(v, str) else yaml.safe_dump(v).strip().removesuffix("\n...")
                for v in value]
    if declared == ParameterType.PARAMETER_STRING_ARRAY and isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return text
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
        self.target = resolve_node_name(target)
        self.timeout = timeout
        self._client = AsyncParameterClient(node, self.target)
        if not spin_until(node, self._client.services_are_ready, timeout):
            raise ParameterServiceError(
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

    def _require(self, name: str) -> None:
        if name not in self.list():
            raise ParameterServiceError(f"node {self.target} has no parameter {name!r}")

    def get(self, name: str) -> Any:
        """Current value of ``name`` (None when declared but not set)."""
        return self.get_many([name])[name]

    def get_many(self, names: list[str]) -> dict[str, Any]:
        """{name: value} for ``names`` (each must be declared)."""
        declared = set(self.list())
        if missing := [n for n in names if n not in declared]:
            raise ParameterServiceError(
                f"node {self.target} has no parameter {', '.join(map(repr, missing))}")
        reply = self._wait(self._client.get_parameters(list(names)), "get_parameters")
        return {n: parameter_value_to_python(v) for n, v in zip(names, reply.values, strict=True)}

    def set(self, name: str, value: Any) -> SetOutcome:
        """Ask the node to set ``name``; ``value`` a Python value or command-line text (parsed
        with :func:`parse_value` against the declared type). The outcome carries the node's
        reason when it refuses."""
        descriptor = self.describe(name)
        if isinstance(value, str):
            value = parse_value(value, descriptor.type)
        try:
            param = Parameter(name, Parameter.Type(descriptor.type), value) \
                if descriptor.type != ParameterType.PARAMETER_NOT_SET else Parameter(name,
                                                                                     value=value)
        except (TypeError, ValueError):
            param = Parameter(name, value=value)  # let the node say what is wrong
        reply = self._wait(self._client.set_parameters([param]), "set_parameters")
        result = reply.results[0]
        reason = result.reason
        sent = param.type_.value
        if not result.successful and sent != descriptor.type and "type" in reason.lower():
            reason = (f"{reason} ({name} is {type_name(descriptor.type)}, "
                      f"{format_value(value)!r} is {type_name(sent)})")
        return SetOutcome(name, value, bool(result.successful), reason)
