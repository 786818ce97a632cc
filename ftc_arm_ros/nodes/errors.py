"""How a node process ends when it fails (beyond the core's configuration and checkpoint errors)."""

from __future__ import annotations

RECORDING_FAILED_EXIT = 3
"""Exit status of a node process whose recording failed (2 is a refused configuration)."""
