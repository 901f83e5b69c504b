"""Bit-identity check of a speed change (issue 9): SHA-256 of every raw and recorded row
of the default FC and BSJ SOP (`make run`'s plans, nothing written, trackers off).

A change claimed to leave the records bit for bit as they were gives the same hashes
as main. Run `python benchmarks/record_hash.py [--json FILE]` in each tree (A/B: that
tree as the working directory and on PYTHONPATH), then compare; a change that is not
bit-identical is judged by `benchmarks/run_figures.py` against the noise level instead.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np

from protocols.sop import run_sop


class _Hasher:
    """Subscriber: hashes the raw and recorded rows of every `samples` document."""

    def __init__(self):
        self.raw, self.recorded, self.rows = hashlib.sha256(), hashlib.sha256(), 0

    def __call__(self, name: str, doc: dict) -> None:
        if name == "samples":
            self.raw.update(np.ascontiguousarray(doc["raw"], dtype=np.float64).tobytes())
            self.recorded.update(np.ascontiguousarray(doc["recorded"], dtype=np.float64).tobytes())
            self.rows += len(doc["raw"])


def hashes(setup: str) -> dict:
    h = _Hasher()
    s = run_sop(setup, trackers=False, subscribers=[h])
    return {"exit_status": s["exit_status"], "raw_rows": h.rows,
            "raw_sha256": h.raw.hexdigest(), "recorded_sha256": h.recorded.hexdigest()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    res = {"tree": str(Path.cwd()), "commit": head, "fc": hashes("fc"), "bsj": hashes("bsj")}
    print(json.dumps(res, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
