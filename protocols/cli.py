"""The `vivo-bench` command line: one sub-command per concept, each in its own module.

Every module in COMMAND_MODULES exposes `register(subparsers)`, which adds its
sub-command(s) and sets `func(args) -> int` on the parser. Errors that are the
user's (a `ValueError`, e.g. MaterialError) print one line and exit 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    "protocols.cli_calibrate",
    "protocols.cli_material",
    "protocols.cli_run",
    "protocols.cli_sph",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vivo-bench",
                                     description="Virtual six-axis bench for cage subsidence tests")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        print(f"vivo-bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
