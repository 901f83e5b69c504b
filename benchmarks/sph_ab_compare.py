"""Same answer in fewer steps? Two sph_study.py runs of one set-up, base against variant.

    .venv/bin/python benchmarks/sph_ab_compare.py BASE.json VARIANT.json [BASE2 VARIANT2 ...]
        --out benchmarks/results/NAME.json [--case TEXT]

Per pair: SPH steps and re-solves (to the peak hold), and at 1, 2, 3, 4 kN the axial
subsidence (mm) and rotation (deg) of both, with the verdict of the repo's "same answer"
(tests/test_sph_rig_study.py's trust-region test: subsidence within 3 % + 1 um, rotation
within 5 % + 0.01 deg, at every point), and the force where the rotation steepens. Exit 0
whatever the verdict (it is in the JSON and on stdout).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

SUB_REL, SUB_ABS_MM = 0.03, 1e-3
ROT_REL, ROT_ABS_DEG = 0.05, 0.01
POINTS = ("1kN", "2kN", "3kN", "4kN")


def compare(base: dict, var: dict) -> dict:
    pts, same = {}, True
    for p in POINTS:
        if p not in base["at"] or p not in var["at"]:
            pts[p] = None
            same = False
            continue
        b, v = base["at"][p], var["at"][p]
        ds = v["subsidence_mm"] - b["subsidence_mm"]
        dr = v["rotation_deg"] - b["rotation_deg"]
        ok = abs(ds) <= SUB_REL * abs(b["subsidence_mm"]) + SUB_ABS_MM and \
            abs(dr) <= ROT_REL * abs(b["rotation_deg"]) + ROT_ABS_DEG
        same &= ok
        pts[p] = {"base": b, "variant": v, "subsidence_change_pct":
                  100.0 * ds / b["subsidence_mm"] if b["subsidence_mm"] else None,
                  "rotation_change_deg": dr, "within": ok}
    bs, vs = base["summary"], var["summary"]
    return {"sph_steps": [bs["sph_steps"], vs["sph_steps"]],
            "steps_change_pct": 100.0 * (vs["sph_steps"] / bs["sph_steps"] - 1.0),
            "resolves": [bs["resolves"], vs["resolves"]],
            "sph_wall_s": [base["sph_wall_s"], var["sph_wall_s"]],
            "rotation_steepens_at_n": [base["rotation_steepens_at_n"], var["rotation_steepens_at_n"]],
            "points": pts, "same_answer": bool(same)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+", help="BASE VARIANT pairs of sph_study.py JSON")
    ap.add_argument("--out", required=True)
    ap.add_argument("--case", default="")
    a = ap.parse_args(argv)
    if len(a.files) % 2:
        ap.error(f"files: BASE VARIANT pairs, got {len(a.files)} files")
    pairs = {}
    for fb, fv in zip(a.files[::2], a.files[1::2]):
        b, v = (json.loads(Path(f).read_text()) for f in (fb, fv))
        pairs[f"{fb} -> {fv}"] = {"code": [b.get("code"), v.get("code")], **compare(b, v)}
    res = {"case": a.case, "tolerance": f"same answer: subsidence within {SUB_REL:.0%} + "
           f"{SUB_ABS_MM * 1e3:g} um, rotation within {ROT_REL:.0%} + {ROT_ABS_DEG} deg at 1-4 kN "
           "(tests/test_sph_rig_study.py's trust-region test)", "pairs": pairs}
    Path(a.out).write_text(json.dumps(res, indent=1))
    for k, r in pairs.items():
        print(k, f"steps {r['sph_steps']} ({r['steps_change_pct']:+.1f} %) resolves {r['resolves']}",
              "same answer" if r["same_answer"] else "NOT the same answer")
        for p, q in r["points"].items():
            if q:
                print(f"  {p}: {q['base']['subsidence_mm']:.3f} -> {q['variant']['subsidence_mm']:.3f} mm, "
                      f"{q['base']['rotation_deg']:.3f} -> {q['variant']['rotation_deg']:.3f} deg"
                      + ("" if q["within"] else "  (outside)"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
