"""Reduced foam specimen: Winkler columns of crushable foam under a rigid cage.

The cage (rigid) sits on a bed of `columns_across x columns_along` foam columns that
fill its footprint; each column is `foam_depth` tall and takes the material of the
foam half its centre lies in (interface plane x = 0; which half is 20 PCF is
`weak_side`). Column law, per column, path dependent:

- loading envelope: the material library's confined (uniaxial-strain) response,
  stress vs true strain (`single_element.drive(material, "confined", ...)`), so the
  CF-Issa / CF-Schulze presets drive it, densification included;
- unloading and reloading: elastic with the confined modulus M (P-wave modulus),
  sigma = M (eps - eps_u), where eps_u (the unloaded strain) only grows: crushed foam
  stays crushed; a column in tension carries nothing (the cage lifts off).

Column strain from the cage pose (small rotations about the cage's bottom-face
centre): compression d_i = s + x_i ry - y_i rx with s = -z, true strain
ln(H / (H - d_i)).

Couplings (independent columns over-rotate a cage on a weak/strong split once the
weak side yields):

- effective spreading width b: the edge columns' areas grow by a strip b wide
  (surrounding foam carrying load), bounded by the tube wall;
- Pasternak shear layer of depth t: for a rigid cage its interior shear cancels and
  it acts through its edge line loads G t dw/dn, which is a rotational stiffness
  k = G_mean t A about x and y, elastic-perfectly plastic with the moment cap
  tau_y t A, where the edge shear strength tau_y = ratio x the mean pressure under
  the cage (pressure-dependent, friction-like), so the cap is ratio x t x Fz.

Lateral translation and IE torsion of the cage: regularised Coulomb friction
(foam-implant mu = 0.15, stick stiffness from the shear of a foam layer) plus the
passive side pressure of the embedded depth. All parameters: solver/winkler.toml
(uncalibrated to SPH so far).

Packed layout (solver/codes.py, W_* and WS_*): the foam's parameter block holds the
scalars, the column rows (x, y, area, material 0|1; m, m^2) and the envelope tables
(Pa at true strain j * W_DEPS); its state block the slips and per-column unloaded
strains. The fixture coupling (FC weld or BSJ joint, solver/dispatch.py) is not
part of the foam.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

from solver.codes import (FOAM_WINKLER, NW_COL, NW_HEAD, STATUS_OK, W_DEPS, W_EDGE, W_ENV,
                          W_H, W_KLAT, W_KP, W_KT, W_M0, W_M1, W_MPCAP, W_MU, W_NCOL, W_NENV,
                          W_PSIDE, W_REQ, WS_COL, WS_PSLIP, WS_SLIP, W_COLS)
from solver.errors import SpecimenError
from solver.materials import foam_pair
from solver.materials.base import Material
from solver.materials.errors import read_toml
from solver.materials.single_element import drive

ENVELOPE_STRAIN = 1.2     # true strain the envelope table spans (beyond: last slope)
ENVELOPE_STEPS = 240


@njit(cache=True, _nrt=False)
def envelope_stress(par, oe, m, deps, n, eps):
    """Confined loading-envelope stress (Pa) of material m at true strain eps >= 0;
    the tables start at par[oe], n samples per material."""
    x = eps / deps
    j = int(x)
    if j >= n - 1:
        j = n - 2
    f = x - j
    k = oe + m * n + j
    return par[k] + f * (par[k + 1] - par[k])


@njit(cache=True, _nrt=False)
def column_stress(eps, eps_u, M, par, oe, m, deps, n):
    """(stress Pa compression positive, new unloaded strain) of one column at strain eps."""
    trial = M * (eps - eps_u)
    if trial <= 0.0:
        return 0.0, eps_u
    env_s = envelope_stress(par, oe, m, deps, n, eps)
    if trial > env_s:
        return env_s, eps - env_s / M
    return trial, eps_u


@njit(cache=True, _nrt=False)
def _capped(trial, cap):
    if trial > cap:
        return cap
    if trial < -cap:
        return -cap
    return trial


@njit(cache=True, _nrt=False)
def foam_winkler(par, po, state, so, cp, commit, w):
    """Wrench (N, N.m) of the foam on the cage at its bottom-face centre, for cage pose cp.

    The foam's blocks start at par[po] and state[so] (solver/codes.py, W_*, WS_*).
    Commits column crushing, Pasternak and friction slip when `commit`."""
    H = par[po + W_H]
    deps = par[po + W_DEPS]
    n = int(par[po + W_NENV])
    oc = po + int(par[po + W_COLS])
    oe = po + int(par[po + W_ENV])
    s = -cp[2]
    fz = 0.0
    mx = 0.0
    my = 0.0
    for i in range(int(par[po + W_NCOL])):
        r = oc + NW_COL * i
        x = par[r]
        y = par[r + 1]
        m = int(par[r + 3])
        d = s + x * cp[4] - y * cp[3]
        if d > 0.0:
            eps = math.log(H / (H - min(d, 0.99 * H)))
        else:
            eps = d / H
        sig, eu = column_stress(eps, state[so + WS_COL + i], par[po + W_M0 + m], par, oe, m,
                                deps, n)
        if commit:
            state[so + WS_COL + i] = eu
        f = sig * par[r + 2]
        fz += f
        mx += y * f
        my -= x * f
    # Pasternak edge line loads: elastic-perfectly plastic rotational resistance
    kp = par[po + W_KP]
    mcap = par[po + W_MPCAP] * max(fz, 0.0)
    for a in range(2):
        rot = cp[3 + a]
        t = _capped(-kp * (rot - state[so + WS_PSLIP + a]), mcap)
        if commit:
            state[so + WS_PSLIP + a] = rot + t / kp
        if a == 0:
            mx += t
        else:
            my += t
    # lateral friction + passive side pressure of the embedded depth
    fn = max(fz, 0.0)
    klat = par[po + W_KLAT]
    tx = -klat * (cp[0] - state[so + WS_SLIP])
    ty = -klat * (cp[1] - state[so + WS_SLIP + 1])
    cap = par[po + W_MU] * fn + par[po + W_PSIDE] * max(s, 0.0) * par[po + W_EDGE]
    mag = math.sqrt(tx * tx + ty * ty)
    if mag > cap:
        sc = cap / mag
        tx *= sc
        ty *= sc
    kt = par[po + W_KT]
    tz = _capped(-kt * (cp[5] - state[so + WS_SLIP + 2]), par[po + W_MU] * fn * par[po + W_REQ])
    if commit:
        state[so + WS_SLIP] = cp[0] + tx / klat
        state[so + WS_SLIP + 1] = cp[1] + ty / klat
        state[so + WS_SLIP + 2] = cp[5] + tz / kt
    w[0] = tx
    w[1] = ty
    w[2] = fz
    w[3] = mx
    w[4] = my
    w[5] = tz
    return STATUS_OK


# ---------------------------------------------------------------- parameters (host)

@dataclass(frozen=True)
class WinklerParams:
    """Winkler-bed parameters in SI (see winkler.toml for meaning and defaults)."""

    cage_across_m: float
    cage_along_m: float
    cage_offset_x_m: float
    foam_depth_m: float
    foam_width_m: float
    weak_side: int                 # -1: 20 PCF at x < 0, +1: at x > 0
    columns_across: int
    columns_along: int
    spreading_width_m: float
    pasternak_depth_m: float
    pasternak_shear_yield_ratio: float
    friction: float
    shear_depth_m: float
    side_pressure_ratio: float
    stick_slip_m: float


_SIDES = {"negative_x": -1, "positive_x": 1}
_MM = 1e-3


def _get(tables: dict, section: str, key: str, lo: float, hi: float, integer=False):
    try:
        v = tables[section][key]
    except KeyError:
        raise SpecimenError(f"{section}.{key}", "missing", "a number", "winkler") from None
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or v < lo or v > hi or (integer and int(v) != v):
        kind = "an integer" if integer else "a number"
        raise SpecimenError(f"{section}.{key}", v, f"{kind} in [{lo:g}, {hi:g}]", "winkler")
    return int(v) if integer else float(v)


def params_from_tables(t: dict) -> WinklerParams:
    """Validate the TOML tables of winkler.toml (labelled units) into SI parameters."""
    known = {"geometry", "grid", "coupling", "lateral"}
    for sec in t:
        if sec not in known:
            raise SpecimenError("section", sec, " | ".join(sorted(known)), "winkler")
    side = t.get("geometry", {}).get("weak_side")
    if side not in _SIDES:
        raise SpecimenError("geometry.weak_side", side, " | ".join(_SIDES), "winkler")
    width = _get(t, "geometry", "foam_width_mm", 1.0, 1000.0)
    across = _get(t, "geometry", "cage_across_interface_mm", 1.0, width)
    along = _get(t, "geometry", "cage_along_interface_mm", 1.0, width)
    p = WinklerParams(
        cage_across_m=across * _MM, cage_along_m=along * _MM,
        cage_offset_x_m=_get(t, "geometry", "cage_offset_x_mm", -across / 2, across / 2) * _MM,
        foam_depth_m=_get(t, "geometry", "foam_depth_mm", 1.0, 1000.0) * _MM,
        foam_width_m=width * _MM, weak_side=_SIDES[side],
        columns_across=_get(t, "grid", "columns_across", 2, 200, integer=True),
        columns_along=_get(t, "grid", "columns_along", 1, 200, integer=True),
        spreading_width_m=_get(t, "coupling", "spreading_width_mm", 0.0,
                               (width - max(across, along)) / 2) * _MM,
        pasternak_depth_m=_get(t, "coupling", "pasternak_depth_mm", 0.0, 1000.0) * _MM,
        pasternak_shear_yield_ratio=_get(t, "coupling", "pasternak_shear_yield_ratio", 0.0, 10.0),
        friction=_get(t, "lateral", "friction", 0.0, 2.0),
        shear_depth_m=_get(t, "lateral", "shear_depth_mm", 0.01, 1000.0) * _MM,
        side_pressure_ratio=_get(t, "lateral", "side_pressure_ratio", 0.0, 10.0),
        stick_slip_m=_get(t, "lateral", "stick_slip_m", 1e-9, 1e-2),
    )
    if p.columns_across % 2:
        raise SpecimenError("grid.columns_across", p.columns_across,
                            "an even number (columns must not straddle the interface)", "winkler")
    return p


def default_tables() -> dict:
    return tomllib.loads(resources.files("solver").joinpath("winkler.toml").read_text())


def load_params(path: str | Path | None = None, overrides: dict | None = None) -> WinklerParams:
    """Defaults from the shipped winkler.toml, updated by a user TOML and/or overrides
    ({section: {key: value}}), validated."""
    tables = default_tables()
    extra = []
    if path is not None:
        extra.append(read_toml(path, "winkler toml", SpecimenError))
    if overrides:
        extra.append(overrides)
    for e in extra:
        for sec, vals in e.items():
            if not isinstance(vals, dict):
                raise SpecimenError("section", sec, "a TOML table", "winkler")
            tables.setdefault(sec, {}).update(vals)
    return params_from_tables(tables)


_ENVELOPES: dict[int, tuple[Material, np.ndarray, float]] = {}


def confined_envelope(material: Material) -> tuple[np.ndarray, float]:
    """Envelope stress (Pa) on a uniform true-strain grid and its step, from the library.

    Cached per material object (materials hold arrays and are not hashable)."""
    hit = _ENVELOPES.get(id(material))
    if hit is not None and hit[0] is material:
        return hit[1], hit[2]
    res = drive(material, "confined", ENVELOPE_STRAIN, ENVELOPE_STEPS)
    grid = np.linspace(0.0, ENVELOPE_STRAIN, ENVELOPE_STEPS + 1)
    env = np.interp(grid, res.strain, res.stress_pa)
    _ENVELOPES[id(material)] = (material, env, float(grid[1]))
    return env, float(grid[1])


def confined_yield_pa(material: Material) -> float:
    """Confined stress where the envelope leaves the elastic line (Pa)."""
    env, deps = confined_envelope(material)
    eps = np.arange(env.size) * deps
    elastic = material.p_wave_modulus_pa * eps
    i = int(np.argmax(env < 0.999 * elastic))
    return float(env[i])


def column_layout(p: WinklerParams) -> np.ndarray:
    """Rows (x, y, area, material) of the columns: material 0 = 20 PCF, 1 = 30 PCF."""
    nx, ny = p.columns_across, p.columns_along
    dx, dy = p.cage_across_m / nx, p.cage_along_m / ny
    b = p.spreading_width_m
    rows = []
    for i in range(nx):
        x, wx = _edge_strip((i + 0.5) * dx - p.cage_across_m / 2, dx, b, i, nx)
        for j in range(ny):
            y, wy = _edge_strip((j + 0.5) * dy - p.cage_along_m / 2, dy, b, j, ny)
            # the material is the half the column's cage cell lies in
            weak = ((i + 0.5) * dx - p.cage_across_m / 2 + p.cage_offset_x_m < 0.0) == (p.weak_side < 0)
            rows.append((x + p.cage_offset_x_m, y, wx * wy, 0.0 if weak else 1.0))
    return np.array(rows)


def _edge_strip(c: float, d: float, b: float, i: int, n: int) -> tuple[float, float]:
    """Centroid and width of column i of n (centre c, width d) with the spreading strip b
    added on the outer side of the two edge columns."""
    if n == 1:
        return c, d + 2 * b
    if i == 0:
        return (c * d + (c - d / 2 - b / 2) * b) / (d + b), d + b
    if i == n - 1:
        return (c * d + (c + d / 2 + b / 2) * b) / (d + b), d + b
    return c, d


class WinklerFoam:
    """The reduced two-density foam bed (a foam model of the seam, solver/codes.py);
    its fixture coupling is added by `solver.specimen.Specimen`."""

    name = "winkler"
    kind = FOAM_WINKLER

    def __init__(self, weak: Material, strong: Material, params: WinklerParams,
                 family: str = ""):
        self.params, self.family = params, family
        self.materials = (weak, strong)
        self.cols = column_layout(params)
        envs = [confined_envelope(m) for m in (weak, strong)]
        self.env = np.vstack([e[0] for e in envs])
        self._par = self._pack(weak, strong, params, self.cols, envs[0][1], self.env)

    @staticmethod
    def _pack(weak, strong, p, cols, deps, env) -> np.ndarray:
        f = np.zeros(NW_HEAD)
        f[W_H] = p.foam_depth_m
        f[W_M0], f[W_M1] = weak.p_wave_modulus_pa, strong.p_wave_modulus_pa
        area = p.cage_across_m * p.cage_along_m
        g_mean = 0.5 * (weak.shear_modulus_pa + strong.shear_modulus_pa)
        y_mean = 0.5 * (confined_yield_pa(weak) + confined_yield_pa(strong))
        f[W_KLAT] = g_mean * area / p.shear_depth_m
        f[W_MU] = p.friction
        f[W_PSIDE] = p.side_pressure_ratio * y_mean
        f[W_EDGE] = max(p.cage_across_m, p.cage_along_m)
        # torsion: polar moment of the footprint over the shear depth; friction radius
        # of a uniformly pressed rectangle ~ sqrt(a^2 + b^2) / 3
        polar = area * (p.cage_across_m ** 2 + p.cage_along_m ** 2) / 12.0
        f[W_KT] = g_mean * polar / p.shear_depth_m
        f[W_REQ] = math.hypot(p.cage_across_m, p.cage_along_m) / 3.0
        f[W_KP] = max(g_mean * p.pasternak_depth_m * area, 1e-9)
        # edge shear strength = ratio x the mean pressure under the cage (friction-like,
        # pressure dependent): the moment cap per newton of axial load
        f[W_MPCAP] = p.pasternak_shear_yield_ratio * p.pasternak_depth_m
        f[W_DEPS], f[W_NENV], f[W_NCOL] = deps, env.shape[1], cols.shape[0]
        f[W_COLS] = NW_HEAD
        f[W_ENV] = NW_HEAD + NW_COL * cols.shape[0]
        return np.concatenate([f, cols.ravel(), env.ravel()])

    def parameters(self) -> np.ndarray:
        return self._par

    def initial_state(self) -> np.ndarray:
        return np.zeros(WS_COL + self.cols.shape[0])

    def fields_of(self, block: np.ndarray) -> dict:
        return {"column_unloaded_strain": block[WS_COL:].copy(),
                "column_xy_m": self.cols[:, :2].copy()}

    @property
    def weak_side(self) -> int:
        """-1 when the 20 PCF half lies at x < 0, +1 at x > 0."""
        return self.params.weak_side

    def describe(self) -> dict:
        p = self.params
        d = {"name": self.name, "material_family": self.family,
             "weak_material": self.materials[0].name, "strong_material": self.materials[1].name}
        d.update({k: getattr(p, k) for k in p.__dataclass_fields__})
        return d


def build_foam(family: str = "CF-Issa", params: WinklerParams | None = None,
               materials: tuple[Material, Material] | None = None) -> WinklerFoam:
    """The Winkler foam bed of a foam family (or an explicit (20 PCF, 30 PCF) pair)."""
    weak, strong = materials if materials is not None else foam_pair(family)
    return WinklerFoam(weak, strong, params or load_params(),
                       family if materials is None else f"{weak.name}/{strong.name}")
