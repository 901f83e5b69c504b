"""`run`/`compare` with `--specimen sph`: its options, progress line and field output.

- options: `--resolution N` (particles per cube edge), `--edge-mm 22.4|25.4` and
  `--momentum-form mass|volume|consistent` (the SPH pair force: between the two foams'
  unequal particle masses, or the energy-consistent form), refused with any other specimen (they would be silently ignored);
- progress on stderr while the rig runs: SPH step, axial force of the last re-solve,
  percent of the peak force and time left (protocols/progress.py);
- when the run's stop document comes and it was recorded (`--out FILE.h5`): the SPH
  field snapshots (solver/sph/specimen.py: after the pre-load, every 1 kN, at the
  peak and at the end) go into FILE.h5 under /sph_fields/<k> (position m, density
  kg/m^3, plastic_strain 1; attributes label, force_n, cage_pose), each one also as
  FILE-sph-<k>-<label>.vtu, and a cross-section through the foam interface at the
  end (x-z plane through the cage centre, plastic strain) as FILE-sph-section.png.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from protocols.progress import Progress
from protocols.recording import HDF5Recorder
from rig.errors import RigError


def add_arguments(p) -> None:
    p.add_argument("--resolution", type=int, default=None,
                   help="SPH particles per cube edge (--specimen sph; default 12)")
    p.add_argument("--edge-mm", type=float, default=None,
                   help="SPH foam cube edge in mm: 22.4 (tested, default) or 25.4 (study's FE)")
    p.add_argument("--momentum-form", default=None, metavar="mass|volume|consistent",
                   help="SPH pair force: mass or volume (between particles of unequal "
                        "mass) or consistent (energy-consistent; --specimen sph; default mass)")


#: (option key of the sph builder, its flag)
FLAGS = (("resolution", "--resolution"), ("edge_mm", "--edge-mm"),
         ("momentum_form", "--momentum-form"))


def specimen_options(args) -> dict:
    given = {k: getattr(args, k) for k, _ in FLAGS if getattr(args, k) is not None}
    if given and args.specimen != "sph":
        key, flag = next((k, f) for k, f in FLAGS if k in given)
        raise RigError(flag, given[key], "only with --specimen sph")
    return given


class SphRunHooks:
    """engine_hook for run_sop: progress on stderr and the fields into the run's files."""

    def __init__(self, peak_n: float, quiet: bool = False):
        self.peak_n = float(peak_n)
        self.quiet = quiet
        self.written: list[Path] = []

    def __call__(self, engine) -> None:
        self.engine = engine
        setup = engine.rig.setup.upper()
        self.bar = Progress(self.peak_n, "N", f"{setup} SPH", quiet=self.quiet)
        self.top = 0.0

        def on_resolve(foam, rec):
            self.top = max(self.top, float(rec.wrench[2]))
            self.bar.update(self.top, note=f"step {foam.sph_steps}, {len(foam.records)} re-solves, "
                                           f"Fz {rec.wrench[2]:.0f} N")

        self.foam = engine.rig.watch_specimen_resolves(on_resolve)
        engine.subscribe(self._on_doc)

    def _on_doc(self, name: str, doc: dict) -> None:
        if name == "snapshot" and self.foam.snapshots:
            self.foam.snapshots[-1].label = doc["label"]
        elif name == "stop":
            self.bar.close()
            path = next((s.path for s in self.engine.subscribers if isinstance(s, HDF5Recorder)),
                        None)
            if path is not None:
                self.written = write_fields(self.foam, Path(path))


def write_fields(foam, path: Path) -> list[Path]:
    """The foam's field snapshots into the closed run file `path`, VTK files and the
    cross-section figure beside it; returns the files written."""
    import h5py

    from solver.sph.output import write_vtu_fields
    out = [path]
    with h5py.File(path, "a", libver=("v110", "latest")) as f:
        g = f.require_group("sph_fields")
        g.attrs["units"] = "position m, density kg/m^3, plastic_strain 1 (equivalent plastic strain)"
        g.attrs["particles"] = foam.particles
        for k, snap in enumerate(foam.snapshots):
            s = g.create_group(f"{k:03d}")
            s.attrs["label"] = snap.label
            s.attrs["force_n"] = snap.force_n
            s.attrs["cage_pose"] = np.asarray(snap.cage_pose)
            s.attrs["cage_pose_units"] = "m, m, m, rad, rad, rad (bottom-face centre)"
            for name, arr in snap.fields.items():
                s.create_dataset(name, data=arr, compression="gzip")
            tag = re.sub(r"[^A-Za-z0-9]+", "_", snap.label).strip("_")
            out.append(write_vtu_fields(path.with_name(f"{path.stem}-sph-{k:03d}-{tag}.vtu"),
                                        snap.fields))
    if foam.snapshots:
        out.append(section_figure(foam, path.with_name(f"{path.stem}-sph-section.png")))
    return out


def section_figure(foam, path: Path) -> Path:
    """Cross-section through the cage centre (the x-z plane: the foam interface x = 0
    runs down its middle) of the peak snapshot (else the last): equivalent plastic
    strain and density, the cage outline and the interface, like the study's FE and
    CT sections."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from solver.sph.specimen import CAGE_SIZE_M
    snap = next((s for s in foam.snapshots if s.label == "peak"), foam.snapshots[-1])
    x = snap.fields["position"]
    dx = float(foam.model.dx)
    # the lattice layer nearest y = 0: at 0 for an odd resolution, dx/2 for an even one
    y0 = 0.0 if foam.options.resolution % 2 else 0.5 * dx
    sel = np.abs(x[:, 1] - y0) < 0.5 * dx
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    a, _, h = CAGE_SIZE_M
    p = snap.cage_pose
    c, s_ = np.cos(p[4]), np.sin(p[4])
    # cage outline in the x-z plane: bottom-face centre at (x, z), tilted by ry
    corners = np.array([[-a / 2, 0], [a / 2, 0], [a / 2, h], [-a / 2, h], [-a / 2, 0]])
    ox = p[0] + corners[:, 0] * c + corners[:, 1] * s_
    oz = p[2] - corners[:, 0] * s_ + corners[:, 1] * c
    for ax, (name, label, cmap) in zip(axes, (("plastic_strain", "equivalent plastic strain (1)", "magma"),
                                              ("density", "density (kg/m^3)", "viridis"))):
        sc = ax.scatter(x[sel, 0] * 1e3, x[sel, 2] * 1e3, c=snap.fields[name][sel], cmap=cmap,
                        marker="s", s=max(6.0, (260.0 / foam.options.resolution) ** 2))
        fig.colorbar(sc, ax=ax, label=label)
        ax.plot(ox * 1e3, oz * 1e3, "k-", lw=2, label="cage")
        ax.axvline(0.0, color="w" if name == "plastic_strain" else "k", ls="--", lw=1,
                   label="20/30 PCF interface")
        ax.set_xlabel("x (mm), 20 PCF at " + ("x < 0" if foam.weak_side < 0 else "x > 0"))
        ax.set_aspect("equal")
        ax.legend(loc="lower right", fontsize=8)
    axes[0].set_ylabel("z (mm), foam top at 0")
    fig.suptitle(f"SPH section y = {y0 * 1e3:.2f} mm at '{snap.label}' (Fz {snap.force_n:.0f} N, "
                 f"{foam.options.resolution} per edge)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
