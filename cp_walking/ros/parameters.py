"""A node's parameters declared from their :class:`~cp_walking.core.params.ParamSpec`
table: rclpy descriptors (type, range, read-only unless live) and the start-up validation."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from cp_walking.core.errors import ParameterError
from cp_walking.core.params import ParamSpec, check_bounds
from cp_walking.ros.loop import LoopNode

#: rclpy parameter type and the wording of a type error, per ParamSpec kind
_TYPES: dict[str, tuple[Parameter.Type, str]] = {
    "float": (Parameter.Type.DOUBLE, "a double (e.g. 1000.0, not 1000)"),
    "int": (Parameter.Type.INTEGER, "an integer"),
    "bool": (Parameter.Type.BOOL, "a bool"),
    "str": (Parameter.Type.STRING, "a string"),
    "float_list": (Parameter.Type.DOUBLE_ARRAY, "a list of doubles (e.g. [1.0, 2.0])"),
    "str_list": (Parameter.Type.STRING_ARRAY, "a list of strings"),
}


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    # read-only unless live: a set on the running node is refused with rclpy's reason
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind][0].value,
                            description=spec.description, read_only=not spec.live)
    lo, hi = spec.minimum, spec.maximum
    if spec.kind == "float" and (lo is not None or hi is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if lo is None else float(lo),
            to_value=math.inf if hi is None else float(hi), step=0.0)]
    if spec.kind == "int" and (lo is not None or hi is not None):
        d.integer_range = [IntegerRange(from_value=-(2**63) if lo is None else int(lo),
                                        to_value=2**63 - 1 if hi is None else int(hi), step=0)]
    return d


def declare_parameters(node: Node, specs: Sequence[Any]) -> dict[str, Any]:
    """Declare ``specs`` (:class:`cp_walking.core.params.ParamSpec`, the single spec type of the
    core tables and the nodes) on ``node``; return ``{name: value}`` (lists as Python lists).

    Raises :class:`ParameterError` naming the node and parameter on a missing value, a wrong
    type (a YAML ``1000`` for a double included), an out-of-range value or a value not among
    the spec's choices.
    """
    name = node.get_name()
    out: dict[str, Any] = {}
    for spec in specs:
        ptype, what = _TYPES[spec.kind]
        default = ptype if spec.default is None else spec.default
        try:
            param = node.declare_parameter(spec.name, default, _descriptor(spec))
        except InvalidParameterTypeException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' must be {what}: "
                                 f"{exc}") from None
        except InvalidParameterValueException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' is out of range "
                                 f"[{spec.minimum}, {spec.maximum}]: {exc}") from None
        except ParameterException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}': {exc}") from None
        value = param.value
        if param.type_ == Parameter.Type.NOT_SET or value is None:
            raise ParameterError(f"node '{name}': required parameter '{spec.name}' is not set "
                                 f"({spec.description})")
        if param.type_ != ptype:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' must be {what}, got "
                                 f"{value!r}")
        if spec.kind in ("float_list", "str_list"):
            value = list(value)
        check_bounds(f"node '{name}': parameter '{spec.name}'", spec, value)
        out[spec.name] = value
        if spec.live and isinstance(node, LoopNode):
            node.live_specs[spec.name] = spec
    return out
