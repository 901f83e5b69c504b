"""`vivo-bench export FILE.h5 ... [--csv DIR] [--append TABLE.csv]`: run files to CSV.

`--csv DIR` writes, per run file, one CSV per SOP step (the filtered record, units in
the column names) and `<stem>_summary.csv` (one row). `--append TABLE.csv` adds one
summary row per run file to a table (created with its header when missing), so a
lab series (e.g. 12 samples per set-up) ends as one table. Every output is checked
before anything is written (protocols/outputs.py).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from protocols.outcomes import EXIT_CODES_HELP

EXAMPLES = """examples:
  vivo-bench export runs/fc.h5 --csv runs/fc-csv
  vivo-bench export runs/SB-*-fc.h5 --append series-fc.csv     # one row per sample
"""


def register(sub) -> None:
    p = sub.add_parser("export", help="run files to CSV: curves per step, a summary row per run",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog=EXAMPLES + "\n" + EXIT_CODES_HELP)
    p.add_argument("files", nargs="+", metavar="FILE.h5", help="run files (`run --out`)")
    p.add_argument("--csv", default=None, metavar="DIR",
                   help="folder for the per-step curves and the summary (created if missing)")
    p.add_argument("--append", default=None, metavar="TABLE.csv",
                   help="append one summary row per file to this table (created if missing)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing CSV files in --csv DIR (default: refuse)")
    p.set_defaults(func=_export)


def _export(args) -> int:
    from protocols.export import (check_summary_table, curve_names, summary_row, write_curves,
                                  write_summary)
    from protocols.outputs import OutputError, check_file, check_folder, prepare, prepare_folder
    if args.csv is None and args.append is None:
        raise OutputError("--csv/--append", None, "at least one of --csv DIR, --append TABLE.csv")
    names = {}
    for f in args.files:
        p = Path(f)
        if not p.is_file():
            raise OutputError("FILE.h5", f, "an existing run file")
        try:
            names[f] = curve_names(p) + [f"{p.stem}_summary.csv"]
        except (OSError, KeyError) as exc:
            raise OutputError("FILE.h5", f, f"a vivo-bench run file ({exc})") from None
    if args.csv is not None:
        every = [n for ns in names.values() for n in ns]
        if len(set(every)) != len(every):
            raise OutputError("FILE.h5", " ".join(args.files), "files with different names")
        check_folder("--csv", args.csv, every, args.overwrite)
    if args.append is not None:
        check_summary_table(args.append)
        check_file("--append", args.append, overwrite=True, suffixes=(".csv",))
    rows = [summary_row(f) for f in args.files]
    if args.csv is not None:
        d = prepare_folder(args.csv)
        for f, row in zip(args.files, rows):
            written = write_curves(f, d)
            write_summary([row], d / names[f][-1])
            print(f"{f}: {len(written)} step curves and {names[f][-1]} in {d}")
    if args.append is not None:
        write_summary(rows, prepare(args.append), append=True)
        print(f"{len(rows)} summary row(s) appended to {args.append}")
    return 0
