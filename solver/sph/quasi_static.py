"""Is an indentation quasi-static? The test, per increment of the staircase, and why.

For each increment k (its ramp and its hold), the largest kinetic energy over the
increment's samples is compared with the indenter's work to the increment's end:

    r_k = max over the increment of KE  /  W(end of increment k),
    W = integral of the indenter force over its depth from the start (J),

and the run is quasi-static when every r_k <= QUASI_STATIC_LIMIT (0.05, the usual
explicit-dynamics bound of kinetic against stored energy).

Why this and not the largest sample of KE / IE (still reported, `max_ke_ratio`):

- At first contact the internal energy IE is ~0 and the sample ratio is a ratio of two
  tiny numbers. The sharp tip at 12 per 10 mm first meets the lattice's four central
  particles at 0.65 mm depth (the cone reaches them there); at that sample KE is
  2.3e-7 J, 94 % of it carried by those four particles moving at half the indenter's
  speed (0.77 of 1.63 m/s), and IE is 4.0e-7 J: KE / IE = 0.568, though the increment's
  largest kinetic energy (2.5e-6 J) is 5.6e-4 of the work it has done by its end
  (4.5e-3 J; benchmarks/results/indent_contact_burst_sharp12.json). The sample after,
  KE / IE is 0.01.
- W is what the boundary did: what a test machine measures, in every result file, and
  within 2 % of the solver's own power integral (sim.energy_in_j) at 40 samples a
  ramp. IE (the stress work summed over the particles) exceeded W by up to 2.2 x in the
  flat run at 8 per 10 mm (the present momentum form is not energy-consistent), so it is
  the looser denominator; it is reported as well (`ke_internal_ratio`).
- The work at the increment's end, not so far: the increment's answer (its loading and
  hold force) is what the test guards. A kinetic energy small against the energy the
  increment has put in by its end cannot carry much of that force; one that grows with
  the ramp (too fast a pace) is large against it at the ramp's end and fails, and so
  does a burst that is large in absolute terms.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The largest r_k (-) of a quasi-static run.
QUASI_STATIC_LIMIT = 0.05

TEST = ("largest kinetic energy of each increment over the indenter's work "
        f"(integral of force over depth) at the increment's end <= {QUASI_STATIC_LIMIT:g}")


def indenter_work(depth_m, force_n) -> np.ndarray:
    """The indenter's work (J) at each sample: the trapezoidal integral of the force
    (N, compressive positive) over the depth (m) from the first sample, which is taken
    to have done none."""
    d = np.asarray(depth_m, dtype=float)
    f = np.asarray(force_n, dtype=float)
    if d.size == 0:
        return d
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(d))])


@dataclass(frozen=True)
class IncrementEnergy:
    """One increment's energies (J) and ratios (-); depth of the largest KE in mm."""

    max_kinetic_j: float
    max_kinetic_depth_mm: float
    work_j: float
    internal_j: float
    ke_work_ratio: float
    ke_internal_ratio: float

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def increment_energy(sel: np.ndarray, depth_m, force_n, kinetic_j, internal_j,
                     work_j=None) -> IncrementEnergy:
    """The energies of the increment whose samples are `sel` (a mask or indices into the
    histories: depth m, force N, kinetic and internal energy J). work_j: the indenter's
    work per sample (J), by default indenter_work(depth, force)."""
    ke = np.asarray(kinetic_j, dtype=float)
    ie = np.asarray(internal_j, dtype=float)
    w = indenter_work(depth_m, force_n) if work_j is None else np.asarray(work_j, dtype=float)
    idx = np.flatnonzero(sel) if np.asarray(sel).dtype == bool else np.asarray(sel, dtype=int)
    if idx.size == 0:
        raise ValueError("an increment needs at least one sample")
    k = idx[int(np.argmax(ke[idx]))]
    end = idx[-1]

    def ratio(a, b):
        return float(a / b) if b > 0.0 else float("inf") if a > 0.0 else 0.0

    return IncrementEnergy(float(ke[k]), float(np.asarray(depth_m)[k] * 1e3), float(w[end]),
                           float(ie[end]), ratio(ke[k], w[end]), ratio(ke[k], ie[end]))


def verdict(increments: list[dict], limit: float = QUASI_STATIC_LIMIT) -> dict:
    """The run's test from its increments (dicts with "ke_work_ratio", as
    drivers.increment_forces makes them): quasi_static (bool), the worst ratio and the
    depth (mm) of the increment that has it, the limit and the test in words."""
    ratios = [inc["ke_work_ratio"] for inc in increments if "ke_work_ratio" in inc]
    if not ratios:
        return {"quasi_static": False, "ke_work_ratio_max": float("nan"),
                "worst_increment_depth_mm": float("nan"), "limit": limit, "test": TEST}
    k = int(np.argmax(ratios))
    return {"quasi_static": bool(max(ratios) <= limit), "ke_work_ratio_max": float(ratios[k]),
            "worst_increment_depth_mm": float(increments[k]["depth_mm"]),
            "limit": limit, "test": TEST}
