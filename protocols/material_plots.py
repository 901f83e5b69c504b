"""Matplotlib figures of single-element material runs (edge units: MPa)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_single_element(results, labels, path: str | Path) -> Path:
    """Stress (MPa, compression positive) vs strain of single-element runs, to a PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for res, lab in zip(results, labels):
        ax.plot(res.strain, res.stress_pa / 1e6, label=lab)
    shear = all(r.path == "shear" for r in results)
    ax.set_xlabel("engineering shear strain gamma_xy (-)" if shear
                  else "compressive strain (-, logarithmic)")
    ax.set_ylabel("shear stress (MPa)" if shear else "compressive stress (MPa)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
