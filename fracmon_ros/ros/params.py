"""Declared, validated ROS parameters.

Every node parameter is a :class:`Param`: a default (which fixes the type), a description,
optionally a numeric range (becomes the descriptor's ``floating_point_range``/``integer_range``,
so ``ros2 param describe`` shows it), a set of allowed string values, and a ``check`` function for
anything else.  :func:`declare` declares them all and installs one ``on_set_parameters`` callback
that refuses an invalid value with the reason (the standard parameter service returns it in
``SetParametersResult.reason``) and refuses changing a parameter that is not ``dynamic`` at run
time.  Invalid values from a params file fail at start-up with the same reason.

A parameter fixed at start-up is not ``read_only`` in its descriptor (rclpy refuses every set of a
read-only parameter, even to the value it has): :func:`guard_fixed` refuses a *change* and accepts
setting the value it already has, so ``ros2 param dump NODE > f.yaml; ros2 param load NODE f.yaml``
succeeds on an untouched node. An empty array comes back from YAML as a ``BOOL_ARRAY`` (``[]``
has no element type); set on an empty array parameter of another type it is taken as that type.

rclpy declares one read-only parameter of its own on every node, ``start_type_description_service``
(``ros2 param dump`` includes it, ``ros2 param load`` sends it back, and rclpy's
``Node._apply_descriptor`` refuses it: "Trying to set a read-only parameter"), so a dump of any
rclpy node does not load back cleanly. :func:`guard_fixed` also makes the node's parameter
services accept a read-only parameter set to the value it has, as the no-op it is (nothing is set,
no parameter event); a different value is still refused by rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["declare_string_array", "FIXED", "Param", "ParamSet", "declare", "guard_fixed",
           "same_value"]

FIXED = "fixed at start-up"
"""The descriptors' ``additional_constraints`` text of a parameter :func:`guard_fixed` guards."""


def same_value(a: Any, b: Any) -> bool:
    """Whether two parameter values are equal (arrays element by element: ``array.array`` and
    ``list`` alike; ``1`` and ``1.0`` are not)."""
    if isinstance(a, (str, bytes)) or isinstance(b, (str, bytes)):
        return type(a) is type(b) and a == b
    if hasattr(a, "__len__") and hasattr(b, "__len__"):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def declare_string_array(node: Node, name: str, descriptor: ParameterDescriptor) -> list[str]:
    """Declare a string-array parameter that defaults to ``[]``; its value.

    Declared with the type alone (``Parameter.Type.STRING_ARRAY``) and no override it would be
    *not set*: ``ros2 param get`` says so and ``ros2 param dump`` leaves out every parameter of
    the node; rclpy declares a ``ParameterValue`` only when an override exists. So it is set to
    ``[]`` right after the declaration (:func:`guard_fixed` lets a parameter without a value
    get one)."""
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
    if value is None:
        node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
        value = []
    return list(value)


def _current(node: Node, name: str) -> Parameter | None:
    """The parameter ``name`` as it is now; None when undeclared or without a value."""
    try:
        return node.get_parameter(name) if node.has_parameter(name) else None
    except ParameterUninitializedException:
        return None


def _float_literal(text: str) -> float | None:
    """``text`` as a float if it is a decimal floating-point literal (``1e-10``), else None."""
    try:
        return float(text) if any(c.isdigit() for c in text) else None
    except ValueError:
        return None


def _empty_array(value: Any) -> bool:
    return (value is not None and not isinstance(value, (str, bytes))
            and hasattr(value, "__len__") and len(value) == 0)


def guard_fixed(node: Node, fixed: Callable[[str], bool]) -> None:
    """Refuse changing a parameter for which ``fixed(name)`` holds, with the reason, but accept
    setting it to the value it has (or giving a value to one that has none yet). A pre-set
    callback first gives a value the parameter's type where YAML lost it: an empty array set on
    an empty array parameter, and a float literal such as ``1e-10`` on a double parameter
    (PyYAML, which ``ros2 param load`` and ``ros2 param set`` parse values with, reads a float
    without a ``.`` as a string; a dumped ``rtol: 1.0e-10`` comes back as ``'1e-10'``)."""

    def keep_type(parameters: list[Parameter]) -> list[Parameter]:
        out = []
        for param in parameters:
            current = _current(node, param.name)
            if current is None or current.type_ == param.type_:
                pass
            elif _empty_array(param.value) and _empty_array(current.value):
                param = Parameter(param.name, current.type_, [])
            elif (current.type_ == Parameter.Type.DOUBLE and param.type_ == Parameter.Type.STRING
                  and (number := _float_literal(param.value)) is not None):
                param = Parameter(param.name, Parameter.Type.DOUBLE, number)
            out.append(param)
        return out

    def refuse_change(parameters: list[Parameter]) -> SetParametersResult:
        for param in parameters:
            current = _current(node, param.name)
            if (fixed(param.name) and current is not None and current.value is not None
                    and not same_value(current.value, param.value)):
                return SetParametersResult(
                    successful=False,
                    reason=f"{param.name} is {FIXED}; restart the node to change it")
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(keep_type)
    node.add_on_set_parameters_callback(refuse_change)
    _accept_unchanged_read_only(node)


def _accept_unchanged_read_only(node: Node) -> None:
    """Let ``node.set_parameters_atomically`` — what rclpy's parameter services call, once per
    parameter for ``set_parameters`` — leave out the read-only parameters set to the value they
    have (successfully: nothing to do) and set the rest; see the module text. Only this node
    instance's method is replaced."""
    base = node.set_parameters_atomically

    def unchanged_read_only(param: Parameter) -> bool:
        current = _current(node, param.name)
        return (current is not None and node.describe_parameter(param.name).read_only
                and same_value(current.value, param.value))

    def set_parameters_atomically(parameter_list: list[Parameter]) -> SetParametersResult:
        rest = [p for p in parameter_list if not unchanged_read_only(p)]
        if parameter_list and not rest:
            return SetParametersResult(successful=True)
        return base(rest)

    node.set_parameters_atomically = set_parameters_atomically


@dataclass(frozen=True)
class Param:
    """One parameter; ``check(value)`` returns an error text or None."""

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    check: Callable[[Any], str | None] | None = None
    dynamic: bool = False
    """May be changed at run time through the parameter service."""
    type: int | None = None
    """A ``ParameterType`` value; inferred from ``default`` when None; ``PARAMETER_NOT_SET``
    with ``dynamic_typing`` for parameters accepting a string or a string list."""

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(name=self.name, description=self.description,
                                   read_only=False)
        extra = []
        if self.choices:
            extra.append("one of: " + ", ".join(self.choices))
        if not self.dynamic:
            extra.append(FIXED)
        if extra:
            desc.additional_constraints = "; ".join(extra)
        if self.type == ParameterType.PARAMETER_NOT_SET:
            desc.dynamic_typing = True
        if self.low is not None or self.high is not None:
            low = -math.inf if self.low is None else self.low
            high = math.inf if self.high is None else self.high
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                desc.integer_range = [IntegerRange(
                    from_value=int(max(low, -2**62)), to_value=int(min(high, 2**62)), step=1)]
            elif isinstance(self.default, float) and math.isfinite(low) and math.isfinite(high):
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(low), to_value=float(high), step=0.0)]
        return desc

    def validate(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if isinstance(value, float) and math.isnan(value):
                return f"{self.name} must be a number, got NaN"
            if self.low is not None and value < self.low:
                return f"{self.name} = {value} is below the minimum {self.low:g}"
            if self.high is not None and value > self.high:
                return f"{self.name} = {value} is above the maximum {self.high:g}"
        if self.choices and value not in self.choices:
            return f"{self.name} = {value!r} is not one of {', '.join(self.choices)}"
        if self.check is not None:
            return self.check(value)
        return None


class ParamSet:
    """The declared parameters of a node, as attributes: ``params.k``, ``params["k"]``."""

    def __init__(self, node: Node, specs: Iterable[Param]) -> None:
        self._node = node
        self._specs = {p.name: p for p in specs}
        self._listeners: list[Callable[[dict[str, Any]], None]] = []
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)
        self._started = False
        guard_fixed(node, lambda name: self._started and name in self._specs
                    and not self._specs[name].dynamic)
        for spec in self._specs.values():
            if spec.type is not None:
                node.declare_parameter(spec.name, Parameter.Type(spec.type)
                                       if spec.type != ParameterType.PARAMETER_NOT_SET
                                       else spec.default, spec.descriptor())
            else:
                node.declare_parameter(spec.name, spec.default, spec.descriptor())
        self._started = True

    def __getitem__(self, name: str) -> Any:
        return self._node.get_parameter(name).value

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        if name not in self._specs:
            raise AttributeError(f"no parameter {name!r}")
        return self._node.get_parameter(name).value

    def as_dict(self) -> dict[str, Any]:
        return {name: self[name] for name in self._specs}

    def on_change(self, listener: Callable[[dict[str, Any]], None]) -> None:
        """Call ``listener({name: value})`` after a run-time change was accepted."""
        self._listeners.append(listener)

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        for param in parameters:
            spec = self._specs.get(param.name)
            if spec is None:
                continue  # e.g. use_sim_time
            reason = spec.validate(param.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, parameters: list[Parameter]) -> None:
        if not self._started:
            return
        changed = {p.name: p.value for p in parameters if p.name in self._specs}
        if changed:
            for listener in self._listeners:
                listener(changed)


def declare(node: Node, specs: Iterable[Param]) -> ParamSet:
    """Declare ``specs`` on ``node`` (raises ``InvalidParameterValueException`` with the reason
    when a value from the command line or a params file is invalid)."""
    return ParamSet(node, specs)
