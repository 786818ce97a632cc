"""A node's checkpoint: the one way the three stateful nodes open (and resume) theirs."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node

from ..core import checkpoint
from ..core.errors import CheckpointError
from ..core.params import ParamValue


def open_checkpoint(node: Node, values: dict[str, ParamValue], kind: str, fingerprint: str,
                    restore: Callable[[checkpoint.Snapshot], str]) -> checkpoint.CheckpointWriter | None:
    """The node's checkpoint writer (None without a ``checkpoint`` file), the one way in for all three.

    An open checkpoint (a crashed run) is resumed first when ``resume`` is set: ``restore``
    takes the snapshot into the node and says where it resumed, for the log; a field it finds
    missing or malformed becomes a :class:`CheckpointError` naming the file.
    """
    path = str(values["checkpoint"])
    if not path:
        return None
    snap = checkpoint.resumable(path, kind, fingerprint) if values["resume"] else None
    if snap is not None:
        try:
            where = restore(snap)
        except (KeyError, IndexError, TypeError, ValueError) as exc:  # CheckpointError is a ValueError
            if isinstance(exc, CheckpointError) and path in str(exc):
                raise
            article = "an" if kind[0] in "aeiou" else "a"
            raise CheckpointError(
                f"{path}: not {article} {kind} state ({exc!r}); start afresh with resume:=0") from exc
        node.get_logger().warning(f"resuming the crashed run from {path}{where}; set resume:=0 to start afresh")
    return checkpoint.CheckpointWriter(path, kind, fingerprint)
