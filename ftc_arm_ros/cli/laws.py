"""``ftc_arm laws``: the control laws installed here, each with its parameters (what ``--controller`` accepts)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..core.params import ParamSpec
from ..core.registry import ENTRY_POINT_GROUP, Registry, registry


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser("laws", help=f"list the control laws installed (entry points {ENTRY_POINT_GROUP}) "
                                    "with their parameters, and any that failed to load")
    p.add_argument("--json", action="store_true", help="print them as JSON (keys: docs/your_law.md)")
    p.set_defaults(func=command)


def _spec(spec: ParamSpec) -> dict[str, Any]:
    return {"name": spec.name, "type": spec.kind, "default": list(spec.default) if isinstance(spec.default, tuple)
            else spec.default, "accepts": spec.allowed(), "description": spec.description,
            "read_only": spec.read_only}


def listing(laws: Registry) -> dict[str, Any]:
    """What ``--json`` prints: every law with its source and parameters, the broken ones with their reason."""
    return {
        "group": ENTRY_POINT_GROUP,
        "laws": [{"name": name, "summary": entry.plugin.summary, "source": entry.source, "builtin": entry.builtin,
                  "estimates": entry.plugin.estimates, "parameters": [_spec(s) for s in entry.plugin.params]}
                 for name, entry in laws.laws.items()],
        "broken": [{"name": b.name, "source": b.source, "reason": b.reason} for b in laws.broken.values()],
        "notes": list(laws.notes),
    }


def command(args: argparse.Namespace) -> int:
    """Print the installed laws; exit 0 even if some failed to load (they are listed with the reason)."""
    laws = registry()
    if args.json:
        print(json.dumps(listing(laws), indent=2))
        return 0
    for name, entry in laws.laws.items():
        print(f"{name}: {entry.plugin.summary}")
        print(f"  from {entry.source}" + ("; alpha_hat is an estimate" if entry.plugin.estimates else ""))
        for spec in entry.plugin.params:
            print(f"  {spec.name} = {json.dumps(_spec(spec)['default'])}: {spec.allowed()}")
    for b in laws.broken.values():
        print(f"{b.name}: BROKEN ({b.source}): {b.reason}")
    for note in laws.notes:
        print(f"ftc_arm laws: note: {note}", file=sys.stderr)
    return 0
