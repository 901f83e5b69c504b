"""`vivo-bench gains show [FILE.toml]`: the gain set a run would use, every axis and mode.

A file that sets only some axes shows the shipped gains for the rest (controllers/gains.py).
Units: force mode kp m/N (rad/(N.m) on the rotations), ki m/(N.s), kd m.s/N; displacement
mode kp and ff dimensionless, ki 1/s; limits in m or rad (per s for the rate).
"""
from __future__ import annotations

import argparse
import json

from protocols.outcomes import EXIT_CODES_HELP

KEYS = ("kp", "ki", "kd", "tf_s", "b", "ff", "output_limit", "rate_limit", "kaw")


def register(sub) -> None:
    p = sub.add_parser("gains", help="servo gain sets")
    gsub = p.add_subparsers(dest="gains_command", required=True)
    q = gsub.add_parser("show", help="print a gain set (default: the shipped one)",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog="examples:\n  vivo-bench gains show\n"
                               "  vivo-bench gains show my-gains.toml --json\n\n"
                               + __doc__.split("\n\n", 1)[1] + "\n" + EXIT_CODES_HELP)
    q.add_argument("file", nargs="?", default=None, metavar="FILE.toml",
                   help="gain-set TOML (default: the shipped pre-calibrated servo response)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=_show)


def _show(args) -> int:
    from controllers.gains import load
    gs = load(args.file)
    d = gs.to_dict()
    if args.json:
        print(json.dumps(dict(d, source=gs.source)))
        return 0
    lines = [f"{gs.name} ({gs.source or 'shipped'})",
             f"{'mode':13s}{'axis':5s}" + "".join(f"{k:>13s}" for k in KEYS)]
    for mode in ("force", "displacement"):
        for ax, g in d[mode].items():
            lines.append(f"{mode:13s}{ax:5s}" + "".join(f"{g[k]:13.4g}" for k in KEYS))
    print("\n".join(lines))
    return 0
