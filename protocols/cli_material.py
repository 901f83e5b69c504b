"""`vivo-bench material ...`: list, show, drive, check, fit and demo.

Edge units: stresses in MPa, strains dimensionless; JSON keys carry the unit."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from protocols.outcomes import EXIT_CODES_HELP
from protocols.outputs import check_file, prepare

from solver.materials.single_element import PATHS


def register(sub) -> None:
    p = sub.add_parser("material", help="the material library")
    msub = p.add_subparsers(dest="material_command", required=True)

    q = msub.add_parser("list", help="preset names")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_list)

    q = msub.add_parser("show", help="all parameters of a material")
    q.add_argument("name", help="preset name, FILE.toml or FILE.toml:NAME")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_show)

    q = msub.add_parser("drive", help="single-element run along a named strain path")
    q.add_argument("name", help="preset name, FILE.toml or FILE.toml:NAME")
    q.add_argument("--path", choices=PATHS, default="uniaxial",
                   help="strain path (default: uniaxial)")
    q.add_argument("--strain", type=float, default=0.5,
                   help="final compressive strain (shear: engineering gamma), -, default 0.5")
    q.add_argument("--steps", type=int, default=200, help="strain increments (default: 200)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.add_argument("--plot", metavar="FILE.png", help="stress-strain figure (default: none)")
    q.add_argument("--overwrite", action="store_true", help="replace an existing --plot file")
    q.set_defaults(func=_drive)

    q = msub.add_parser("check", help="single-element uniaxial run vs the input curve")
    q.add_argument("name", help="preset name, FILE.toml or FILE.toml:NAME")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=_check)

    q = msub.add_parser("fit", help="fit E and hardening to a uniaxial CSV (strain, stress_mpa)",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog=FIT_EPILOG + "\n" + EXIT_CODES_HELP)
    q.add_argument("csv", help="uniaxial compression test: columns strain (true, -) and "
                               "stress_mpa, compression positive; a first row (0, 0) is fine")
    q.add_argument("--like", default="CF-Issa-20",
                   help="crushable foam whose k, nu, nu_p and density are kept "
                        "(default: CF-Issa-20)")
    q.add_argument("--name", help="name of the fitted material (default: the CSV's stem)")
    q.add_argument("--out", metavar="NAME.toml", help="write the fitted material (default: none)")
    q.add_argument("--plot", metavar="FILE.png", help="figure of the fit over the data")
    q.add_argument("--overwrite", action="store_true", help="replace existing --out/--plot files")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=_fit)

    q = msub.add_parser("demo", help="uniaxial and confined curves of the PU-foam presets")
    q.add_argument("--plot", metavar="FILE.png", default="out/materials.png",
                   help="figure (default: out/materials.png)")
    q.add_argument("--overwrite", action="store_true", help="replace an existing --plot file")
    q.set_defaults(func=_demo)


FIT_EPILOG = """The fit: E from the steepest straight stretch before the knee (a seating toe is
removed by moving the strain origin to where that line crosses zero stress), the
yield where the line meets the plateau, then a bounded least-squares fit of E and
the hardening knots in which the elastic points count as much as the plateau's.
The table prints the data's E and yield next to the fitted material's.

examples:
  vivo-bench material fit test.csv --out my-foam.toml --plot fit.png
  vivo-bench run fc --weak-material my-foam.toml
"""


_FIGURES = (".png", ".pdf", ".svg")


def _emit(args, data: dict, text: str) -> None:
    print(json.dumps(data) if args.json else text)


def _list(args) -> int:
    from solver.materials import preset, preset_names
    names = preset_names()
    text = "\n".join(f"{n:14s} {type(preset(n)).__name__:17s} {preset(n).source}" for n in names)
    _emit(args, names, text)
    return 0


def _show(args) -> int:
    from solver.materials import resolve
    d = resolve(args.name).describe()
    text = "\n".join(f"{k:24s} {v}" for k, v in d.items() if k != "hardening")
    _emit(args, d, text)
    return 0


def _drive(args) -> int:
    from solver.materials import resolve
    from solver.materials.single_element import drive
    mat = resolve(args.name)
    plot = check_file("--plot", args.plot, args.overwrite, suffixes=_FIGURES) if args.plot else None
    res = drive(mat, args.path, args.strain, args.steps)
    data = {"material": mat.name, "path": args.path, "strain": res.strain.tolist(),
            "stress_mpa": (res.stress_pa / 1e6).tolist(),
            "plastic_strain": res.plastic_strain.tolist(),
            "first_yield_mpa": None if res.first_yield_pa is None else res.first_yield_pa / 1e6}
    if plot:
        from protocols.material_plots import plot_single_element
        plot_single_element([res], [mat.name], prepare(plot))
    fy = "none" if res.first_yield_pa is None else f"{res.first_yield_pa / 1e6:.4g} MPa"
    _emit(args, data, f"{mat.name} {args.path} to strain {args.strain:g}: first yield {fy}, "
                      f"final stress {res.stress_pa[-1] / 1e6:.4g} MPa, "
                      f"final plastic strain {res.plastic_strain[-1]:.4g}")
    return 0


def _check(args) -> int:
    from solver.materials import resolve
    from solver.materials.fit import check
    mat = resolve(args.name)
    r2, rmse, *_ = check(mat)
    _emit(args, {"material": mat.name, "r2": r2, "rmse_mpa": rmse / 1e6},
          f"{mat.name}: R^2 = {r2:.8f}, RMSE = {rmse / 1e6:.3g} MPa")
    return 0


def _fit(args) -> int:
    from dataclasses import replace

    from solver.materials import CrushableFoam, MaterialError, resolve
    from solver.materials.fit import fit_csv
    from solver.materials.library import foam_to_toml
    like = resolve(args.like)
    if not isinstance(like, CrushableFoam):
        raise MaterialError("--like", args.like, "a crushable-foam material")
    out = check_file("--out", args.out, args.overwrite, suffixes=(".toml",)) if args.out else None
    plot = check_file("--plot", args.plot, args.overwrite, suffixes=_FIGURES) if args.plot else None
    res = fit_csv(args.csv, like)
    name = args.name or Path(args.csv).stem
    mat = replace(res.material, name=name, source=f"single-element fit of {args.csv}")
    f = res.features
    if out:
        prepare(out).write_text(foam_to_toml(mat))
    if plot:
        from protocols.material_plots import plot_fit
        plot_fit(res, name, prepare(plot))
    data = {"material": name, "e_mpa": mat.youngs_modulus_pa / 1e6,
            "yield_mpa": mat.hardening.yield_pa / 1e6, "data_e_mpa": f.modulus_pa / 1e6,
            "data_yield_mpa": f.yield_pa / 1e6, "toe_strain": f.toe_strain,
            "noise_mpa": f.noise_pa / 1e6, "r2": res.r2, "rmse_mpa": res.rmse_pa / 1e6,
            "out": None if out is None else str(out), "plot": None if plot is None else str(plot)}
    text = "\n".join([
        f"{name}: single-element fit of {args.csv} (R^2 = {res.r2:.6f}, "
        f"RMSE = {res.rmse_pa / 1e6:.3g} MPa, scatter about the elastic line "
        f"{f.noise_pa / 1e6:.3g} MPa)",
        f"{'':22s}{'data':>12s}{'fit':>12s}",
        f"{'E (MPa)':22s}{f.modulus_pa / 1e6:12.4g}{mat.youngs_modulus_pa / 1e6:12.4g}",
        f"{'yield (MPa)':22s}{f.yield_pa / 1e6:12.4g}{mat.hardening.yield_pa / 1e6:12.4g}",
        f"toe: {f.toe_strain:.4g} strain removed from the start of the curve"
        if f.toe_strain > 0 else "toe: none",
    ] + ([f"written to {out}"] if out else []) + ([f"plot written to {plot}"] if plot else []))
    _emit(args, data, text)
    return 0


def _demo(args) -> int:
    from solver.materials import preset
    from solver.materials.single_element import drive
    from protocols.material_plots import plot_single_element
    plot = check_file("--plot", args.plot, args.overwrite, suffixes=_FIGURES)
    names = ["CF-Issa-20", "CF-Issa-30", "CF-Schulze-20", "CF-Schulze-30"]
    runs, labels, styles = [], [], []
    for k, n in enumerate(names):
        for path, line in (("uniaxial", "-"), ("confined", "--")):
            runs.append(drive(preset(n), path, 0.6, 300))
            labels.append(f"{n} {path}")
            styles.append({"color": f"C{k}", "linestyle": line})
    plot_single_element(runs, labels, prepare(plot), styles=styles,
                        title="PU-foam presets: uniaxial stress (solid) and confined, "
                              "uniaxial strain (dashed)")
    for lab, r in zip(labels, runs):
        print(f"{lab:26s} first yield {r.first_yield_pa / 1e6:6.2f} MPa, "
              f"stress at strain 0.6 {r.stress_pa[-1] / 1e6:7.2f} MPa")
    print(f"plot written to {plot}")
    return 0
