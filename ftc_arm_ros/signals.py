"""Signals that end a long command cleanly: the first becomes an exception, later ones wait.

No ROS here: ``ftc_arm sweep`` uses it as ``ftc_arm run`` does.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class RunInterrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP reached ``ftc_arm run``; the nodes are being stopped.

    A KeyboardInterrupt, so no ``except Exception`` on the way swallows it.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.signal_name = signal.Signals(signum).name
        super().__init__(self.signal_name)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def stop_on_signals(again: str = "ftc_arm run: {signal} again: still stopping the nodes") -> Iterator[None]:
    """Turn the first SIGINT, SIGTERM or SIGHUP into :class:`RunInterrupted`; later ones print ``again``.

    Installed explicitly: a run started with ``&`` from a script inherits SIGINT as ignored,
    and SIGTERM would otherwise kill this process and leave its nodes running. A second
    signal while the nodes are being stopped must not cut that short (the bag is closing).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stopping: list[int] = []

    def handler(signum: int, _frame: object) -> None:
        if stopping:
            print(again.format(signal=signal.Signals(signum).name), file=sys.stderr, flush=True)
            return
        stopping.append(signum)
        raise RunInterrupted(signum)

    old = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
