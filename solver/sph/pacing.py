"""Indenter pacing of the chapter-3 staircase: a fixed pace, or one that slows down
whenever the kinetic / internal energy ratio rises above a target.

The staircase (2 mm ramps, each followed by a hold) is written in the protocol's own
clock u (s at today's pace, `drivers.SPEED_FRACTION` of the P-wave speed). The solver
clock t advances u at `factor` <= 1 on a ramp and at 1 on a hold, so a hold keeps its
duration (HOLD_FRACTION of the nominal ramp) and a slowed ramp takes 1 / factor times
longer. With pacing "energy" the factor is set at every sample from the ratio KE / IE:

- above the target in `persist` samples in a row (2: a burst shorter than a sample,
  a particle row meeting the punch, is left alone: slowing after it does not undo it,
  and at 8 per 10 mm reacting to it changed the path, not the bursts) it drops by
  sqrt(target / ratio) (the inertial part of the kinetic energy goes as the indenter
  speed squared), at most halving per sample and never below `min_factor`;
- below `recover_below` x target it creeps back by `recover_gain` per sample, never
  above 1: the pace is never faster than the fixed one.

The ratio is looked at only once the indenter is `from_depth` (m) into the first
ramp, where the reported maximum (drivers._max_ke_ratio) starts too: before the first
contact the internal energy is round-off and the ratio means nothing.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .errors import SPHInputError

PACINGS = ("fixed", "energy")
#: Default KE / IE target of the energy pacing: under the CLI's 0.05 quasi-static
#: bound with room for the one-sample lag of the controller.
KE_TARGET = 0.03
#: Allowed targets: a positive ratio up to the quasi-static bound (0.05); above it a
#: run the pacing calls paced would still be flagged not quasi-static.
KE_TARGET_RANGE = (0.0, 0.05)


@dataclass(frozen=True)
class Pacing:
    """How the indenter's pace is chosen (see the module docstring); ratios are
    kinetic / internal energy (-), factors multiply today's fixed pace (-)."""

    mode: str = "energy"
    ke_target: float = KE_TARGET
    min_factor: float = 0.125
    recover_below: float = 0.5
    recover_gain: float = 1.05
    persist: int = 2

    def __post_init__(self):
        if self.mode not in PACINGS:
            raise SPHInputError("pacing", self.mode, " | ".join(PACINGS))
        lo, hi = KE_TARGET_RANGE
        if not (lo < self.ke_target <= hi):         # also refuses NaN
            raise SPHInputError("ke_target", self.ke_target, f"({lo:g}, {hi:g}]")
        if not (0.0 < self.min_factor <= 1.0):
            raise SPHInputError("min_factor", self.min_factor, "(0, 1]")
        if not (0.0 < self.recover_below < 1.0):
            raise SPHInputError("recover_below", self.recover_below, "(0, 1)")
        if not (1.0 <= self.recover_gain <= 2.0):
            raise SPHInputError("recover_gain", self.recover_gain, "[1, 2]")
        if isinstance(self.persist, bool) or int(self.persist) != self.persist or self.persist < 1:
            raise SPHInputError("persist", self.persist, "an integer >= 1 (samples)")

    def as_dict(self) -> dict:
        return asdict(self)


FIXED = Pacing(mode="fixed")


class PacedStaircase:
    """Depth(t) (m) of the staircase under a Pacing: `depth_step` ramps over
    `ramp_time` (s at factor 1), each held `hold_time` (s), to `total` (m).

    depth(t) must be asked at non-decreasing t (the body's path is: t + dt each
    step, the sampler sim.t); asking again at the same t gives the same depth."""

    def __init__(self, depth_step: float, total: float, ramp_time: float, hold_time: float,
                 pacing: Pacing = FIXED, from_depth: float = 0.0, end_time: float | None = None):
        self.step, self.total = depth_step, total
        self.n = int(round(total / depth_step))
        self.ramp, self.hold = ramp_time, hold_time
        self.period = ramp_time + hold_time
        self.pacing, self.from_depth = pacing, from_depth
        self.factor = 1.0
        #: until the first cut the depth is the fixed staircase's closed form of t, and
        #: the run ends at end_time (s): a run never slowed is the fixed one to the bit
        self.slowed = False
        self.end_time = self.n * self.period if end_time is None else end_time
        self._above = 0        # samples in a row with the ratio above the target
        self._t = 0.0          # solver time of the last depth() call (s)
        self._k = 0            # increment under way (self.n: finished)
        self._ramp = True      # on its ramp (else on its hold)
        self._local = 0.0      # protocol time into the ramp, or solver time into the hold (s)
        #: per increment, the solver times (s) its ramp started and ended and its hold ended
        self.windows: list[list[float]] = [[0.0]]
        #: (solver time s, factor -) after each sample: the pace history
        self.factors: list[tuple[float, float]] = []

    # -- protocol clock -------------------------------------------------------
    def _advance(self, t: float) -> None:
        """Move the clock from self._t to t (s), split at each ramp's and hold's end so
        that a hold is not run at a ramp's pace. The phase is state, not recomputed
        from a sum of times, so round-off cannot land it twice on one boundary."""
        while t > self._t and self._k < self.n:
            rate = self.factor if self._ramp else 1.0
            length = self.ramp if self._ramp else self.hold
            left_t = (length - self._local) / rate
            if t - self._t < left_t:
                self._local += rate * (t - self._t)
                self._t = t
                return
            self._t += left_t                              # land on the boundary exactly
            self.windows[self._k].append(self._t)          # the ramp or the hold ends
            self._local = 0.0
            if self._ramp:
                self._ramp = False
            else:
                self._k, self._ramp = self._k + 1, True
                if self._k < self.n:
                    self.windows.append([self._t])         # the next ramp starts
        self._t = max(self._t, t)

    def depth_now(self) -> float:
        """Depth (m) at the last time asked."""
        if self._k >= self.n:
            return self.total
        part = self._local / self.ramp if self._ramp else 1.0
        return self.step * (self._k + part)

    def _fixed_depth(self, t: float) -> float:
        """The fixed staircase at solver time t (s), written out."""
        k = min(int(t // self.period), self.n)
        if k >= self.n:
            return self.total
        return self.step * (k + min((t - k * self.period) / self.ramp, 1.0))

    def depth(self, t: float) -> float:
        if t > self._t:
            self._advance(t)
        return self.depth_now() if self.slowed else self._fixed_depth(t)

    def done(self) -> bool:
        """True once the last hold has ended."""
        return self._k >= self.n if self.slowed else self._t >= self.end_time

    def increment_windows(self) -> list | None:
        """[ramp start, ramp end, hold end] per increment (s), or None for a run never
        slowed (its windows are the fixed staircase's: drivers.increment_forces)."""
        return self.windows if self.slowed else None

    # -- the controller -------------------------------------------------------
    def update(self, kinetic_j: float, internal_j: float) -> None:
        """Set the pace factor from the energy ratio at a sample (pacing "energy")."""
        p = self.pacing
        depth = self.depth_now()
        if p.mode == "energy" and depth >= self.from_depth and internal_j > 0.0:
            ratio = kinetic_j / internal_j
            self._above = self._above + 1 if ratio > p.ke_target else 0
            if self._above >= p.persist:
                cut = max(0.5, math.sqrt(p.ke_target / ratio))
                self.factor = max(p.min_factor, self.factor * cut)
                self.slowed = True
            elif ratio < p.recover_below * p.ke_target:
                self.factor = min(1.0, self.factor * p.recover_gain)
        self.factors.append((self._t, self.factor))

    def ramp_durations(self) -> list[float]:
        """Solver time (s) each finished ramp took."""
        return [w[1] - w[0] for w in self.windows if len(w) >= 2]
