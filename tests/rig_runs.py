"""Cached SOP runs shared by the rig/protocol tests (each configuration runs once)."""
from __future__ import annotations

import json
from functools import lru_cache

from protocols.analysis import Collector
from protocols.sop import run_sop


@lru_cache(maxsize=None)
def sop(setup: str, speedup: float = 1.0, material: str = "CF-Issa", tick_s: float | None = None,
        rig_options: str = "{}"):
    """(summary, collector) of run_sop; rig_options as a JSON string (hashable)."""
    col = Collector()
    opts = json.loads(rig_options)
    s = run_sop(setup, speedup=speedup, material=material, tick_s=tick_s, subscribers=(col,),
                rig_options=opts)
    return s, col
