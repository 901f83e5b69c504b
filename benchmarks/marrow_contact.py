"""Marrow inside the punch's outline: a contact that lets marrow in, or the section's projection?

    PYTHONPATH=. python benchmarks/marrow_contact.py RUN.json [...] [--out NAME.json]
        [--plot]

RUN.json: a run record of benchmarks/marrow_study.py (marrow_runs_<tag>/...), which keeps
the particles' positions and materials at 0, 6 and 10 mm and the indenter's position.
For the deepest snapshot it reports, by material, how deep the particles sit in the
indenter: the signed distance phi of each centre to the indenter's surface over the
contact radius r (half the spacing; phi / r < 1 touches, < 0 is a centre inside the
indenter), and for the cross-section figure (solver/sph/output.py plot_depth_sections:
the particles of the lattice layer that started nearest y = 0, drawn at their x and z)
how many of the layer's particles are drawn inside the outline of the indenter's
section at that layer's y, and how far they have moved out of it in y.

The contact's penalty spring (solver/sph/contact.py) is f_k M dx with M the particle's
own P-wave modulus, so a marrow particle's is ~100 x softer than a bone particle's:
the report gives each material's spring (N/m) and the force (N) that pushes a particle's
centre to the surface (penetration r).

--plot draws each run's section figure of the material (0 bone, 1 marrow) at 0, 6 and
10 mm from the record (solver/sph/output.py plot_depth_sections, particles that left the
section hollow): benchmarks/results/marrow_section_<run>.png.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from benchmarks.results_csv import print_json
from solver.materials.layout import P_G, P_K
from solver.sph.bodies import flat_punch, sharp_punch
from solver.sph.geometry import indentation_prism
from solver.sph.numerics import Numerics
from solver.sph.shapes import shape_sdf

OUT = Path(__file__).parent / "results"
BONE = "SB-CF-187"
NAMES = {0: "bone", 1: "marrow"}


def check(rec: dict) -> dict:
    snaps = rec["snapshots"]
    first, last = snaps[0], snaps[-1]
    x = np.asarray(last["position_m"])
    mat = np.asarray(last["material_id"])
    y0 = np.asarray(first["position_m"])[:, 1]
    body = (flat_punch if rec["tip"] == "flat" else sharp_punch)(
        np.asarray(last["body_position_m"], dtype=float))
    r = 0.5 * last["spacing_m"]

    def phi(points):
        return np.array([shape_sdf(body.shape, body.par, *(p - body.position))[0] for p in points])

    ph = phi(x)
    model = indentation_prism(rec["resolution"], BONE, rec["marrow_fraction"], rec["seed"])
    kf = Numerics.from_defaults().contact_stiffness_factor
    out = {"tip": rec["tip"], "marrow_fraction": rec["marrow_fraction"],
           "resolution": rec["resolution"], "seed": rec["seed"],
           "depth_mm": last["depth_m"] * 1e3, "contact_radius_mm": r * 1e3, "materials": {}}
    for m in np.unique(mat):
        sel = mat == m
        par = model.table.par[int(m)]
        k = kf * (par[P_K] + 4.0 / 3.0 * par[P_G]) * last["spacing_m"]
        out["materials"][NAMES.get(int(m), str(m))] = {
            "particles": int(sel.sum()), "touching": int((ph[sel] < r).sum()),
            "centre_inside": int((ph[sel] < 0.0).sum()),
            "min_phi_over_r": float(ph[sel].min() / r),
            "penalty_spring_n_per_m": float(k), "force_to_the_surface_n": float(k * r)}
    # the figure's layer, drawn at (x, z): inside the outline of the section at its y?
    layer = y0[np.argmin(np.abs(y0))]
    lay = np.abs(y0 - layer) < 0.25 * last["spacing_m"]
    flat_pts = x[lay].copy()
    flat_pts[:, 1] = layer                          # where the figure draws them
    drawn_in = phi(flat_pts) < 0.0
    really_in = ph[lay] < 0.0
    moved = np.abs(x[lay, 1] - layer)[drawn_in]
    out["section"] = {
        "layer_y_mm": float(layer * 1e3), "layer_particles": int(lay.sum()),
        "drawn_inside_outline": {NAMES.get(int(m), str(m)): int((drawn_in & (mat[lay] == m)).sum())
                                 for m in np.unique(mat)},
        "of_them_centre_really_inside": int((drawn_in & really_in).sum()),
        "their_y_shift_from_the_layer_mm": (moved * 1e3).round(3).tolist()}
    return out


def plot(rec: dict, path: Path) -> Path:
    from solver.sph.output import DepthSnapshot, plot_depth_sections
    make = flat_punch if rec["tip"] == "flat" else sharp_punch
    snaps = [DepthSnapshot(sn["depth_m"], sn["time_s"], 0,
                           {"position": np.asarray(sn["position_m"]),
                            "material_id": np.asarray(sn["material_id"], dtype=float)},
                           sn["spacing_m"], make(np.asarray(sn["body_position_m"], dtype=float)))
             for sn in rec["snapshots"]]
    return plot_depth_sections(snaps, path, fields_shown=("material_id",),
                               title=f"{rec['tip']} tip, {100 * (1 - rec['marrow_fraction']):.0f} % "
                                     f"bone, seed {rec['seed']}, {rec['resolution']} per 10 mm "
                                     f"(material: 0 bone, 1 marrow)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", default=None, help="file name under benchmarks/results/")
    ap.add_argument("--plot", action="store_true")
    a = ap.parse_args(argv)
    res = {"command": "benchmarks/marrow_contact.py " + " ".join(argv or sys.argv[1:]),
           "runs": [check(json.loads(p.read_text())) for p in a.runs]}
    if a.plot:
        for p in a.runs:
            plot(json.loads(p.read_text()), OUT / f"marrow_section_{p.stem}.png")
    print_json(res, OUT / a.out if a.out else None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
