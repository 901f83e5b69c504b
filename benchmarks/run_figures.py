"""`make run`'s figures (vivo-bench compare): FC and BSJ subsidence and rotation at 1, 2,
3 and 4 kN, to judge a change that is not bit-identical against the noise level (issue 9).

On the loading ramp, the first recorded (filtered) row at or past each force; 4 kN is
the peak; the cage pose relative to the reference snapshot (after the pre-load), as the
run summary reports it: subsidence (mm, descent of the cage's bottom-face centre) and
FE rotation (deg, about y: - is into the 20 PCF half with the shipped sets). Run
`python benchmarks/run_figures.py [--json FILE]` in a tree (A/B: with that tree as the working directory and on
PYTHONPATH), then compare the trees' files; main with the next noise seed moved these
by 0.0009 deg and 0.0004 mm (benchmarks/results/make_run_noise_s6.json).

Beside the figures: the SHA-256 of every raw and recorded row of each run, so a change
claimed bit-identical shows it (the same hashes as main's).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np

from protocols.analysis import Collector
from protocols.run_engine import COLUMNS
from protocols.sop import run_sop

FORCES_KN = (1, 2, 3, 4)


class _Hasher:
    """Subscriber: SHA-256 of the raw and of the recorded rows of every `samples` block."""

    def __init__(self):
        self.raw, self.recorded, self.rows = hashlib.sha256(), hashlib.sha256(), 0

    def __call__(self, name: str, doc: dict) -> None:
        if name == "samples":
            self.raw.update(np.ascontiguousarray(doc["raw"], dtype=np.float64).tobytes())
            self.recorded.update(np.ascontiguousarray(doc["recorded"], dtype=np.float64).tobytes())
            self.rows += len(doc["raw"])


def figures(setup: str) -> dict:
    """{'1kN': [subsidence mm, rotation deg], ..., 'sha256': {...}} of the default `run`
    of `setup`."""
    col = Collector()
    h = _Hasher()
    s = run_sop(setup, trackers=False, subscribers=[col, h])     # make run's defaults
    if s["exit_status"] != "success":
        raise RuntimeError(f"{setup}: {s['exit_status']} ({s['reason']})")
    rec = col.recorded()                        # ramp and peak hold (the summary's rows)
    i = {n: k for k, n in enumerate(COLUMNS)}
    ref = np.asarray(col.snapshots["reference"]["cage_pose"])
    vl = rec[:, i["load_Fz_n"]]
    out = {}
    for f in FORCES_KN:
        k = int(np.argmax(vl)) if f == FORCES_KN[-1] else int(np.argmax(vl >= 1000.0 * f))
        out[f"{f}kN"] = [round(float(-(rec[k, i["cage_SI"]] - ref[2]) * 1e3), 6),
                         round(float(np.degrees(rec[k, i["cage_FE"]] - ref[4])), 6)]
    out["sha256"] = {"raw_rows": h.rows, "raw": h.raw.hexdigest(),
                     "recorded": h.recorded.hexdigest()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    res = {"columns": "subsidence_mm, rotation_deg", "tree": str(Path.cwd()), "commit": head,
           "fc": figures("fc"), "bsj": figures("bsj")}
    print(json.dumps(res, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
