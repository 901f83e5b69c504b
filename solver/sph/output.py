"""Output: histories and field snapshots to HDF5 (h5py), VTK .vtu for ParaView, and a
matplotlib cross-section plot like the study's figures.

Fields (SI, original particle order): position (m), velocity (m/s), density
(kg/m^3), plastic_strain (-), pressure (Pa, compression positive), von_mises (Pa),
material_id. The HDF5 file is flushed after every snapshot so a killed run leaves
a readable file; libver ('v110', 'latest') keeps it readable by HDF5 1.10 tools.
"""
from __future__ import annotations

import base64
import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from solver.materials.layout import S_EBAR

from .errors import SPHInputError
from .shapes import shape_sdf

FIELDS = ("position", "velocity", "density", "plastic_strain", "pressure", "von_mises",
          "material_id")
#: The unit of each field, written next to it (HDF5 attribute "units", VTK comment).
FIELD_UNITS = {"position": "m", "velocity": "m/s", "density": "kg/m^3", "plastic_strain": "-",
               "pressure": "Pa", "von_mises": "Pa", "material_id": "-"}


def fields(sim) -> dict[str, np.ndarray]:
    """The snapshot fields of a Simulation, in original particle order."""
    p = sim.p
    s = p.in_original_order("sig")
    pressure = -(s[:, 0] + s[:, 1] + s[:, 2]) / 3.0
    dev = s[:, :3] + pressure[:, None]
    mises = np.sqrt(1.5 * (np.sum(dev ** 2, axis=1) + 2.0 * np.sum(s[:, 3:] ** 2, axis=1)))
    return {"position": p.in_original_order("x"), "velocity": p.in_original_order("v"),
            "density": p.in_original_order("rho"),
            "plastic_strain": p.in_original_order("state")[:, S_EBAR],
            "pressure": pressure, "von_mises": mises, "material_id": p.in_original_order("mat")}


@dataclass
class DepthSnapshot:
    """The fields (SI, original particle order) when the indenter first reached
    `depth_m` (m), at solver time `time_s` (s) and step `step`; the indenter's pose
    then (`body`, a copy) so a figure can draw its outline."""

    depth_m: float
    time_s: float
    step: int
    fields: dict
    spacing_m: float
    body: object = None

    @classmethod
    def of(cls, sim, depth_m: float, body=None) -> "DepthSnapshot":
        return cls(float(depth_m), float(sim.t), int(sim.steps), fields(sim),
                   float(sim.p.dx0.max()), _frozen_body(body))

    @property
    def tag(self) -> str:
        """'06mm': the depth in whole mm (fractions as 0p5), for file and group names."""
        mm = self.depth_m * 1e3
        return f"{mm:02.0f}mm" if abs(mm - round(mm)) < 1e-6 else f"{mm:05.2f}mm".replace(".", "p")


def _frozen_body(body):
    """A copy of a rigid body at its present pose, for drawing (its path is dropped:
    it may close over a live clock)."""
    if body is None:
        return None
    b = copy.copy(body)
    b.position, b.rotation, b.path, b.load = (body.position.copy(), body.rotation.copy(),
                                              None, None)
    return b


class H5Writer:
    """One HDF5 file per run: /meta attributes, /history/<name> (extendable), and
    /snapshots/<k> groups of fields with attributes time_s and step."""

    def __init__(self, path: str | Path, meta: dict | None = None):
        import h5py
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = h5py.File(self.path, "w", libver=("v110", "latest"))
        for k, v in (meta or {}).items():
            self.f.attrs[k] = v
        self.hist = self.f.create_group("history")
        self.snaps = self.f.create_group("snapshots")

    def history(self, arrays: dict[str, np.ndarray]) -> None:
        """Write (replace) the history datasets."""
        for k, v in arrays.items():
            if k in self.hist:
                del self.hist[k]
            self.hist.create_dataset(k, data=np.asarray(v))
        self.f.flush()

    def snapshot(self, sim) -> None:
        g = self.snaps.create_group(f"{len(self.snaps):05d}")
        g.attrs["time_s"] = sim.t
        g.attrs["step"] = sim.steps
        _field_datasets(g, fields(sim))
        self.f.flush()

    def depth_snapshots(self, snaps) -> None:
        """/depth_snapshots/<NN>mm: the fields at each DepthSnapshot, with its depth (m
        and mm), solver time (s) and step as attributes."""
        top = self.f.require_group("depth_snapshots")
        top.attrs["about"] = "fields when the indenter first reached each depth"
        for sn in snaps:
            g = top.create_group(sn.tag)
            g.attrs["depth_m"] = sn.depth_m
            g.attrs["depth_mm"] = sn.depth_m * 1e3
            g.attrs["time_s"] = sn.time_s
            g.attrs["step"] = sn.step
            _field_datasets(g, sn.fields)
        self.f.flush()

    def close(self) -> None:
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _field_datasets(group, f: dict) -> None:
    for k, v in f.items():
        d = group.create_dataset(k, data=v, compression="gzip", compression_opts=4)
        d.attrs["units"] = FIELD_UNITS.get(k, "-")


def _vtk_array(name: str, data: np.ndarray) -> str:
    """A binary (base64, UInt32 length header) VTK DataArray element."""
    data = np.ascontiguousarray(data)
    kind = "Int64" if data.dtype.kind == "i" else "Float64"
    data = data.astype(np.int64 if kind == "Int64" else np.float64)
    ncomp = 1 if data.ndim == 1 else data.shape[1]
    raw = data.tobytes()
    payload = base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode("ascii")
    return (f'<DataArray type="{kind}" Name="{name}" NumberOfComponents="{ncomp}" '
            f'format="binary">{payload}</DataArray>')


def write_vtu(path: str | Path, sim) -> Path:
    """Particles as VTK vertices in an UnstructuredGrid (.vtu) with all FIELDS."""
    return write_vtu_fields(path, fields(sim))


def write_vtu_fields(path: str | Path, f: dict[str, np.ndarray],
                     field_data: dict[str, float] | None = None) -> Path:
    """Particles at f["position"] (m) as VTK vertices, every other array of f as point
    data; `field_data` (name with its unit -> number) as the grid's FieldData. A
    comment after the XML declaration gives each array's unit (FIELD_UNITS)."""
    path = Path(path)
    if path.suffix != ".vtu":
        raise SPHInputError("vtk path", str(path), "a file name ending in .vtu")
    path.parent.mkdir(parents=True, exist_ok=True)
    n = f["position"].shape[0]
    point_data = "".join(_vtk_array(k, v) for k, v in f.items() if k != "position")
    types = np.ones(n, dtype=np.uint8).tobytes()  # VTK_VERTEX; VTK wants UInt8 here
    types_xml = ('<DataArray type="UInt8" Name="types" format="binary">'
                 + base64.b64encode(np.uint32(len(types)).tobytes() + types).decode("ascii")
                 + "</DataArray>")
    cells = (_vtk_array("connectivity", np.arange(n)) + _vtk_array("offsets", np.arange(1, n + 1))
             + types_xml)
    units = ", ".join(f"{k} {FIELD_UNITS.get(k, '-')}" for k in f)
    grid_data = "".join(
        f'<DataArray type="Float64" Name="{k}" NumberOfTuples="1" format="ascii">{float(v)!r}'
        f'</DataArray>' for k, v in (field_data or {}).items())
    xml = ('<?xml version="1.0"?>\n'
           f'<!-- vivo-bench SPH particles; units: {units} -->\n'
           '<VTKFile type="UnstructuredGrid" version="1.0" '
           'byte_order="LittleEndian" header_type="UInt32"><UnstructuredGrid>'
           + (f'<FieldData>{grid_data}</FieldData>' if grid_data else '') +
           f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">'
           f'<PointData>{point_data}</PointData>'
           f'<Points>{_vtk_array("position", f["position"])}</Points>'
           f'<Cells>{cells}</Cells></Piece></UnstructuredGrid></VTKFile>\n')
    path.write_text(xml)
    return path


#: File names of the depth snapshots in a --vtk folder (tag: DepthSnapshot.tag).
DEPTH_VTU = "indent_depth_{tag}.vtu"
DEPTH_PVD = "indent_depths.pvd"


def write_depth_vtus(folder: str | Path, snaps) -> list[Path]:
    """One .vtu per DepthSnapshot (FieldData depth_m, depth_mm, time_s) and a ParaView
    collection (.pvd) whose "timestep" is the depth in mm, so its slider walks the depths."""
    folder = Path(folder)
    paths = [write_vtu_fields(folder / DEPTH_VTU.format(tag=sn.tag), sn.fields,
                              {"depth_m": sn.depth_m, "depth_mm": sn.depth_m * 1e3,
                               "time_s": sn.time_s})
             for sn in snaps]
    rows = "".join(f'<DataSet timestep="{sn.depth_m * 1e3:g}" part="0" file="{p.name}"/>'
                   for sn, p in zip(snaps, paths))
    (folder / DEPTH_PVD).write_text(
        '<?xml version="1.0"?>\n<!-- timestep: indentation depth (mm) -->\n'
        f'<VTKFile type="Collection" version="0.1"><Collection>{rows}</Collection></VTKFile>\n')
    return paths


#: Field names in words for figure labels.
FIELD_LABELS = {"von_mises": "von Mises equivalent stress", "pressure": "pressure",
                "plastic_strain": "equivalent plastic strain (-)", "density": "density (kg/m^3)"}


@njit(cache=True)
def _sdf_grid(kind, par, rt, pos, xs, zs, plane_y):
    """Signed distance (m) of a body's shape over the grid xs x zs (m) of the plane y =
    plane_y, the body at `pos` with world-to-body rotation `rt`."""
    d = np.empty((zs.size, xs.size))
    for i in range(zs.size):
        for j in range(xs.size):
            wx, wy, wz = xs[j] - pos[0], plane_y - pos[1], zs[i] - pos[2]
            q0 = rt[0, 0] * wx + rt[0, 1] * wy + rt[0, 2] * wz
            q1 = rt[1, 0] * wx + rt[1, 1] * wy + rt[1, 2] * wz
            q2 = rt[2, 0] * wx + rt[2, 1] * wy + rt[2, 2] * wz
            d[i, j] = shape_sdf(kind, par, q0, q1, q2)[0]
    return d


def _outline(ax, body, plane_y: float, xr, zr, color: str, label: str) -> None:
    """The body's outline in the section y = plane_y: the zero contour of its signed
    distance (solver/sph/shapes.py), so every shape (punch, cone, cage) draws the same way."""
    xs = np.linspace(*xr, 241)
    zs = np.linspace(*zr, 241)
    rt = np.ascontiguousarray(np.asarray(body.rotation, dtype=float).T)
    d = _sdf_grid(body.shape, body.par, rt, np.asarray(body.position, dtype=float), xs, zs,
                  float(plane_y))
    if d.min() < 0.0 < d.max():
        cs = ax.contour(xs * 1e3, zs * 1e3, d, levels=[0.0], colors=color, linewidths=1.5)
        ax.plot([], [], color=color, lw=1.5, label=f"{label} outline")
        del cs


def _section(ax, f: dict, spacing: float, field: str, plane_y: float, bodies=(),
             norm=None, box=None, sel=None, size=None):
    """Scatter the particles within half a spacing of y = plane_y (m) on ax, in mm, the
    field in MPa for stresses; outlines of `bodies`; the view is `box` ((x lo, z lo),
    (x hi, z hi), m) padded by a quarter, by default the particles'; `sel` (a mask)
    names the particles to draw in place of those near the plane, `size` their marker
    size (points^2; by default from their count). Returns (mappable, label)."""
    x = f["position"]
    if sel is None:
        sel = np.abs(x[:, 1] - plane_y) < 0.5 * spacing
    vals = f[field][sel]
    label = FIELD_LABELS.get(field, field.replace("_", " "))
    if field in ("pressure", "von_mises"):
        vals = vals / 1e6
        label = f"{label} (MPa)"
    sc = ax.scatter(x[sel, 0] * 1e3, x[sel, 2] * 1e3, c=vals,
                    s=marker_size(spacing, int(sel.sum())) if size is None else size,
                    cmap="viridis", marker="s", label="particles in the section", norm=norm)
    lo, hi = box if box is not None else (x[:, [0, 2]].min(axis=0), x[:, [0, 2]].max(axis=0))
    pad = 0.25 * float(max(hi - lo))
    for k, b in enumerate(bodies):
        _outline(ax, b, plane_y, (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad),
                 f"C{3 + k}", b.name)
    ax.set_xlim(lo[0] * 1e3 - pad * 1e3, hi[0] * 1e3 + pad * 1e3)
    ax.set_ylim(lo[1] * 1e3 - pad * 1e3, hi[1] * 1e3 + pad * 1e3)
    ax.set_xlabel("x, across the specimen (mm)")
    ax.set_ylabel("z, height (mm)")
    ax.set_aspect("equal")
    return sc, label


def marker_size(spacing: float, count: int) -> float:
    """Scatter marker size (points^2) of `count` particles of `spacing` (m) in a panel."""
    return max(4.0, 400.0 * spacing * 1e3 / np.sqrt(count + 1))


def left_the_section(y_now: np.ndarray, layer_y: float, spacing: float) -> np.ndarray:
    """Which of a layer's particles (current y, m) have left the section plane y = layer_y
    by more than half a spacing (m): drawn at their x and z they would sit where the
    section's outlines say nothing about them (a soft particle squeezed round the punch
    out of the plane shows inside the punch's outline)."""
    return np.abs(np.asarray(y_now) - layer_y) >= 0.5 * spacing


def _check_field(field: str) -> None:
    if field not in FIELDS or field in ("position", "velocity"):
        raise SPHInputError("field", field, ", ".join(k for k in FIELDS if k not in ("position", "velocity")))


def plot_section(sim, field: str = "von_mises", path: str | Path = "section.png",
                 plane_y: float = 0.0, bodies=()) -> Path:
    """Cross-section y = plane_y (m) of a field, particles within half a spacing of it,
    drawn in mm with the field in MPa for stresses; body outlines optional."""
    _check_field(field)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    sc, label = _section(ax, fields(sim), float(sim.p.dx0.max()), field, plane_y, bodies)
    fig.colorbar(sc, ax=ax, label=label)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{label}\nsection y = {plane_y * 1e3:.1f} mm at t = {sim.t * 1e3:.3f} ms",
                 fontsize=10)
    return _save(fig, path)


def plot_depth_sections(snaps, path: str | Path, fields_shown=("density", "plastic_strain"),
                        plane_y: float = 0.0, title: str = "") -> Path:
    """The study's cross-section figure: one row per field, one panel per DepthSnapshot,
    each row on one colour scale with its unit. The section is the lattice layer that
    started nearest y = plane_y (m), the same particles in every panel (with an even
    number of particles across, no layer lies on y = 0 itself). Those of them that have
    moved half a spacing or more out of the plane (left_the_section) are drawn hollow and
    grey: the outline is the indenter's section at the layer, and a particle beside the
    indenter, out of the plane, would otherwise look as if it sat inside it."""
    for fld in fields_shown:
        _check_field(fld)
    if not snaps:
        raise SPHInputError("snapshots", "none", "at least one depth snapshot")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize
    rows, cols = len(fields_shown), len(snaps)
    xz = np.concatenate([sn.fields["position"][:, [0, 2]] for sn in snaps])
    box = (xz.min(axis=0), xz.max(axis=0))             # one view for every panel
    y0 = snaps[0].fields["position"][:, 1]
    layer = y0[np.argmin(np.abs(y0 - plane_y))]
    sel = np.abs(y0 - layer) < 0.25 * snaps[0].spacing_m
    # a fixed layout: matplotlib's constrained layout cost most of this figure's time
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 1.2, 4.6 * rows), squeeze=False)
    fig.subplots_adjust(left=0.08, right=0.86, bottom=0.06, top=0.93, wspace=0.3, hspace=0.25)
    for i, fld in enumerate(fields_shown):
        allv = np.concatenate([sn.fields[fld] for sn in snaps])
        norm = Normalize(float(allv.min()), float(allv.max()) if allv.max() > allv.min()
                         else float(allv.min()) + 1.0)
        for j, sn in enumerate(snaps):
            ax = axes[i, j]
            size = marker_size(sn.spacing_m, int(sel.sum()))
            gone = sel & left_the_section(sn.fields["position"][:, 1], float(layer),
                                          sn.spacing_m)
            sc, label = _section(ax, sn.fields, sn.spacing_m, fld, float(layer),
                                 [sn.body] if sn.body is not None else (), norm, box,
                                 sel & ~gone, size)
            if gone.any():
                xg = sn.fields["position"][gone]
                ax.scatter(xg[:, 0] * 1e3, xg[:, 2] * 1e3, s=size, marker="s",
                           facecolors="none", edgecolors="0.5", linewidths=0.8,
                           label="moved out of the section (>= half a spacing in y)")
            ax.set_title(f"{sn.depth_m * 1e3:g} mm indentation", fontsize=10)
            if j:
                ax.set_ylabel("")
            if i == 0 and (j == cols - 1 and sn.body is not None or gone.any()):
                ax.legend(loc="upper right", fontsize=7)
        top = axes[i, -1].get_position()
        cax = fig.add_axes([0.89, top.y0, 0.018, top.height])
        fig.colorbar(sc, cax=cax, label=label)
    fig.suptitle(f"{title + ': ' if title else ''}the particles of the layer that started at "
                 f"y = {layer * 1e3:.2f} mm", fontsize=11)
    return _save(fig, path)


def _save(fig, path) -> Path:
    import matplotlib.pyplot as plt
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
