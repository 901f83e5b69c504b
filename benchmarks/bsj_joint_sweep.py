"""BSJ on a reduced specimen over joint friction and joint-centre height.

For each (mu_j, joint position) the full BSJ SOP runs in the rig (shipped gains,
speed-up 10) and the same load path is solved directly on the specimen with the
other five rig axes held exactly at zero (an infinitely stiff rig): the difference
is the effect of the rig's finite lateral/rotational compliance in displacement
control. Writes benchmarks/results/bsj_joint_sweep_<specimen>.csv (units in the
header); the specimen is the factory's default (the macro-element) unless named.

    .venv/bin/python benchmarks/bsj_joint_sweep.py [specimen]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from protocols.sop import run_sop
from rig.config import load_config
from rig.fixtures import coupling
from solver.errors import SpecimenError
from solver.factory import DEFAULT, make

from results_csv import write_rows

FRICTIONS = (0.05, 0.08, 0.10, 0.15)
POSITIONS = (("implant", None), ("given", 0.020), ("given", 0.050), ("pushrod", None),
             ("astm", None))
RESULTS = Path(__file__).parent / "results"


def direct(fx, specimen: str = DEFAULT, peak_n: float = 4000.0, preload_n: float = 10.0, steps: int = 200):
    """Cage descent (mm) and rotation (deg, + into the weak foam) at the peak, with the
    rig pose held except z, which is solved for each force (bisection on the path)."""
    sp = make(specimen, "CF-Issa", fx)
    pose = np.zeros(6)
    out = {}
    z = 0.0
    for f in np.linspace(preload_n, peak_n, steps):
        lo, hi = z - 2e-3, z
        for _ in range(40):           # Fz(z) is monotone along a loading path
            mid = 0.5 * (lo + hi)
            st = sp.arrays.copy()
            pose[2] = mid
            try:
                deep = sp.respond(pose)[2] > f
            except SpecimenError:        # the joint cannot balance there: beyond the path
                deep = True
            sp.arrays[:] = st
            lo, hi = (mid, hi) if deep else (lo, mid)
        z = 0.5 * (lo + hi)
        pose[2] = z
        sp.respond(pose)
        cage = sp.state().cage_pose
        if f == preload_n:
            ref = cage.copy()
    rel = cage - ref
    out["subsidence_mm"] = -rel[2] * 1e3
    out["rotation_deg"] = float(np.degrees(rel[4] * sp.weak_side))
    return out


def main(specimen: str = DEFAULT) -> int:
    cfg = load_config()
    out = RESULTS / f"bsj_joint_sweep_{specimen}.csv"
    rows = []
    for mu in FRICTIONS:
        for pos, h in POSITIONS:
            opts = {"joint_friction": mu}
            if pos == "given":
                opts["joint_height_m"] = h
            else:
                opts["joint_position"] = pos
            s = run_sop("bsj", specimen=specimen, speedup=10.0, rig_options=opts)
            fx = coupling("bsj", cfg, joint_friction=mu,
                          joint_position=None if pos == "given" else pos, joint_height_m=h)
            d = direct(fx, specimen)
            rows.append({"joint_friction": mu, "joint_position": fx.joint_position,
                         "joint_height_mm": fx.joint_height_m * 1e3,
                         "rig_subsidence_mm": s["axial_subsidence_mm"],
                         "rig_rotation_deg": s["rotation_deg"],
                         "rig_max_fx_n": s["offaxis_max"]["fx_n"],
                         "rig_max_my_nm": s["offaxis_max"]["my_nm"],
                         "stiff_subsidence_mm": d["subsidence_mm"],
                         "stiff_rotation_deg": d["rotation_deg"]})
            print(rows[-1], file=sys.stderr, flush=True)
    write_rows(out, f".venv/bin/python benchmarks/bsj_joint_sweep.py {specimen} (CF-Issa, "
               "BSJ SOP at speed-up 10; stiff_* = same load path, rig axes held exactly; "
               "mm, deg, N, N.m)", rows)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
