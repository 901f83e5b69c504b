"""Plastic-kinematic material (von Mises, bilinear, kinematic hardening, failure strain).

The pressure-independent comparison model SB-MPK (LS-DYNA MAT_PLASTIC_KINEMATIC
with beta = 0, Khor et al. 2018): yield stress sigma_y, tangent modulus E_t of the
bilinear uniaxial curve, plastic modulus H = E E_t / (E - E_t). A point whose
equivalent plastic strain reaches the failure strain carries no stress afterwards
(erosion).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .base import Material
from .errors import require_range
from .hardening import HardeningCurve, linear_curve
from .layout import KIND_NAMES, P_EFAIL, P_HKIN, P_SY, PLASTIC_KINEMATIC


@dataclass(frozen=True)
class PlasticKinematic(Material):
    yield_pa: float = 1e6
    tangent_modulus_pa: float = 0.0
    failure_strain: float | None = None

    kind: int = field(init=False, default=PLASTIC_KINEMATIC, repr=False)

    def __post_init__(self):
        super().__post_init__()
        ctx = f"material {self.name!r}"
        require_range("yield_pa", self.yield_pa, 0.0, float("inf"), lo_open=True,
                      hi_open=True, context=ctx)
        require_range("tangent_modulus_pa", self.tangent_modulus_pa, 0.0,
                      self.youngs_modulus_pa, hi_open=True, context=ctx)
        if self.failure_strain is not None:
            require_range("failure_strain", self.failure_strain, 0.0, float("inf"),
                          lo_open=True, hi_open=True, context=ctx)

    @property
    def plastic_modulus_pa(self) -> float:
        E, Et = self.youngs_modulus_pa, self.tangent_modulus_pa
        return E * Et / (E - Et)

    def input_curve(self) -> HardeningCurve:
        end = self.failure_strain or 1.0
        return linear_curve(self.yield_pa, self.plastic_modulus_pa, end)

    def packed_row(self) -> np.ndarray:
        row = super().packed_row()
        row[P_SY] = self.yield_pa
        row[P_HKIN] = self.plastic_modulus_pa
        row[P_EFAIL] = self.failure_strain or 0.0
        return row

    def describe(self) -> dict:
        d = {"model": KIND_NAMES[PLASTIC_KINEMATIC], **super().describe()}
        d.update({"yield_mpa": self.yield_pa / 1e6,
                  "tangent_modulus_mpa": self.tangent_modulus_pa / 1e6,
                  "plastic_modulus_mpa": self.plastic_modulus_pa / 1e6,
                  "failure_strain": self.failure_strain})
        return d


