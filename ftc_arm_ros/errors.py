"""Errors of the package's top-level helpers (ROS domains, benchmarks); the core's are in core/errors.py."""

from __future__ import annotations

from .core.errors import FtcArmError


class DomainIdError(FtcArmError, ValueError):
    """A ROS domain id (``ROS_DOMAIN_ID`` or ``--domain-id``) no participant can use, refused before any ROS call.

    The message is one line: where the id came from, what it was, and what would be accepted.
    """


class BenchError(FtcArmError, ValueError):
    """An ``ftc_arm bench`` option that cannot be measured, refused before anything is started."""
