"""The rig's clock: a fixed control tick (1 kHz default) and the waveform speed-up.

Rig time advances by `tick_s` per control tick. Waveform time runs `speedup` times
faster, so a protocol may run faster than the laboratory's while the servo dynamics
stay real; the specimens are rate-independent, so results must not depend on it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from rig.errors import RigError

DEFAULT_TICK_S = 1e-3


@dataclass(frozen=True)
class Clock:
    tick_s: float = DEFAULT_TICK_S
    speedup: float = 1.0

    def __post_init__(self):
        if not math.isfinite(self.tick_s) or not (1e-5 <= self.tick_s <= 1e-2):
            raise RigError("tick_s", self.tick_s, "1e-5 <= tick <= 0.01 s (100 kHz .. 100 Hz)")
        if not math.isfinite(self.speedup) or not (0.01 <= self.speedup <= 1000.0):
            raise RigError("speedup", self.speedup, "0.01 <= speedup <= 1000")

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.tick_s

    def ticks(self, rig_seconds: float) -> int:
        return max(1, int(math.ceil(rig_seconds / self.tick_s - 1e-9)))
