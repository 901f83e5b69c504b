"""The `vivo-bench` command line: one sub-command per concept, each in its own module.

Every module in COMMAND_MODULES exposes `register(subparsers)`, which adds its
sub-command(s) and sets `func(args) -> int` on the parser. Errors that are the
user's (a `ValueError`, e.g. MaterialError) print one line and exit 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from protocols.outcomes import EXIT_CODES_HELP

COMMAND_MODULES = (
    "protocols.cli_calibrate",
    "protocols.cli_material",
    "protocols.cli_run",
    "protocols.console",
    "protocols.cli_analysis",
    "protocols.cli_sph",
    "protocols.cli_gains",
    "protocols.cli_export",
    "protocols.cli_tune",
    "protocols.cli_sweep",
    "protocols.cli_can",
    "protocols.cli_study",
)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("vivo-bench")
    except PackageNotFoundError:
        return "(source tree)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vivo-bench",
                                     description="Virtual six-axis bench for cage subsidence tests",
                                     epilog=EXIT_CODES_HELP,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"vivo-bench {_version()}")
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
    except KeyboardInterrupt:
        # outside a run (runs handle SIGINT themselves): one line, no traceback
        from protocols.outcomes import EXIT_INTERRUPTED
        print("vivo-bench: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
