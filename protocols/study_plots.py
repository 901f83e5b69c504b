"""The sensitivity study's tornado figure (matplotlib Agg): per factor, the cage's
axial subsidence and tilt at the ramp's peak with that factor at the low and at the
high end of its range (others at the baseline), largest swing on top."""
from __future__ import annotations

from .study import StudyResult, oat_effects

PANELS = (("subsidence_peak", "axial subsidence at {kn} kN (mm)"),
          ("tilt_peak", "tilt into the 20 PCF half at {kn} kN (deg)"))


def tornado(result: StudyResult, path: str) -> bool:
    """Write the figure to `path` (PNG); False (nothing written) without OAT effects."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kn = f"{result.spec.max_force_n / 1e3:g}"
    effects = {k: oat_effects(result, k) for k, _ in PANELS}
    if not any(effects.values()):
        return False
    n = max(len(e) for e in effects.values())
    handles, labels = [], []
    fig, axes = plt.subplots(1, 2, figsize=(14, 2.2 + 0.45 * n), sharey=False)
    for ax, (key, xlabel) in zip(axes, PANELS):
        eff = effects[key]
        if not eff:
            ax.set_visible(False)
            continue
        base = eff[0]["base"]
        for i, e in enumerate(reversed(eff)):
            ax.barh(i, e["lo"] - base, left=base, color="tab:blue", height=0.6,
                    label="low end of the range" if i == 0 else None)
            ax.barh(i, e["hi"] - base, left=base, color="tab:orange", height=0.6, alpha=0.85,
                    label="high end of the range (or the other level)" if i == 0 else None)
            # a run the solver or the rig stopped short of the peak: its value is where
            # it stopped, hatched so it is not read as the peak's
            for end in ("lo", "hi"):
                if e.get(f"{end}_stopped"):
                    ax.barh(i, e[end] - base, left=base, height=0.6, fill=False,
                            hatch="///", edgecolor="k", lw=0.0,
                            label="stopped before the peak (value where it stopped)"
                            if not any(h == "stopped before the peak (value where it "
                                       "stopped)" for h in ax.get_legend_handles_labels()[1])
                            else None)
        ax.set_yticks(range(len(eff)))
        ax.set_yticklabels([f"{e['label']}: {e['lo_label']} / {e['hi_label']}"
                            for e in reversed(eff)], fontsize=8)
        ax.axvline(base, color="k", lw=1.0, label="baseline (the shipped defaults)")
        ax.set_xlabel(xlabel.format(kn=kn) + f"; baseline {base:.3g}")
        ax.grid(axis="x", alpha=0.3)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    s = result.spec
    what = {"ramp": "the SPH cage ramp", "fc": "the rig-driven FC procedure on SPH",
            "bsj": "the rig-driven BSJ procedure on SPH"}[s.procedure]
    held = {"ramp": "all cage DOF free", "fc": "cage on the platen, zero moments",
            "bsj": "cage on the ball joint"}[s.procedure]
    fig.suptitle(f"One-at-a-time sensitivity of {what} ({s.family}, "
                 f"{s.resolution} particles per edge, {held})")
    # one legend for both panels, below them (each panel's own was cut off at the
    # figure's right edge)
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=9,
               frameon=False)
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True
