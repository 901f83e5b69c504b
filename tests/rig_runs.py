"""Cached SOP runs shared by the rig/protocol tests (each run once per test session)."""
from __future__ import annotations

from functools import lru_cache

from protocols.sop import run_sop


@lru_cache(maxsize=None)
def sop(setup: str, speedup: float = 1.0, material: str = "CF-Issa", tick_s: float | None = None,
        **frozen):
    """run_sop with hashable options; `frozen` values are tuples of (key, value) pairs."""
    opts = {k: (dict(v) if isinstance(v, tuple) else v) for k, v in frozen.items()}
    return run_sop(setup, speedup=speedup, material=material, tick_s=tick_s, **opts)
