"""The bring-up's errors."""

from __future__ import annotations

from ..core import FtcArmError


class GraphError(FtcArmError, RuntimeError):
    """A node of the graph failed or the run did not finish."""


class DomainTakenError(GraphError):
    """Another graph of this package runs on the domain and namespace a bring-up would use."""
