"""The foam's tilting moment on a rotation-locked cage, against the BSJ joint's friction
lever: why BSJ holds the cage flat where FC lets it tilt.

    python benchmarks/study_locked_moment.py [--resolution 6] [--out FILE.json]

Runs the study's locked twin (the solver's cage ramp of the shipped CF-Issa sandwich to
4 kN, rotations and lateral translations held; protocols/study.py LOCKED) and writes,
at 1, 2, 3 and 4 kN: the contact wrench on the cage (N, N.m, about its bottom-face
centre), the moment about the BSJ ball centre (the joint at the implant, h = 10 mm above
the bottom face: My_ball = My - h Fx) and its lever e = |My_ball| / Fz (mm). The joint's
friction holds the cage while e < mu_j r (r the ball radius, 12.7 mm: 1.02 mm at the
rig's mu_j 0.08). Default output benchmarks/results/locked_moment_<res>.json."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from protocols.study import LOAD_PATH, LOCKED, PEAK_HOLD, SAMPLES  # noqa: E402
from protocols.study_factors import build_model, case_input, resolve_values  # noqa: E402
from solver.fixtures import FixtureCoupling  # noqa: E402
from solver.sph.drivers import RAMP_TRANSITS, cage_force_ramp, effective_wave_speed  # noqa: E402

#: The BSJ joint at the implant: its centre above the cage's bottom face (m).
JOINT_HEIGHT_M = 10e-3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=6)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    case = case_input("CF-Issa", resolve_values({}))
    model = build_model(case, a.resolution)
    ramp_time = RAMP_TRANSITS * case.edge_m / effective_wave_speed(model)
    t0 = time.perf_counter()
    r = cage_force_ramp(4000.0, locked=LOCKED, model=model, friction=case.cage_friction,
                        ramp_time=ramp_time, load_path=LOAD_PATH,
                        samples=int(SAMPLES * (1.0 + PEAK_HOLD)))
    h = r.history.arrays()
    path = np.asarray(LOAD_PATH)
    top = np.maximum.accumulate(4000.0 * np.interp(h["time_s"] / ramp_time, path[:, 0], path[:, 1]))
    fx = FixtureCoupling()
    lever = fx.joint_friction * fx.ball_radius_m
    rows = []
    for f in (1000.0, 2000.0, 3000.0, 4000.0):
        k = int(np.argmax(top >= f * 0.999))
        w = h["wrench"][k]
        my_ball = w[4] - JOINT_HEIGHT_M * w[0]
        rows.append({"applied_n": f, "fx_n": w[0], "fy_n": w[1], "fz_n": w[2], "mx_nm": w[3],
                     "my_nm": w[4], "my_ball_nm": my_ball,
                     "e_bottom_mm": abs(w[4]) / w[2] * 1e3, "e_ball_mm": abs(my_ball) / w[2] * 1e3})
    res = {"command": "python benchmarks/study_locked_moment.py " + " ".join(
               sys.argv[1:] if argv is None else argv),
           "units": "N, N.m about the cage's bottom-face centre; e in mm; SPH rig frame",
           "resolution": a.resolution, "joint_height_m": JOINT_HEIGHT_M,
           "joint_friction": fx.joint_friction, "ball_radius_m": fx.ball_radius_m,
           "friction_lever_mm": lever * 1e3, "at": rows, "wall_s": time.perf_counter() - t0,
           "machine": "shared 2-core machine (wall time as measured)"}
    out = Path(a.out) if a.out else Path(__file__).parent / "results" / \
        f"locked_moment_{a.resolution}.json"
    out.write_text(json.dumps(res, indent=1, default=float))
    for row in rows:
        print(f"{row['applied_n']:.0f} N: e about the ball {row['e_ball_mm']:.3f} mm "
              f"(bottom {row['e_bottom_mm']:.3f}), Fx {row['fx_n']:.1f} N; "
              f"joint lever {lever * 1e3:.3f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
