"""Specimen input errors (a leaf, so every specimen module can raise them without a circle)."""
from __future__ import annotations

from solver.materials.errors import MaterialError


class SpecimenError(MaterialError):
    """Bad specimen input (field, value, allowed), a ValueError like MaterialError."""
