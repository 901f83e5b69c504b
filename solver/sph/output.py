"""Output: histories and field snapshots to HDF5 (h5py), VTK .vtu for ParaView, and a
matplotlib cross-section plot like the study's figures.

Fields (SI, original particle order): position (m), velocity (m/s), density
(kg/m^3), plastic_strain (-), pressure (Pa, compression positive), von_mises (Pa),
material_id. The HDF5 file is flushed after every snapshot so a killed run leaves
a readable file; libver ('v110', 'latest') keeps it readable by HDF5 1.10 tools.
"""
from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

from solver.materials.layout import S_EBAR

from .errors import SPHInputError

FIELDS = ("position", "velocity", "density", "plastic_strain", "pressure", "von_mises",
          "material_id")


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
        for k, v in fields(sim).items():
            g.create_dataset(k, data=v, compression="gzip", compression_opts=4)
        self.f.flush()

    def close(self) -> None:
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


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


def write_vtu_fields(path: str | Path, f: dict[str, np.ndarray]) -> Path:
    """Particles at f["position"] (m) as VTK vertices, every other array of f as point data."""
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
    xml = ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
           'byte_order="LittleEndian" header_type="UInt32"><UnstructuredGrid>'
           f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">'
           f'<PointData>{point_data}</PointData>'
           f'<Points>{_vtk_array("position", f["position"])}</Points>'
           f'<Cells>{cells}</Cells></Piece></UnstructuredGrid></VTKFile>\n')
    path.write_text(xml)
    return path


#: Field names in words for figure labels.
FIELD_LABELS = {"von_mises": "von Mises equivalent stress", "pressure": "pressure",
                "plastic_strain": "equivalent plastic strain (-)", "density": "density (kg/m^3)"}


def _outline(ax, body, plane_y: float, xr, zr, color: str, label: str) -> None:
    """The body's outline in the section y = plane_y: the zero contour of its signed
    distance (solver/sph/shapes.py), so every shape (punch, cone, cage) draws the same way."""
    from .shapes import shape_sdf
    xs = np.linspace(*xr, 241)
    zs = np.linspace(*zr, 241)
    d = np.empty((zs.size, xs.size))
    rt = np.asarray(body.rotation).T
    for i, z in enumerate(zs):
        for j, xv in enumerate(xs):
            q = rt @ (np.array([xv, plane_y, z]) - body.position)
            d[i, j] = shape_sdf(body.shape, body.par, q[0], q[1], q[2])[0]
    if d.min() < 0.0 < d.max():
        cs = ax.contour(xs * 1e3, zs * 1e3, d, levels=[0.0], colors=color, linewidths=1.5)
        ax.plot([], [], color=color, lw=1.5, label=f"{label} outline")
        del cs


def plot_section(sim, field: str = "von_mises", path: str | Path = "section.png",
                 plane_y: float = 0.0, bodies=()) -> Path:
    """Cross-section y = plane_y (m) of a field, particles within half a spacing of it,
    drawn in mm with the field in MPa for stresses; body outlines optional."""
    if field not in FIELDS or field in ("position", "velocity"):
        raise SPHInputError("field", field, ", ".join(k for k in FIELDS if k not in ("position", "velocity")))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    f = fields(sim)
    x = f["position"]
    dx0 = float(sim.p.dx0.max())
    sel = np.abs(x[:, 1] - plane_y) < 0.5 * dx0
    vals = f[field][sel]
    label = FIELD_LABELS.get(field, field.replace("_", " "))
    if field in ("pressure", "von_mises"):
        vals = vals / 1e6
        label = f"{label} (MPa)"
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    sc = ax.scatter(x[sel, 0] * 1e3, x[sel, 2] * 1e3, c=vals, s=max(4.0, 400.0 * dx0 * 1e3 / np.sqrt(sel.sum() + 1)),
                    cmap="viridis", marker="s", label="particles in the section")
    fig.colorbar(sc, ax=ax, label=label)
    lo, hi = x[:, [0, 2]].min(axis=0), x[:, [0, 2]].max(axis=0)
    pad = 0.25 * float(max(hi - lo))
    for k, b in enumerate(bodies):
        _outline(ax, b, plane_y, (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad),
                 f"C{3 + k}", b.name)
    ax.set_xlim(lo[0] * 1e3 - pad * 1e3, hi[0] * 1e3 + pad * 1e3)
    ax.set_ylim(lo[1] * 1e3 - pad * 1e3, hi[1] * 1e3 + pad * 1e3)
    ax.set_xlabel("x, across the specimen (mm)")
    ax.set_ylabel("z, height (mm)")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{label}\nsection y = {plane_y * 1e3:.1f} mm at t = {sim.t * 1e3:.3f} ms",
                 fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
