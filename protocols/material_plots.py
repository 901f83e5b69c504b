"""Matplotlib figures of single-element material runs (edge units: MPa)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_single_element(results, labels, path: str | Path, styles=None, title: str = "") -> Path:
    """Stress (MPa, compression positive) vs strain of single-element runs, to a PNG;
    `styles`: one dict of matplotlib line properties per run (colour, line style)."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for res, lab, st in zip(results, labels, styles or [{}] * len(results)):
        ax.plot(res.strain, res.stress_pa / 1e6, label=lab, **st)
    if title:
        ax.set_title(title, fontsize=9)
    shear = all(r.path == "shear" for r in results)
    ax.set_xlabel("engineering shear strain gamma_xy (-)" if shear
                  else "compressive strain (-, logarithmic)")
    ax.set_ylabel("shear stress (MPa)" if shear else "compressive stress (MPa)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fit(res, name: str, path: str | Path) -> Path:
    """A single-element fit (solver.materials.fit.FitResult) over its data, to a PNG:
    data points, the fitted response, the data's elastic line and yield."""
    path = Path(path)
    f = res.features
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(res.strain, res.stress_data_pa / 1e6, "o", ms=3, mfc="none", color="0.4",
            label="data")
    ax.plot(res.strain, res.stress_fit_pa / 1e6, "-", color="C3", lw=1.8,
            label=f"fit: E {res.material.youngs_modulus_pa / 1e6:.4g} MPa, yield "
                  f"{res.material.hardening.yield_pa / 1e6:.4g} MPa, R^2 {res.r2:.4f}")
    if f is not None:
        e = [f.toe_strain, f.yield_strain * 1.3]
        ax.plot(e, [0.0, f.modulus_pa * (e[1] - f.toe_strain) / 1e6], "--", color="C0",
                label=f"data: elastic slope {f.modulus_pa / 1e6:.4g} MPa"
                      + (f" (toe {f.toe_strain:.3g} removed)" if f.toe_strain > 0 else ""))
        ax.axhline(f.yield_pa / 1e6, ls=":", color="C0",
                   label=f"data: yield {f.yield_pa / 1e6:.4g} MPa")
    ax.set_xlabel("compressive strain (-, logarithmic)")
    ax.set_ylabel("compressive stress (MPa)")
    ax.set_title(f"{name}: single-element uniaxial fit", fontsize=10)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
