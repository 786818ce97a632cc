"""A node's process ends after Ctrl-C even when the middleware's teardown hangs (nodes/lifecycle.teardown)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.graph

SCRIPT = textwrap.dedent("""
    import ctypes, sys, time
    from ftc_arm_ros.nodes import lifecycle

    class Node:
        def destroy_node(self):
            if sys.argv[1] == "hang":
                time.sleep(120)  # a teardown that never ends
            elif sys.argv[1] == "hang_holding_the_gil":
                ctypes.PyDLL(None).sleep(120)  # C code that keeps the GIL: the watchdog thread cannot run

    lifecycle.teardown(Node(), lambda: print("last words", file=sys.stderr, flush=True), 3, limit_s=0.5)
    print("returned", flush=True)
""")


def _run(mode: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=60,
                          check=False)


def test_a_teardown_that_hangs_ends_the_process_with_its_code_and_last_words() -> None:
    done = _run("hang")
    assert done.returncode == 3, done.stderr
    assert "did not finish its teardown within 0.5 s" in done.stderr and "last words" in done.stderr
    assert "returned" not in done.stdout


def test_a_teardown_that_finishes_returns_and_says_nothing() -> None:
    done = _run("quick")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "returned" and "teardown" not in done.stderr and "last words" not in done.stderr


def test_a_teardown_that_hangs_holding_the_gil_is_ended_by_the_kernel() -> None:
    """The watchdog thread cannot run then; the interval timer's SIGALRM, at its default action, ends the process."""
    done = _run("hang_holding_the_gil")
    assert done.returncode == -signal.SIGALRM, done.stderr
    assert "returned" not in done.stdout
