"""StepPairing: each state with the command stamped one step before it, however the two streams arrive.

The truth is computed from the whole streams at once: state k goes with command k - 1 if that
command was ever sent, else its interval is lost. The pairing sees the streams one message at
a time, in bursts (a late reader's history) or interleaved, and must end up with the same pairs.
"""

from __future__ import annotations

import random

import pytest

from ftc_arm_ros.core.detector import detector_coverage, run_intervals
from ftc_arm_ros.core.pairing import Arrival, PairingError, StepPair, StepPairing

pytestmark = pytest.mark.unit

MS = 1_000_000
N = 400
LOST = {17, 18, 250}
"""Commands never sent (stamps in ms): two in a row and one alone."""


def truth(n: int, lost: set[int]) -> list[tuple[int, int | None, bool]]:
    """(state ms, command ms or None, lost) per state: the first has no interval, then k with k - 1."""
    return [(0, None, False)] + [(k, None, True) if k - 1 in lost else (k, k - 1, False) for k in range(1, n)]


def as_rows(pairs: list[StepPair[int, int]]) -> list[tuple[int, int | None, bool]]:
    for p in pairs:
        assert p.state == p.t_ns // MS  # each state is handed out with its own payload
    return [(p.t_ns // MS, p.command, p.lost) for p in pairs]


def feed(pairing: StepPairing[int, int], events: list[tuple[str, int]]) -> list[StepPair[int, int]]:
    out: list[StepPair[int, int]] = []
    for kind, k in events:
        if kind == "state":
            pairing.add_state(k * MS, k)
        else:
            pairing.add_command(k * MS, k)
        out += pairing.pairs()
    return out


def streams(n: int, lost: set[int]) -> tuple[list[tuple[str, int]], list[tuple[str, int]]]:
    return [("state", k) for k in range(n)], [("command", k) for k in range(n) if k not in lost]


def test_a_late_reader_pairs_a_burst_of_states_then_a_burst_of_commands() -> None:
    states, commands = streams(N, LOST)
    pairing: StepPairing[int, int] = StepPairing(depth=1000)
    assert as_rows(feed(pairing, states)) == [(0, None, False)]  # every other state waits for its command
    assert pairing.waiting == N - 1
    got = as_rows(feed(pairing, commands))
    assert [(0, None, False), *got] == truth(N, LOST) and pairing.waiting == 0


def test_commands_first_then_states_give_the_same_pairs() -> None:
    states, commands = streams(N, LOST)
    assert as_rows(feed(StepPairing(depth=1000), commands + states)) == truth(N, LOST)


@pytest.mark.parametrize("seed", range(5))
def test_any_interleaving_of_the_two_in_order_streams_gives_the_same_pairs(seed: int) -> None:
    states, commands = streams(N, LOST)
    rng = random.Random(seed)
    events = []
    while states or commands:  # each stream stays in its own order, as from one reliable writer
        source = states if states and (not commands or rng.random() < 0.5) else commands
        events.append(source.pop(0))
    assert as_rows(feed(StepPairing(depth=1000), events)) == truth(N, LOST)


def test_a_missing_command_is_waited_for_until_a_later_one_comes() -> None:
    pairing: StepPairing[int, int] = StepPairing(depth=1000)
    got = feed(pairing, [("state", 0), ("state", 1), ("state", 2), ("command", 0)])
    assert as_rows(got) == [(0, None, False), (1, 0, False)] and pairing.waiting == 1  # 2 waits for 1
    assert as_rows(feed(pairing, [("command", 2)])) == [(2, None, True)]  # 2 came after 1: 1 is lost


def test_states_beyond_the_depth_give_up_their_command() -> None:
    pairing: StepPairing[int, int] = StepPairing(depth=5)
    got = feed(pairing, [("state", k) for k in range(20)])
    assert as_rows(got) == [(0, None, False), *((k, None, True) for k in range(1, 15))]
    assert pairing.waiting == 5
    got = feed(pairing, [("command", k) for k in range(14, 20)])
    assert as_rows(got) == [(k, k - 1, False) for k in range(15, 20)]


def test_commands_beyond_the_depth_drop_the_oldest() -> None:
    pairing: StepPairing[int, int] = StepPairing(depth=5)
    got = feed(pairing, [("command", k) for k in range(20)] + [("state", k) for k in range(20)])
    assert as_rows(got) == [(0, None, False), *((k, None, True) for k in range(1, 16)),
                            *((k, k - 1, False) for k in range(16, 20))]


def test_a_repeated_state_is_ignored_and_a_stamp_going_back_is_refused() -> None:
    pairing: StepPairing[int, int] = StepPairing(depth=10)
    assert pairing.add_state(0, 0) is Arrival.ADDED
    assert pairing.add_state(MS, 1) is Arrival.ADDED
    assert pairing.add_state(MS, 1) is Arrival.REPEAT  # waiting
    pairing.add_command(0, 0)
    assert len(pairing.pairs()) == 2
    assert pairing.add_state(MS, 1) is Arrival.REPEAT  # handed out already
    pairing.add_state(3 * MS, 3)
    with pytest.raises(PairingError, match="not after"):
        pairing.add_state(2 * MS, 2)
    assert pairing.waiting == 1  # unchanged


def test_stamp_zero_after_later_ones_starts_a_new_run_with_the_commands_that_came_for_it() -> None:
    pairing: StepPairing[int, int] = StepPairing(depth=10)
    feed(pairing, [("state", 0), ("command", 0), ("state", 1), ("command", 1), ("state", 2), ("state", 3)])
    assert pairing.waiting == 1  # 3 waits for command 2 of the old run
    pairing.add_command(0, 100)  # the new run's first command, before its first state
    assert pairing.add_state(0, 0) is Arrival.NEW_RUN and pairing.waiting == 1
    pairing.add_state(MS, 1)
    assert [(p.t_ns, p.command, p.lost) for p in pairing.pairs()] == [(0, None, False), (MS, 100, False)]


def test_coverage_is_the_share_of_the_run_s_intervals_taken() -> None:
    assert run_intervals(5000 * MS, MS) == 5000
    assert detector_coverage(0, 5000) == 1.0
    assert detector_coverage(3000, 5000) == pytest.approx(0.4)
    assert detector_coverage(6000, 5000) == 0.0 and detector_coverage(0, 0) == 1.0
