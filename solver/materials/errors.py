"""Validation errors for material input."""
from __future__ import annotations

import math


class MaterialError(ValueError):
    """Bad material input: names the field, the offending value and the allowed range."""

    def __init__(self, field: str, value, allowed: str, context: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        where = f"{context}: " if context else ""
        super().__init__(f"{where}{field} = {value!r} is invalid; allowed: {allowed}")


def require_finite(field: str, value: float, context: str = "") -> float:
    """Return `value` as float, or raise MaterialError if it is NaN or infinite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MaterialError(field, value, "a finite number", context) from None
    if not math.isfinite(v):
        raise MaterialError(field, value, "a finite number", context)
    return v


def require_range(field: str, value: float, lo: float, hi: float, *, lo_open=False,
                  hi_open=False, context: str = "") -> float:
    """Return `value` if it lies in the interval [lo, hi] (ends open as asked)."""
    v = require_finite(field, value, context)
    bad = (v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi))
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise MaterialError(field, value, f"{lb}{lo:g}, {hi:g}{rb}", context)
    return v


def read_toml(path, field: str, error: type[MaterialError] = MaterialError) -> dict:
    """Parse a user TOML file, or raise `error(field, path, why)`: unreadable or invalid."""
    import tomllib
    from pathlib import Path
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as exc:
        raise error(field, str(p), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(field, str(p), f"valid TOML ({exc})") from None
