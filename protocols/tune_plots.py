"""Figures of the tuning tools (matplotlib, Agg): the Bode plot of a loop and the heat
map of a sweep over two gains."""
from __future__ import annotations

import math

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def bode(loop, margins, path: str, title: str) -> None:
    """Open-loop magnitude (dB) and phase (deg) against frequency (Hz) up to Nyquist,
    crossovers and margins marked."""
    plt = _plt()
    nyq_hz = 0.5 / loop.dt
    f = np.geomspace(0.01, nyq_hz * 0.999, 2000)
    L = loop.frequency_response(2 * math.pi * f)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.semilogx(f, 20 * np.log10(np.abs(L)), label="open loop L")
    ax1.axhline(0.0, color="k", lw=0.6)
    ax2.semilogx(f, np.degrees(np.unwrap(np.angle(L))), label="open loop L")
    ax2.axhline(-180.0, color="k", lw=0.6)
    if math.isfinite(margins.wgc_hz):
        ax1.axvline(margins.wgc_hz, color="C1", ls="--",
                    label=f"gain crossover {margins.wgc_hz:.2f} Hz, PM {margins.pm_deg:.1f} deg")
        ax2.axvline(margins.wgc_hz, color="C1", ls="--")
    if math.isfinite(margins.wpc_hz):
        ax1.axvline(margins.wpc_hz, color="C2", ls=":",
                    label=f"phase crossover {margins.wpc_hz:.2f} Hz, GM {margins.gm_db:.1f} dB")
        ax2.axvline(margins.wpc_hz, color="C2", ls=":")
    ax1.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax1.set_title(title, fontsize=9)
    ax1.legend(fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def heatmap(x, y, z, feasible, best, xlabel: str, ylabel: str, zlabel: str, path: str,
            title: str) -> None:
    """z over the (x, y) grid (log axes when the values span a decade), points that
    fail a criterion marked x, the best point starred. One swept gain: a line plot."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    y = None if y is None else np.asarray(y, dtype=float)
    ok = np.asarray(feasible, dtype=bool)
    if y is None or len(np.unique(y)) < 2:
        order = np.argsort(x)
        ax.plot(x[order], z[order], "o-", label=zlabel)
        ax.plot(x[~ok], z[~ok], "rx", label="fails a criterion")
        if best is not None:
            ax.plot([best[0]], [best[2]], "k*", ms=14, label="best")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(zlabel)
    else:
        xs, ys = np.unique(x), np.unique(y)
        grid = np.full((len(ys), len(xs)), np.nan)
        for xi, yi, zi in zip(x, y, z):
            grid[np.searchsorted(ys, yi), np.searchsorted(xs, xi)] = zi
        mesh = ax.pcolormesh(xs, ys, np.log10(np.where(grid > 0, grid, np.nan)), shading="nearest")
        fig.colorbar(mesh, ax=ax, label=f"log10 {zlabel}")
        ax.plot(x[~ok], y[~ok], "wx", label="fails a criterion")
        if best is not None:
            ax.plot([best[0]], [best[1]], "r*", ms=16, label="best")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if xs.max() > 10 * xs.min() > 0:
            ax.set_xscale("log")
        if ys.max() > 10 * ys.min() > 0:
            ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
