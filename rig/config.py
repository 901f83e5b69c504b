"""Rig configuration: rig.toml (labelled units) validated into SI arrays.

`load_config(path=None, overrides=None)` reads the shipped rig.toml, merges a user
file and/or overrides ({section: {key: value}}) and validates every value; errors
are RigError (field, value, allowed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers.errors import read_shipped_toml, read_toml
from rig.axes import AXES, ROTATIONAL
from rig.errors import RigError

COORDINATES = ("cartesian", "grood_suntay")
#: Where the BSJ joint centre can be (rig/fixtures.py).
JOINT_POSITIONS = ("implant", "pushrod", "astm")


@dataclass(frozen=True)
class FixtureConfig:
    mass_kg: float
    com_m: tuple
    pushrod_length_m: float = 0.127
    joint_position: str = "implant"      # implant | pushrod | astm (rig/fixtures.py)
    implant_height_m: float = 0.010      # joint centre at the implant: the cage top
    joint_friction: float = 0.08
    ball_radius_m: float = 0.0127
    stick_angle_rad: float = 1e-4


@dataclass(frozen=True)
class RigConfig:
    tick_s: float
    wn_rad_s: float
    damping: float
    vmax: np.ndarray
    amax: np.ndarray
    encoder: np.ndarray
    travel: np.ndarray
    lc_offset: np.ndarray
    lc_noise: np.ndarray
    crosstalk: np.ndarray | None
    gravity_compensation: bool
    noise_seed: int
    fixtures: dict
    filter_hz: float
    filter_order: int
    record_rate_hz: float
    virtual_ligaments: bool
    virtual_ligament_stiffness: np.ndarray
    ilc: bool
    coordinates: str
    osc_window_s: float
    osc_growth: float
    osc_windows: int
    osc_threshold: float
    osc_sustained_windows: int
    raw: dict = field(default_factory=dict, compare=False)


def _num(t, sec, key, lo, hi):
    try:
        v = t[sec][key]
    except KeyError:
        raise RigError(f"{sec}.{key}", "missing", "a number", "rig config") from None
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or not (lo <= v <= hi):
        raise RigError(f"{sec}.{key}", v, f"a number in [{lo:g}, {hi:g}]", "rig config")
    return float(v)


def _vec(t, sec, key, lo, hi, n=6):
    v = t.get(sec, {}).get(key)
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        a = np.array([np.nan])
    if a.shape != (n,) or not np.isfinite(a).all() or (a < lo).any() or (a > hi).any():
        raise RigError(f"{sec}.{key}", v, f"{n} numbers in [{lo:g}, {hi:g}]", "rig config")
    return a


def _bool(t, sec, key):
    v = t.get(sec, {}).get(key)
    if not isinstance(v, bool):
        raise RigError(f"{sec}.{key}", v, "true | false", "rig config")
    return v


def _fixture(t, name) -> FixtureConfig:
    sec = f"fixture.{name}"
    d = t.get("fixture", {}).get(name)
    if not isinstance(d, dict):
        raise RigError(sec, d, "a table", "rig config")
    tt = {sec: d}
    com = _vec(tt, sec, "com_mm", -500.0, 500.0, 3) * 1e-3
    f = FixtureConfig(mass_kg=_num(tt, sec, "mass_kg", 0.0, 50.0), com_m=tuple(com))
    if name == "bsj":
        pos = d.get("joint_position", "implant")
        if pos not in JOINT_POSITIONS:
            raise RigError(f"{sec}.joint_position", pos, " | ".join(JOINT_POSITIONS), "rig config")
        f = FixtureConfig(f.mass_kg, f.com_m,
                          pushrod_length_m=_num(tt, sec, "pushrod_length_mm", 1.0, 1000.0) * 1e-3,
                          joint_position=pos,
                          implant_height_m=_num(tt, sec, "implant_height_mm", 1.0, 100.0) * 1e-3,
                          joint_friction=_num(tt, sec, "joint_friction", 0.0, 1.0),
                          ball_radius_m=_num(tt, sec, "ball_radius_mm", 0.1, 100.0) * 1e-3,
                          stick_angle_rad=_num(tt, sec, "stick_angle_rad", 1e-7, 1e-2))
    return f


def _merge(base: dict, extra: dict) -> None:
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = v


def load_config(path: str | Path | None = None, overrides: dict | None = None) -> RigConfig:
    t = read_shipped_toml("rig", "rig.toml")
    if path is not None:
        _merge(t, read_toml(path, RigError, "rig config"))
    if overrides:
        _merge(t, overrides)
    known = {"clock", "servo", "travel", "loadcell", "fixture", "acquisition", "switches", "guards"}
    for sec in t:
        if sec not in known:
            raise RigError("section", sec, " | ".join(sorted(known)), "rig config")
    rot = ROTATIONAL
    deg = math.pi / 180.0
    vmax = np.where(rot, _num(t, "servo", "max_velocity_deg_s", 1e-3, 1e4) * deg,
                    _num(t, "servo", "max_velocity_mm_s", 1e-3, 1e5) * 1e-3)
    amax = np.where(rot, _num(t, "servo", "max_acceleration_deg_s2", 1e-3, 1e6) * deg,
                    _num(t, "servo", "max_acceleration_mm_s2", 1e-3, 1e7) * 1e-3)
    enc = np.where(rot, _num(t, "servo", "encoder_resolution_mdeg", 1e-6, 1e3) * 1e-3 * deg,
                   _num(t, "servo", "encoder_resolution_um", 1e-6, 1e3) * 1e-6)
    travel = np.array([_num(t, "travel", f"{a}_{'deg' if r else 'mm'}", 0.0, 360.0 if r else 1000.0)
                       * (deg if r else 1e-3) for a, r in zip(AXES, rot)])
    xt = None
    if _bool(t, "loadcell", "crosstalk"):
        try:
            xt = np.array(t["loadcell"]["crosstalk_matrix"], dtype=float)
        except (KeyError, TypeError, ValueError):
            xt = np.zeros(1)
        if xt.shape != (6, 6) or not np.isfinite(xt).all():
            raise RigError("loadcell.crosstalk_matrix", xt.shape, "a finite 6x6 matrix", "rig config")
    coords = t.get("switches", {}).get("coordinates")
    if coords not in COORDINATES:
        raise RigError("switches.coordinates", coords, " | ".join(COORDINATES), "rig config")
    seed = t.get("loadcell", {}).get("noise_seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise RigError("loadcell.noise_seed", seed, "an integer >= 0", "rig config")
    return RigConfig(
        tick_s=_num(t, "clock", "tick_s", 1e-5, 1e-2),
        wn_rad_s=2 * math.pi * _num(t, "servo", "natural_frequency_hz", 0.1, 1000.0),
        damping=_num(t, "servo", "damping", 0.05, 5.0), vmax=vmax, amax=amax, encoder=enc,
        travel=travel, lc_offset=_vec(t, "loadcell", "offset", -1e3, 1e3),
        lc_noise=_vec(t, "loadcell", "noise_sd", 0.0, 100.0), crosstalk=xt,
        gravity_compensation=_bool(t, "loadcell", "gravity_compensation"), noise_seed=seed,
        fixtures={n: _fixture(t, n) for n in ("fc", "bsj")},
        filter_hz=_num(t, "acquisition", "filter_hz", 0.1, 1e4),
        filter_order=int(_num(t, "acquisition", "filter_order", 1, 8)),
        record_rate_hz=_num(t, "acquisition", "record_rate_hz", 0.1, 1e5),
        virtual_ligaments=_bool(t, "switches", "virtual_ligaments"),
        virtual_ligament_stiffness=_vec(t, "switches", "virtual_ligament_stiffness", 0.0, 1e9),
        ilc=_bool(t, "switches", "ilc"), coordinates=coords,
        osc_window_s=_num(t, "guards", "oscillation_window_s", 1e-3, 10.0),
        osc_growth=_num(t, "guards", "oscillation_growth", 1.0, 100.0),
        osc_windows=int(_num(t, "guards", "oscillation_windows", 1, 100)),
        osc_threshold=_num(t, "guards", "oscillation_threshold", 1e-6, 1.0),
        osc_sustained_windows=int(_num(t, "guards", "oscillation_sustained_windows", 1, 10000)),
        raw=t)
