"""`vivo-bench material ...`: list, show, drive, check, fit and demo."""
from __future__ import annotations

import json


def register(sub) -> None:
    p = sub.add_parser("material", help="the material library")
    msub = p.add_subparsers(dest="material_command", required=True)
    q = msub.add_parser("list", help="preset names")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_list)


def _list(args) -> int:
    from solver.materials import preset_names
    names = preset_names()
    print(json.dumps(names) if args.json else "\n".join(names))
    return 0
