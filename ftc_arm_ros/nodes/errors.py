"""Errors raised by the nodes (beyond the core's configuration and checkpoint errors)."""

from __future__ import annotations

from ..core.errors import FtcArmError


class RecordingError(FtcArmError, RuntimeError):
    """The bag recorder cannot write any more: the recording is over, the process exits non-zero.

    The message names the bag, the cause (e.g. no space left) and how far the bag is good.
    """


RECORDING_FAILED_EXIT = 3
"""Exit status of a node process whose recording failed (2 is a refused configuration)."""
