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

Array layouts (kernel side): `fpar` indices F_*, `state` indices S_*, `cols` rows
(x, y, area, material 0|1) in m, m^2; `env[m, j]` the envelope stress (Pa) at true
strain j * fpar[F_DEPS].
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

from solver.materials import foam_pair
from solver.materials.base import Material
from solver.materials.errors import read_toml
from solver.materials.single_element import drive
from solver.fixtures import FixtureCoupling
from solver.specimen import KIND_WINKLER_BSJ, KIND_WINKLER_FC, CompiledSpecimen, SpecimenError

# fpar layout
F_H, F_M0, F_M1, F_KLAT, F_MU, F_PSIDE, F_EDGE, F_KT, F_REQ = 0, 1, 2, 3, 4, 5, 6, 7, 8
F_KP, F_MPCAP, F_DEPS, F_NENV, F_NCOL = 9, 10, 11, 12, 13
F_FIXTURE, F_PUSHROD, F_MUJ, F_RBALL, F_STICKJ = 14, 15, 16, 17, 18
NFPAR = 19
# state layout
S_POSE = 0          # committed cage pose (6)
S_SLIP = 6          # lateral slip x, y and torsion slip (3)
S_PSLIP = 9         # Pasternak plastic rotation about x, y (2)
S_PHI = 11          # ball-joint relative rotation of the cage about x, y (2)
S_JSLIP = 13        # ball-joint slipped rotation (2)
S_COL = 15          # per column: unloaded strain eps_u (ncol)

FIXTURE_FC, FIXTURE_BSJ = 0, 1
ENVELOPE_STRAIN = 1.2     # true strain the envelope table spans (beyond: last slope)
ENVELOPE_STEPS = 240


@njit(cache=True)
def envelope_stress(env, m, deps, n, eps):
    """Confined loading-envelope stress (Pa) of material m at true strain eps >= 0."""
    x = eps / deps
    j = int(x)
    if j >= n - 1:
        j = n - 2
    f = x - j
    return env[m, j] + f * (env[m, j + 1] - env[m, j])


@njit(cache=True)
def column_stress(eps, eps_u, M, env, m, deps, n):
    """(stress Pa compression positive, new unloaded strain) of one column at strain eps."""
    trial = M * (eps - eps_u)
    if trial <= 0.0:
        return 0.0, eps_u
    env_s = envelope_stress(env, m, deps, n, eps)
    if trial > env_s:
        return env_s, eps - env_s / M
    return trial, eps_u


@njit(cache=True)
def _capped(trial, cap):
    if trial > cap:
        return cap
    if trial < -cap:
        return -cap
    return trial


@njit(cache=True)
def foam_wrench(fpar, cols, env, state, cp, commit, w):
    """Wrench (N, N.m) of the foam on the cage at its bottom-face centre, for cage pose cp.

    Commits column crushing, Pasternak and friction slip into `state` when `commit`."""
    H = fpar[F_H]
    deps = fpar[F_DEPS]
    n = int(fpar[F_NENV])
    s = -cp[2]
    fz = 0.0
    mx = 0.0
    my = 0.0
    for i in range(int(fpar[F_NCOL])):
        x = cols[i, 0]
        y = cols[i, 1]
        m = int(cols[i, 3])
        d = s + x * cp[4] - y * cp[3]
        if d > 0.0:
            eps = math.log(H / (H - min(d, 0.99 * H)))
        else:
            eps = d / H
        sig, eu = column_stress(eps, state[S_COL + i], fpar[F_M0 + m], env, m, deps, n)
        if commit:
            state[S_COL + i] = eu
        f = sig * cols[i, 2]
        fz += f
        mx += y * f
        my -= x * f
    # Pasternak edge line loads: elastic-perfectly plastic rotational resistance
    kp = fpar[F_KP]
    mcap = fpar[F_MPCAP] * max(fz, 0.0)
    for a in range(2):
        rot = cp[3 + a]
        t = _capped(-kp * (rot - state[S_PSLIP + a]), mcap)
        if commit:
            state[S_PSLIP + a] = rot + t / kp
        if a == 0:
            mx += t
        else:
            my += t
    # lateral friction + passive side pressure of the embedded depth
    fn = max(fz, 0.0)
    klat = fpar[F_KLAT]
    tx = -klat * (cp[0] - state[S_SLIP])
    ty = -klat * (cp[1] - state[S_SLIP + 1])
    cap = fpar[F_MU] * fn + fpar[F_PSIDE] * max(s, 0.0) * fpar[F_EDGE]
    mag = math.sqrt(tx * tx + ty * ty)
    if mag > cap:
        sc = cap / mag
        tx *= sc
        ty *= sc
    kt = fpar[F_KT]
    tz = _capped(-kt * (cp[5] - state[S_SLIP + 2]), fpar[F_MU] * fn * fpar[F_REQ])
    if commit:
        state[S_SLIP] = cp[0] + tx / klat
        state[S_SLIP + 1] = cp[1] + ty / klat
        state[S_SLIP + 2] = cp[5] + tz / kt
        for k in range(6):
            state[S_POSE + k] = cp[k]
    w[0] = tx
    w[1] = ty
    w[2] = fz
    w[3] = mx
    w[4] = my
    w[5] = tz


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


class WinklerSpecimen(CompiledSpecimen):
    """The reduced two-density foam specimen with its FC or BSJ fixture coupling."""

    name = "winkler"

    def __init__(self, weak: Material, strong: Material, params: WinklerParams,
                 fixture: FixtureCoupling, family: str = ""):
        self.params, self.fixture, self.family = params, fixture, family
        self.materials = (weak, strong)
        cols = column_layout(params)
        envs = [confined_envelope(m) for m in (weak, strong)]
        env = np.vstack([e[0] for e in envs])
        fpar = self._fpar(weak, strong, params, fixture, cols, envs[0][1], env.shape[1])
        state = np.zeros(S_COL + cols.shape[0])
        kind = KIND_WINKLER_BSJ if fixture.kind == "bsj" else KIND_WINKLER_FC
        super().__init__(kind, fpar, cols, env, state)

    @staticmethod
    def _fpar(weak, strong, p, fx, cols, deps, nenv) -> np.ndarray:
        f = np.zeros(NFPAR)
        f[F_H] = p.foam_depth_m
        f[F_M0], f[F_M1] = weak.p_wave_modulus_pa, strong.p_wave_modulus_pa
        area = p.cage_across_m * p.cage_along_m
        g_mean = 0.5 * (weak.shear_modulus_pa + strong.shear_modulus_pa)
        y_mean = 0.5 * (confined_yield_pa(weak) + confined_yield_pa(strong))
        f[F_KLAT] = g_mean * area / p.shear_depth_m
        f[F_MU] = p.friction
        f[F_PSIDE] = p.side_pressure_ratio * y_mean
        f[F_EDGE] = max(p.cage_across_m, p.cage_along_m)
        # torsion: polar moment of the footprint over the shear depth; friction radius
        # of a uniformly pressed rectangle ~ sqrt(a^2 + b^2) / 3
        polar = area * (p.cage_across_m ** 2 + p.cage_along_m ** 2) / 12.0
        f[F_KT] = g_mean * polar / p.shear_depth_m
        f[F_REQ] = math.hypot(p.cage_across_m, p.cage_along_m) / 3.0
        f[F_KP] = max(g_mean * p.pasternak_depth_m * area, 1e-9)
        # edge shear strength = ratio x the mean pressure under the cage (friction-like,
        # pressure dependent): the moment cap per newton of axial load
        f[F_MPCAP] = p.pasternak_shear_yield_ratio * p.pasternak_depth_m
        f[F_DEPS], f[F_NENV], f[F_NCOL] = deps, nenv, cols.shape[0]
        f[F_FIXTURE], f[F_PUSHROD] = fx.code, fx.pushrod_length_m
        f[F_MUJ], f[F_RBALL], f[F_STICKJ] = fx.joint_friction, fx.ball_radius_m, fx.stick_angle_rad
        return f

    def cage_pose_of(self, arrays: np.ndarray) -> np.ndarray:
        return arrays[S_POSE:S_POSE + 6].copy()

    def fields_of(self, arrays: np.ndarray) -> dict:
        return {"column_unloaded_strain": arrays[S_COL:].copy(),
                "column_xy_m": self.cols[:, :2].copy(),
                "joint_tilt_rad": arrays[S_PHI:S_PHI + 2].copy()}

    @property
    def weak_side(self) -> int:
        """-1 when the 20 PCF half lies at x < 0, +1 at x > 0."""
        return self.params.weak_side

    def describe(self) -> dict:
        p = self.params
        d = {"name": self.name, "material_family": self.family,
             "weak_material": self.materials[0].name, "strong_material": self.materials[1].name,
             "fixture": self.fixture.kind, "pushrod_length_m": self.fixture.pushrod_length_m,
             "joint_friction": self.fixture.joint_friction,
             "ball_radius_m": self.fixture.ball_radius_m}
        d.update({k: getattr(p, k) for k in p.__dataclass_fields__})
        return d


def build(family: str = "CF-Issa", fixture: FixtureCoupling | None = None,
          params: WinklerParams | None = None,
          materials: tuple[Material, Material] | None = None) -> WinklerSpecimen:
    """A Winkler specimen of a foam family (or an explicit (20 PCF, 30 PCF) pair)."""
    weak, strong = materials if materials is not None else foam_pair(family)
    return WinklerSpecimen(weak, strong, params or load_params(), fixture or FixtureCoupling(),
                           family if materials is None else f"{weak.name}/{strong.name}")
