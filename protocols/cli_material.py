"""`vivo-bench material ...`: list, show, drive, check, fit and demo.

Edge units: stresses in MPa, strains dimensionless; JSON keys carry the unit."""
from __future__ import annotations

import json
from pathlib import Path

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
    q.add_argument("name")
    q.add_argument("--path", choices=PATHS, default="uniaxial")
    q.add_argument("--strain", type=float, default=0.5,
                   help="final compressive strain (shear: engineering gamma), default 0.5")
    q.add_argument("--steps", type=int, default=200)
    q.add_argument("--json", action="store_true")
    q.add_argument("--plot", metavar="FILE.png")
    q.set_defaults(func=_drive)

    q = msub.add_parser("check", help="single-element uniaxial run vs the input curve")
    q.add_argument("name")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_check)

    q = msub.add_parser("fit", help="fit E and hardening to a uniaxial CSV (strain, stress_mpa)")
    q.add_argument("csv")
    q.add_argument("--like", default="CF-Issa-20",
                   help="crushable-foam material whose k, nu, nu_p, density are kept")
    q.add_argument("--name", help="name of the fitted material (default: CSV stem)")
    q.add_argument("--out", metavar="NAME.toml")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_fit)

    q = msub.add_parser("demo", help="uniaxial and confined curves of the PU-foam presets")
    q.add_argument("--plot", metavar="FILE.png", default="out/materials.png")
    q.set_defaults(func=_demo)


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
    res = drive(mat, args.path, args.strain, args.steps)
    data = {"material": mat.name, "path": args.path, "strain": res.strain.tolist(),
            "stress_mpa": (res.stress_pa / 1e6).tolist(),
            "plastic_strain": res.plastic_strain.tolist(),
            "first_yield_mpa": None if res.first_yield_pa is None else res.first_yield_pa / 1e6}
    if args.plot:
        from protocols.material_plots import plot_single_element
        plot_single_element([res], [mat.name], args.plot)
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
    from solver.materials import CrushableFoam, MaterialError, resolve
    from solver.materials.fit import fit_csv
    from solver.materials.library import foam_to_toml
    like = resolve(args.like)
    if not isinstance(like, CrushableFoam):
        raise MaterialError("--like", args.like, "a crushable-foam material")
    res = fit_csv(args.csv, like)
    name = args.name or Path(args.csv).stem
    from dataclasses import replace
    mat = replace(res.material, name=name, source=f"single-element fit of {args.csv}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(foam_to_toml(mat))
    _emit(args, {"material": name, "e_mpa": mat.youngs_modulus_pa / 1e6, "r2": res.r2,
                 "rmse_mpa": res.rmse_pa / 1e6, "out": args.out},
          f"{name}: E = {mat.youngs_modulus_pa / 1e6:.4g} MPa, R^2 = {res.r2:.6f}, "
          f"RMSE = {res.rmse_pa / 1e6:.3g} MPa" + (f", written to {args.out}" if args.out else ""))
    return 0


def _demo(args) -> int:
    from solver.materials import preset
    from solver.materials.single_element import drive
    from protocols.material_plots import plot_single_element
    names = ["CF-Issa-20", "CF-Issa-30", "CF-Schulze-20", "CF-Schulze-30"]
    runs, labels = [], []
    for n in names:
        for path in ("uniaxial", "confined"):
            runs.append(drive(preset(n), path, 0.6, 300))
            labels.append(f"{n} {path}")
    plot_single_element(runs, labels, args.plot)
    for lab, r in zip(labels, runs):
        print(f"{lab:26s} first yield {r.first_yield_pa / 1e6:6.2f} MPa, "
              f"stress at strain 0.6 {r.stress_pa[-1] / 1e6:7.2f} MPa")
    print(f"plot written to {args.plot}")
    return 0
