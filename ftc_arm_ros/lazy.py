"""Public names of a subpackage, imported from their modules on first use."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping


def exports(package: str, home: Mapping[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for ``package``: ``home`` maps each public name to its module.

    Importing one name (say the tables, or the QoS profiles) then does not import the
    subpackage's heavy modules (rosbags, every node).
    """

    def attribute(name: str) -> object:
        if name not in home:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        target = home[name]  # a module of the package, or a relative name (``..signals``) beside it
        module = importlib.import_module(target, package) if target.startswith(".") else \
            importlib.import_module(f"{package}.{target}")
        return getattr(module, name)

    return attribute
