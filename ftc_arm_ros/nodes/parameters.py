"""Schema-driven node parameters: declared from core.params, every set validated against it."""

from __future__ import annotations

import array
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException, ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import ConfigError
from ..core.params import ParamSpec, ParamValue, validate

_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
    "string": Parameter.Type.STRING,
    "string_array": Parameter.Type.STRING_ARRAY,
    "integer": Parameter.Type.INTEGER,
    "integer_array": Parameter.Type.INTEGER_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ROS descriptor of a schema entry: type, description with the allowed values, range."""
    d = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind].value,
        description=f"{spec.description}; {spec.allowed()}",
        read_only=spec.read_only,
    )
    if spec.kind == "double" and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
    if spec.kind == "integer" and spec.low is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=2**31 - 1, step=1)]
    return d


def ros_parameter(spec: ParamSpec, value: Any) -> Parameter:
    """A Parameter of the schema's type: an empty list would otherwise go out as a byte array."""
    return Parameter(spec.name, _TYPES[spec.kind], list(value) if isinstance(value, tuple) else value)


def ros_value(spec: ParamSpec, value: Any) -> Any:
    """A parameter value as plain Python for the schema.

    ROS hands arrays over as array.array, and an empty array can only be declared as "array
    of that type, no value", which then arrives as None: that None is the empty default.
    """
    if isinstance(value, (array.array, tuple)):
        return list(value)
    if value is None and spec.kind.endswith("_array"):
        return []
    return value


def _reason(node_name: str, exc: ParameterException) -> str:
    """The schema's words out of rclpy's "Invalid parameter value (...). Reason: ...: name"."""
    text = str(exc).split("Reason: ", 1)[-1].rsplit(": ", 1)[0]
    return text if text.startswith(f"{node_name}.") else f"{node_name}: {text}"


class SchemaParameters:
    """Declares a node's parameters from the schema and validates every set against it.

    A refused set returns ``successful=False`` with the schema's reason and changes nothing;
    a refused start-up value (``--ros-args -p``) raises :class:`ConfigError` with that reason.
    ``check`` may add cross-parameter rules; it gets the would-be values and raises
    :class:`ConfigError`. ``on_change`` runs after an accepted set with the changed names.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[ParamSpec],
        check: Callable[[dict[str, ParamValue]], None] | None = None,
    ) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._check = check
        self.on_change: Callable[[set[str]], None] | None = None
        self.values: dict[str, ParamValue] = {}
        self._declaring = True
        node.add_pre_set_parameters_callback(self._refuse_undeclared)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._accepted)
        for spec in specs:
            default: Any = list(spec.default) if isinstance(spec.default, tuple) else spec.default
            ignore_override = False
            if spec.kind.endswith("_array") and not default:
                default = _TYPES[spec.kind]
                # rclpy re-infers an override's type from its value, and [] comes out BYTE_ARRAY:
                # an empty override is the (empty) default, declared as a string array
                override = node._parameter_overrides.get(spec.name)
                ignore_override = override is not None and override.value == []
            try:
                param = node.declare_parameter(spec.name, default, descriptor(spec), ignore_override=ignore_override)
            except ParameterException as exc:  # rclpy wraps the reason _validate gave
                raise ConfigError(_reason(node.get_name(), exc)) from None
            self.values[spec.name] = validate(spec, ros_value(spec, param.value))
        self._declaring = False
        if check is not None:
            try:
                check(dict(self.values))
            except ConfigError as exc:
                raise ConfigError(f"{node.get_name()}: {exc}") from exc

    def _refuse_undeclared(self, params: list[Parameter]) -> list[Parameter]:
        """Refuse a set naming a parameter the node does not have, with its name and the node's own.

        rclpy's own refusal loses the names ("undeclared parameter(s): []": it lists an exhausted
        generator). This runs before it and raises the same exception, which the parameter service
        turns into the answer's reason; nothing is set.
        """
        unknown = sorted({p.name for p in params if not self._node.has_parameter(p.name)})
        if unknown:
            node = self._node.get_fully_qualified_name()
            own = ", ".join(sorted(self._node.list_parameters([], 0).names))
            exc = ParameterNotDeclaredException(unknown)
            exc.args = (f"{', '.join(unknown)}: not a parameter of {node} (a typo?), nothing was set; "
                        f"it has: {own}",)
            raise exc
        return params

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self.values)
        try:
            for p in params:
                spec = self._specs.get(p.name)
                if spec is None:
                    continue  # use_sim_time and other rclpy-owned parameters
                proposed[p.name] = validate(spec, ros_value(spec, p.value), f"{self._node.get_name()}.")
            if self._check is not None and not self._declaring:
                self._check(proposed)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _accepted(self, params: list[Parameter]) -> None:
        changed = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is not None:
                self.values[p.name] = validate(spec, ros_value(spec, p.value))
                changed.add(p.name)
        if changed and self.on_change is not None:
            self.on_change(changed)
