"""Linear (hypo-)elastic material: the bone-marrow model."""
from __future__ import annotations

from dataclasses import dataclass, field

from .base import Material
from .layout import ELASTIC, KIND_NAMES


@dataclass(frozen=True)
class LinearElastic(Material):
    kind: int = field(init=False, default=ELASTIC, repr=False)

    def describe(self) -> dict:
        return {"model": KIND_NAMES[ELASTIC], **super().describe()}
