"""Gain sets as data: TOML files validated on load (shipped: pre_calibrated_gains.toml).

A gain set holds one PID per control mode and axis (see the shipped
pre_calibrated.toml for the keys and their units). In arrays the gains are
`table[mode, axis, G_*]` with mode 0 = displacement, 1 = force and the rig's axis
order AP, ML, SI, AA, FE, IE (rig/axes.py names them; this module only needs the
order). Errors name the field, the value and the allowed range (GainError).

A user file may set only some axes (or leave out a whole mode): `load(path)` takes
every axis the file leaves out from the shipped set. An axis the file does set is read
as before (its required gains given, the optional ones at their documented defaults),
so a complete file reads exactly as it always did.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.errors import ConfigError, read_shipped_toml, read_toml

AXIS_ORDER = ("AP", "ML", "SI", "AA", "FE", "IE")
MODE_ORDER = ("displacement", "force")

G_KP, G_KI, G_KD, G_TF, G_B, G_FF, G_OUT, G_RATE, G_KAW = range(9)
NGAIN = 9
_REQUIRED = ("kp", "ki", "kd", "output_limit", "rate_limit")
_DEFAULTS = {"tf_s": 0.002, "b": 1.0, "kaw": 20.0}
_FIELDS = {"kp": G_KP, "ki": G_KI, "kd": G_KD, "tf_s": G_TF, "b": G_B, "ff": G_FF,
           "output_limit": G_OUT, "rate_limit": G_RATE, "kaw": G_KAW}
SHIPPED = "pre_calibrated"
SHIPPED_FILE = "pre_calibrated_gains.toml"


class GainError(ConfigError):
    """A gain set the controllers refuse (NaN, negative, unknown key, missing table)."""


@dataclass
class GainSet:
    name: str
    table: np.ndarray          # (2, 6, NGAIN) float64
    source: str = ""

    def to_dict(self) -> dict:
        """Nested {mode: {axis: {key: value}}} (the TOML layout)."""
        out = {"name": self.name}
        for m, mode in enumerate(MODE_ORDER):
            out[mode] = {ax: {k: float(self.table[m, a, i]) for k, i in _FIELDS.items()}
                         for a, ax in enumerate(AXIS_ORDER)}
        return out

    def with_gain(self, mode: str, axis: str, key: str, value: float) -> "GainSet":
        """A copy with one gain changed, validated like a file entry."""
        t = self.table.copy()
        m, a = _mode_axis(mode, axis)
        if key not in _FIELDS:
            raise GainError("gain", key, " | ".join(_FIELDS))
        t[m, a, _FIELDS[key]] = _check(f"{mode}.{axis}.{key}", key, value)
        return GainSet(self.name + " (edited)", t, self.source)


def _mode_axis(mode: str, axis: str) -> tuple[int, int]:
    if mode not in MODE_ORDER:
        raise GainError("mode", mode, " | ".join(MODE_ORDER))
    if axis not in AXIS_ORDER:
        raise GainError("axis", axis, " | ".join(AXIS_ORDER))
    return MODE_ORDER.index(mode), AXIS_ORDER.index(axis)


def _check(where: str, key: str, value) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if not math.isfinite(v) or v < 0.0:
        raise GainError(where, value, "a finite number >= 0")
    if key == "b" and v > 1.0:
        raise GainError(where, value, "0 <= b <= 1")
    if key in ("tf_s",) and v <= 0.0:
        raise GainError(where, value, "a finite number > 0")
    return v


def from_dict(data: dict, name: str = "", source: str = "", base: GainSet | None = None) -> GainSet:
    """Validate {name, force: {axis: {...}}, displacement: {...}} into a GainSet.

    With `base`, a mode or axis the data leave out is taken from `base`; without it
    every mode and axis must be given. A given axis needs its required gains."""
    unknown = sorted(set(data) - {"name", *MODE_ORDER})
    if unknown:
        raise GainError("section", unknown[0], "name | " + " | ".join(MODE_ORDER))
    t = np.zeros((2, 6, NGAIN))
    for m, mode in enumerate(MODE_ORDER):
        sec = data.get(mode, {} if base is not None else None)
        if not isinstance(sec, dict):
            raise GainError(mode, sec, "a table with one sub-table per axis")
        bad = sorted(set(sec) - set(AXIS_ORDER))
        if bad:
            raise GainError(f"{mode}.axis", bad[0], " | ".join(AXIS_ORDER))
        for a, ax in enumerate(AXIS_ORDER):
            g = sec.get(ax, {} if base is not None else None)
            if not isinstance(g, dict):
                raise GainError(f"{mode}.{ax}", g, "a table of gains")
            extra = sorted(set(g) - set(_FIELDS))
            if extra:
                raise GainError(f"{mode}.{ax}.{extra[0]}", g[extra[0]], " | ".join(_FIELDS))
            if base is not None and ax not in sec:
                t[m, a] = base.table[m, a]
                continue
            defaults = dict(_DEFAULTS, ff=1.0 if mode == "displacement" else 0.0)
            for key, idx in _FIELDS.items():
                if key not in g and key in _REQUIRED:
                    raise GainError(f"{mode}.{ax}.{key}", "missing", "a finite number >= 0")
                t[m, a, idx] = _check(f"{mode}.{ax}.{key}", key, g.get(key, defaults.get(key)))
            if t[m, a, G_OUT] <= 0.0 or t[m, a, G_RATE] <= 0.0:
                raise GainError(f"{mode}.{ax}.output_limit/rate_limit", 0.0, "> 0")
    return GainSet(str(data.get("name", name)), t, source)


def load(path: str | Path | None = None) -> GainSet:
    """A gain-set TOML file, or the shipped pre-calibrated set when `path` is None.

    A file may set only some axes (whole [mode.AXIS] tables); the others are taken
    from the shipped set."""
    if path is None:
        return from_dict(read_shipped_toml("controllers", SHIPPED_FILE), SHIPPED, "shipped")
    p = Path(path)
    return from_dict(read_toml(p, GainError, "gains"), p.stem, str(p), base=load(None))


def to_toml(gs: GainSet, axes: list[tuple[str, str]] | None = None, comment: str = "") -> str:
    """TOML text of a gain set; with `axes` [(mode, axis), ...] only those tables (a
    partial file: `load` takes the other axes from the shipped set)."""
    lines = [f"# {line}" for line in comment.splitlines()] + [f"name = {json.dumps(gs.name)}"]
    d = gs.to_dict()
    for mode in MODE_ORDER:
        for ax in AXIS_ORDER:
            if axes is not None and (mode, ax) not in axes:
                continue
            lines += ["", f"[{mode}.{ax}]"] + [f"{k} = {v!r}" for k, v in d[mode][ax].items()]
    return "\n".join(lines) + "\n"
