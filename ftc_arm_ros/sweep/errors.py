"""Errors of ``ftc_arm sweep``: each message is one line that says what is wrong and what would do."""

from __future__ import annotations

import signal

from ..core.errors import FtcArmError


class SweepError(FtcArmError, ValueError):
    """A sweep cannot run as asked (base class of the errors below)."""


class CampaignError(SweepError):
    """The campaign file is refused before any run: a key, a value, a distribution or the run count."""


class ResumeError(SweepError):
    """The output folder holds another campaign's results, or is in use by another sweep."""


class BackendError(SweepError):
    """The backend options do not fit together, or the dask backend is not installed."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM (``signum``) during a sweep: ``done`` of ``total`` runs are in ``results``; rerun resumes."""

    def __init__(self, done: int, total: int, results: str, signum: int = signal.SIGINT) -> None:
        super().__init__(f"{done} of {total} runs done")
        self.done, self.total, self.results, self.signum = done, total, results, signum
