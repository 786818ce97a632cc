"""Errors raised by the numerical core."""

from __future__ import annotations


class FtcArmError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(FtcArmError, ValueError):
    """A configuration or parameter value is missing, mistyped or out of range.

    The message names the key, the value given and what would be accepted.
    """


class ParamFileError(ConfigError):
    """A ROS 2 parameter file cannot be used: unreadable, not UTF-8 text, not YAML, against rcl's rules.

    ``path`` names the file, ``line``/``column`` (1-based, when known) the place and ``reason``
    what is wrong; the message is one line, ``<path>: line L, column C: <reason>``.
    """

    def __init__(self, path: str, reason: str, line: int | None = None, column: int | None = None) -> None:
        self.path, self.reason, self.line, self.column = path, reason, line, column
        super().__init__(f"{path}: {self.detail}")

    @property
    def detail(self) -> str:
        """The message without the path: where in the file, then what is wrong."""
        if self.line is None:
            return self.reason
        column = "" if self.column is None else f", column {self.column}"
        return f"line {self.line}{column}: {self.reason}"


class SimulationError(FtcArmError, ValueError):
    """A simulation cannot run as asked: its state diverged, or the law asked for a command the plant refuses.

    ``at``: when, in sim s; ``unsafe``: it was a command beyond the plant's ``max_command``.
    """

    def __init__(self, message: str, at: float | None = None, unsafe: bool = False) -> None:
        super().__init__(message)
        self.at = at
        self.unsafe = unsafe


class MetricsError(FtcArmError, ValueError):
    """Arrays handed to a metric do not fit together (shape, length, time base)."""


class CheckpointError(FtcArmError, ValueError):
    """A checkpoint file cannot be used to resume: unreadable, corrupt, or from another run.

    The message names the file and says what to do (use the same configuration, or start
    afresh with ``resume: 0`` or by deleting the file).
    """


class RobotDescriptionError(FtcArmError, ValueError):
    """A URDF cannot be turned into an arm: unreadable, not XML, or a joint this package cannot drive.

    ``source`` names the file (or ``robot_description`` for URDF text) and ``reason`` the joint or
    element at fault and what to use instead; the message is one line, ``<source>: <reason>``.
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source, self.reason = source, reason
        super().__init__(f"{source}: {reason}")
