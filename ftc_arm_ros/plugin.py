"""What a law from another package imports: the plugin record, the parameter schema and the law's building blocks.

A law package declares an entry point in group ``ftc_arm_ros.laws`` whose object is a
:class:`LawPlugin` (docs/your_law.md). Keep the module that defines it light: import the
implementation (``BatchCtc``, ``BatchFtc``, ``Sample``, numba kernels) inside ``build``, as the
package's own laws do, so that listing the laws or declaring ftc_controller's parameters
compiles nothing. Those names are loaded from here on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .core.builtin_laws import computed_torque_gains
from .core.law_config import ControllerConfig
from .core.lawplugin import EffectiveGains, LawError, LawPlugin, PluginError
from .core.params import ParamSpec, joints_param, pair_param
from .core.types import BoolArray, FloatArray, Joints

if TYPE_CHECKING:  # what type checkers see; at run time __getattr__ below imports them
    from .core.arms import Arm
    from .core.laws import BatchCtc, BatchFtc, BatchLaw, Sample, column, rows
    from .core.plant import no_limit

_LAZY = {"BatchCtc": "laws", "BatchFtc": "laws", "BatchLaw": "laws", "Sample": "laws", "rows": "laws",
         "column": "laws", "no_limit": "plant", "Arm": "arms"}

__all__ = ["Arm", "BatchCtc", "BatchFtc", "BatchLaw", "BoolArray", "ControllerConfig", "EffectiveGains", "FloatArray",
           "Joints", "LawError", "LawPlugin", "ParamSpec", "PluginError", "Sample", "column", "computed_torque_gains",
           "joints_param",
           "no_limit", "pair_param", "rows"]


def __getattr__(name: str) -> Any:
    """The law implementation's names, imported when first asked for (they load numba)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib import import_module

    return getattr(import_module(f"ftc_arm_ros.core.{module}"), name)
