"""Failure detection: turn the per-step flags of the kernels into a SimulationError.

Every check reads numbers the step already computed (first bad row per chunk,
energies, the new time step), so monitoring costs nothing measurable and runs
every step; a blow-up is reported within one step of the first non-finite value
or of the kinetic energy outgrowing the energy put in.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .numerics import Numerics


@dataclass
class Failure:
    """What went wrong: the particle (original id, -1 for none) and the quantity."""

    particle: int
    quantity: str
    detail: str


def first_flag(rows: np.ndarray) -> int:
    """First non-negative entry of a per-chunk 'first bad row' array, else -1."""
    hit = rows[rows >= 0]
    return int(hit.min()) if hit.size else -1


def check_step(num: Numerics, pid: np.ndarray, bad_stress: np.ndarray, nonfinite: np.ndarray,
               escaped: np.ndarray, kinetic_j: float, energy_in_j: float, dt: float,
               dt_initial: float, fastest_row: int) -> Failure | None:
    """The first failure among: non-converged stress update, NaN/inf, escaped
    particle, energy growth, collapsing time step."""
    row = first_flag(bad_stress)
    if row >= 0:
        return Failure(int(pid[row]), "stress update", "material return map did not converge")
    row = first_flag(nonfinite)
    if row >= 0:
        return Failure(int(pid[row]), "position/velocity", "not finite (NaN or inf)")
    row = first_flag(escaped)
    if row >= 0:
        return Failure(int(pid[row]), "position", "left the domain box")
    limit = num.energy_growth_factor * max(energy_in_j, 0.0) + num.energy_floor_j
    if not kinetic_j <= limit:
        return Failure(int(pid[fastest_row]), "kinetic energy",
                       f"{kinetic_j:.6g} J exceeds {num.energy_growth_factor:g} x energy put in "
                       f"({energy_in_j:.6g} J): unstable growth")
    if not dt >= num.dt_collapse_ratio * dt_initial:
        return Failure(int(pid[fastest_row]), "time step",
                       f"{dt:.6g} s collapsed below {num.dt_collapse_ratio:g} x initial {dt_initial:.6g} s")
    return None
