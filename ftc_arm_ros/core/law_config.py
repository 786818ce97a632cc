"""What ftc_controller runs, as typed values: the record every law is built from.

Apart from the loader (:mod:`~ftc_arm_ros.core.config`, which builds it from checked values)
so that the laws and the plugin interface can name it without importing the loader, which
itself reads the installed laws' schemas.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .arm import ArmParams
from .gains import (
    DEFAULT_FTSMC,
    DEFAULT_MRAC,
    DEFAULT_PID,
    DEFAULT_RLS,
    AdaptationGains,
    CtcGains,
    FtsmcGains,
    MracGains,
    PidGains,
    RlsGains,
)
from .params import ParamValue
from .types import Joints

if TYPE_CHECKING:
    from .urdf import Robot


@dataclass(frozen=True)
class ControllerConfig:
    """What ftc_controller runs; its model may differ from the plant's."""

    controller: str
    arm: ArmParams
    gains: CtcGains
    adaptation: AdaptationGains
    pid: PidGains = DEFAULT_PID
    mrac: MracGains = DEFAULT_MRAC
    ftsmc: FtsmcGains = DEFAULT_FTSMC
    rls: RlsGains = DEFAULT_RLS
    torque_limit: Joints = (0.0, 0.0)
    alpha_warn: float = 0.9
    alpha_error: float = 0.6
    state_timeout: float = 1.0
    wait_for_readers: tuple[str, ...] = ()
    wait_for_fault_injector: int = 0
    """1: no state is answered before the fault schedule has arrived."""
    model_mass_scale: tuple[float, ...] = (1.0, 1.0)
    """The model error: the model's link masses and inertias over the true arm's, per joint.
    Already applied to :attr:`arm` (m1, m2) or :attr:`robot` (:func:`ftc_arm_ros.core.urdf.scaled`)."""
    robot: Robot | None = None
    """The URDF arm of the law's model (model_mass_scale applied); None: the analytic :attr:`arm`."""
    law_params: tuple[tuple[str, ParamValue], ...] = ()
    """Every installed law's own parameters as checked (name, value): what a plugin law reads (:meth:`param`);
    the package's laws read the typed records above, built from the same values."""

    def param(self, name: str) -> ParamValue:
        """The value of law parameter ``name`` (a plugin's own, or any law's); KeyError if no law declares it."""
        for key, value in self.law_params:
            if key == name:
                return value
        raise KeyError(f"ftc_controller.{name}: no installed law declares this parameter")
