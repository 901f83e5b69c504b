"""Redraw a `vivo-bench study sensitivity` tornado figure from the study's own files
(study.json for the spec, study.csv for the rows), e.g. after a change to the figure.

    python benchmarks/study_tornado.py DIR [--out FILE.png] [--overwrite]

Writes DIR/tornado.png unless --out is given (an existing --out needs --overwrite;
DIR/tornado.png is the study's own figure and is replaced)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from protocols.outputs import check_file, prepare  # noqa: E402
from protocols.study import StudyResult, read_csv, spec_of_json  # noqa: E402
from protocols.study_plots import tornado  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", metavar="DIR")
    ap.add_argument("--out", default=None, metavar="FILE.png")
    ap.add_argument("--overwrite", action="store_true")
    a = ap.parse_args(argv)
    d = Path(a.dir)
    out = Path(a.out) if a.out else d / "tornado.png"
    if a.out:
        out = check_file("--out", a.out, a.overwrite, suffixes=(".png",))
        prepare(out)
    spec = spec_of_json(json.loads((d / "study.json").read_text()))
    rows = read_csv(d / "study.csv")
    pts = [p for p in spec.points() if p.key in rows]
    res = StudyResult(spec, pts, [rows[p.key] for p in pts], [], 0.0, [], {})
    if not tornado(res, str(out)):
        print(f"{d}: no one-at-a-time effects to draw", file=sys.stderr)
        return 4
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
