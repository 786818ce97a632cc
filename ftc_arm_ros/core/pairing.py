"""Each measured state with the command held before it, from two streams that arrive apart.

The detector judges the state stamped t_k together with the command stamped t_{k-1} (the
command answered at a state is held until the next). States and commands come on two topics,
each from one reliable writer that sends in stamp order, but not together: a reader that
matches late gets each writer's history in a burst, all the states so far and then all the
commands (or the other way round), and then both live. So a state whose command has not come
yet waits for it, and the command is taken as lost only when it cannot come any more:

- a later command has arrived (its writer sends in order, so the missing one was dropped), or
- more than ``depth`` states wait (the writers' history is that deep: a command older than
  that is gone from it).

A lost command skips one interval; the next state starts a new one. The commands kept are
bounded by ``depth`` too. A state stamped 0 after later ones starts a new run (a restarted
plant); a command stamped before the one that came last belongs to the next run.
"""

from __future__ import annotations

from collections import OrderedDict
from enum import Enum
from typing import Generic, NamedTuple, TypeVar

from .errors import FtcArmError

S = TypeVar("S")
C = TypeVar("C")


class PairingError(FtcArmError, ValueError):
    """A state that cannot be paired (a stamp going back, not to 0); nothing is changed."""


class Arrival(Enum):
    """What a state did to the pairing."""

    ADDED = "added"
    REPEAT = "repeat"
    """The same step again (a plant resending it to a restarted controller): ignored."""
    NEW_RUN = "new run"
    """Stamp 0 after later ones: the states still waiting were dropped, a new run begins."""


class StepPair(NamedTuple, Generic[S, C]):
    """A state ready for the detector, with the command held over the interval that ends at it."""

    t_ns: int
    state: S
    command: C | None
    """None at the run's first state and after a lost command: no interval ends here."""
    lost: bool
    """The command of the interval ending here never came: that interval is skipped."""


class StepPairing(Generic[S, C]):
    """Pairs stamped states with the commands stamped one step before them; see the module doc."""

    def __init__(self, depth: int) -> None:
        if depth < 1:
            raise ValueError(f"StepPairing: depth {depth}; expected at least 1")
        self.depth = depth
        self._states: OrderedDict[int, S] = OrderedDict()
        self._commands: OrderedDict[int, C] = OrderedDict()
        self._next_run: OrderedDict[int, C] = OrderedDict()
        """Commands stamped before the one that came last: the next run's, kept until its states come."""
        self._newest_command: int | None = None
        """The stamp of the last command of this run that arrived (the writer sends in stamp order)."""
        self.last_ns: int | None = None
        """The stamp of the last state handed out."""

    @property
    def waiting(self) -> int:
        """States that wait for their command."""
        return len(self._states)

    def add_state(self, t_ns: int, state: S) -> Arrival:
        """Queue a state; :class:`PairingError` for a stamp before the newest one (other than 0)."""
        newest = next(reversed(self._states)) if self._states else self.last_ns
        if t_ns in self._states or t_ns == self.last_ns:
            return Arrival.REPEAT
        arrival = Arrival.ADDED
        if newest is not None and t_ns < newest:
            if t_ns != 0:
                raise PairingError(f"stamp {t_ns} ns not after {newest} ns")
            self._new_run()
            arrival = Arrival.NEW_RUN
        self._states[t_ns] = state
        return arrival

    def add_command(self, t_ns: int, command: C) -> None:
        """Keep a command until the state after it comes (at most ``depth``: the oldest go first)."""
        if self._newest_command is not None and t_ns < self._newest_command and t_ns not in self._commands:
            pending = self._next_run
        else:
            pending = self._commands
            self._newest_command = t_ns
        pending[t_ns] = command
        while len(pending) > self.depth:
            pending.popitem(last=False)

    def pairs(self) -> list[StepPair[S, C]]:
        """Every state that is ready, in stamp order: its command known, or known to be lost."""
        out: list[StepPair[S, C]] = []
        while self._states:
            t_ns = next(iter(self._states))
            command: C | None = None
            lost = False
            if self.last_ns is not None:
                command = self._commands.get(self.last_ns)
                if command is None:
                    newer = self._newest_command is not None and self._newest_command > self.last_ns
                    if not newer and len(self._states) <= self.depth:
                        break  # it may still come
                    lost = True
            out.append(StepPair(t_ns, self._states.pop(t_ns), command, lost))
            self.last_ns = t_ns
            while self._commands and next(iter(self._commands)) < t_ns:
                self._commands.popitem(last=False)  # held before this state: never needed again
        return out

    def _new_run(self) -> None:
        self._states.clear()
        self._commands, self._next_run = self._next_run, OrderedDict()
        self._newest_command = next(reversed(self._commands)) if self._commands else None
        self.last_ns = None


__all__ = ["Arrival", "PairingError", "StepPair", "StepPairing"]
