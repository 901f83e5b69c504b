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
