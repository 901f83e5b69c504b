"""The bench's input-error pattern: a ValueError naming the field, the value and what is allowed.

Same shape as `solver.materials.MaterialError`; rig and protocols derive their own
errors from `ConfigError` (dependencies point protocols -> rig -> controllers).
"""
from __future__ import annotations

import math


class ConfigError(ValueError):
    """Bad input: names the field, the offending value and the allowed range."""

    def __init__(self, field: str, value, allowed: str, context: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        where = f"{context}: " if context else ""
        super().__init__(f"{where}{field} = {value!r} is invalid; allowed: {allowed}")


def check_number(error: type[ConfigError], field: str, value, lo: float = -math.inf,
                 hi: float = math.inf, context: str = "") -> float:
    """`value` as a finite float in [lo, hi], else raise `error(field, value, range)`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(field, value, "a finite number", context) from None
    if not math.isfinite(v) or v < lo or v > hi:
        raise error(field, value, f"a finite number in [{lo:g}, {hi:g}]", context)
    return v


def read_toml(path, error: type[ConfigError], field: str) -> dict:
    """Parse a TOML file, or raise `error(field, path, why)` naming what went wrong."""
    import tomllib
    from pathlib import Path
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as exc:
        raise error(field, str(p), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(field, str(p), f"valid TOML ({exc})") from None


_SHIPPED: dict = {}


def read_shipped_toml(package: str, name: str) -> dict:
    """A TOML file shipped in `package`, parsed once per process while the file is
    unchanged (its modification time and size), returned as a fresh copy the caller
    may change. Why: every run loads the rig, gain and calibration files, and tomllib
    (pure Python) took about 6 ms a run parsing them (3 % of a fast SOP run)."""
    import tomllib
    from importlib import resources
    src = resources.files(package).joinpath(name)
    try:
        st = src.stat()
        key = (package, name, st.st_mtime_ns, st.st_size)
    except (AttributeError, OSError):      # not a plain file (a zipped install)
        return tomllib.loads(src.read_text())
    hit = _SHIPPED.get((package, name))
    if hit is None or hit[0] != key:
        hit = (key, tomllib.loads(src.read_text()))
        _SHIPPED[(package, name)] = hit
    return _copy_tables(hit[1])


def _copy_tables(v):
    """A copy of parsed TOML: its tables and arrays new, its values (numbers, strings,
    dates: immutable) shared; half of what copy.deepcopy costs."""
    if isinstance(v, dict):
        return {k: _copy_tables(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_copy_tables(x) for x in v]
    return v
