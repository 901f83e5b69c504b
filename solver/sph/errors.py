"""Errors of the SPH solver: bad input (a ValueError) and a failed run."""
from __future__ import annotations

from solver.materials.errors import MaterialError


class SPHInputError(MaterialError):
    """Bad SPH input, raised before any work: names the field, the value and what is allowed."""


class SimulationError(RuntimeError):
    """A run went wrong (NaN, energy growth, escaped particle, collapsing time step,
    non-converged stress update). The solver's state is rolled back to the last good
    checkpoint, whose step is `good_step`."""

    def __init__(self, step: int, particle: int, quantity: str, detail: str, good_step: int):
        self.step = step
        self.particle = particle
        self.quantity = quantity
        self.detail = detail
        self.good_step = good_step
        super().__init__(f"SPH step {step}: particle {particle}: {quantity}: {detail} "
                         f"(state rolled back to step {good_step})")

    def __reduce__(self):
        # rebuilt from its fields: a worker process's failure must reach the parent
        # (the default, cls(message), fails there and breaks the whole process pool)
        return (type(self), (self.step, self.particle, self.quantity, self.detail,
                             self.good_step))
