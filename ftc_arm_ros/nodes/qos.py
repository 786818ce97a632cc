"""The QoS profiles of the graph's topics: lockstep steps, latched state, the clock, statuses."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP_DEPTH = 10_000
"""History of per-step topics: 5 s of steps at 2 kHz. The plant never waits for a recorder,
so a recorder that stalls (a flush, a busy machine) must find every step it has not read
yet still in the writers' history; at depth 100 a 50-ms stall lost steps."""
# Lockstep traffic as written: nothing may be lost, also to a reader that matches late. A
# DDS reader and writer match each other separately; until the reader's side has matched, a
# volatile reader drops what the writer sends it, and no call on the writer's side tells.
# A respawned plant's first states could so miss the recorder on a busy host. Transient_local
# writers let a late-matching transient_local reader (the recorder) fetch them from history.
STEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST, depth=STEP_DEPTH,
)
# Lockstep traffic as answered: a node that answers each step (the plant, the controller)
# reads volatile, so a restarted one never answers steps from before it started.
STEP_READER_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST, depth=STEP_DEPTH,
)
# State a late joiner must still get (true alpha, fault schedule, trajectory).
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST, depth=10,
)

# The sim clock as rclpy's TimeSource and `ros2 bag play --clock` read it: only the latest
# value matters, and a best-effort reader also matches a best-effort clock publisher.
CLOCK_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST, depth=1,
)
# A status that changes seldom and must reach a reader that joins late (the end of a run).
STATUS_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST, depth=1,
)
