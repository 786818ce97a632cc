"""Every node's parameter schema by node name, ftc_controller's from the laws installed.

The static tables are :mod:`~ftc_arm_ros.core.params`'; ftc_controller's schema is ``controller``,
then the own parameters of every law the registry found, then the common ones, so a law that
``pip install`` added is declared by the node and checked by the config loader alike. Above the
registry in the import order: params and the laws' modules never import this one.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING

from .params import (
    CONTROLLER_COMMON_PARAMS,
    DETECTOR_PARAMS,
    FAULT_PARAMS,
    PLANT_PARAMS,
    RECORDER_PARAMS,
    TRAJECTORY_PARAMS,
    ParamSpec,
    controller_spec,
)

if TYPE_CHECKING:
    from .registry import Registry





def controller_params(laws: Registry | None = None) -> tuple[ParamSpec, ...]:
    """ftc_controller's schema: ``controller``, every installed law's own parameters, the common ones.

    Computed from the law registry (one entry-point scan per process, cached there), so a law
    that ``pip install`` added is declared by the node and checked by the config loader alike.
    ``laws``: another registry instead (:func:`~ftc_arm_ros.core.registry.builtins` for the docs).
    """
    from .registry import registry

    laws = registry() if laws is None else laws
    return (controller_spec(laws.names()), *laws.params(), *CONTROLLER_COMMON_PARAMS)


_STATIC_PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    "arm_plant": PLANT_PARAMS,
    "trajectory_generator": TRAJECTORY_PARAMS,
    "fault_injector": FAULT_PARAMS,
    "bag_recorder": RECORDER_PARAMS,
    "fault_detector": DETECTOR_PARAMS,
}
NODE_ORDER: tuple[str, ...] = ("arm_plant", "ftc_controller", "trajectory_generator", "fault_injector",
                               "bag_recorder", "fault_detector")


class _NodeParams(Mapping[str, tuple[ParamSpec, ...]]):
    """Every node's schema by node name; ftc_controller's from the installed laws at each lookup."""

    def __getitem__(self, node: str) -> tuple[ParamSpec, ...]:
        if node == "ftc_controller":
            return controller_params()
        return _STATIC_PARAMS[node]

    def __iter__(self) -> Iterator[str]:
        return iter(NODE_ORDER)

    def __len__(self) -> int:
        return len(NODE_ORDER)


NODE_PARAMS: Mapping[str, tuple[ParamSpec, ...]] = _NodeParams()
"""The schema of each node, by name (ftc_controller's depends on the laws installed)."""


def __getattr__(name: str) -> tuple[ParamSpec, ...]:
    """``CONTROLLER_PARAMS``: ftc_controller's schema as :func:`controller_params` gives it now."""
    if name == "CONTROLLER_PARAMS":
        return controller_params()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
